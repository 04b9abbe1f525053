"""A run's record in the database and on the live hub: every write goes through the database writer
(in order, retried), every live message through the hub; callers never wait for either."""

from __future__ import annotations

import datetime as dt
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sqlalchemy.engine import Engine
from sqlmodel import select

from backend.core.db import session_scope
from backend.live_messages import EventMsg, RunStateMsg, ScoreMsg
from backend.models import ACTIVE_STATUSES, CheckpointEvent, Intervention, Run, RunEvent, utcnow
from backend.services.live import LiveHub
from backend.services.run.db_writer import DbWriter

#: the run row keeps at most this many trajectory points (the recording has them all)
TRAJECTORY_KEPT = 4000


class RunRecord:
    def __init__(self, run_id: int, writer: DbWriter, hub: LiveHub) -> None:
        self.run_id, self.writer, self.hub = run_id, writer, hub

    def status(self, status: str, reason: str, started: dt.datetime | None) -> None:
        run_id = self.run_id

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is None:
                return
            run.status, run.reason = status, reason
            if started is not None and run.started_at is None:
                run.started_at = started
            s.add(run)

        self.writer.submit(write)

    def state(self, status: str, reason: str, intervention_active: bool, **extra: Any) -> None:
        msg = RunStateMsg(status=status, reason=reason, intervention_active=intervention_active, **extra)
        self.hub.publish(self.run_id, msg.dump())

    def event(self, kind: str, data: dict, t: float) -> None:
        run_id, hub = self.run_id, self.hub

        def write(s: Any) -> None:
            ev = RunEvent(run_id=run_id, t=t, kind=kind, data=data)
            s.add(ev)
            s.flush()
            hub.publish(run_id, EventMsg(id=ev.id, t=t, kind=kind, data=data).dump())

        self.writer.submit(write)

    def score(self, score: dict, reached: int, elapsed_s: float) -> None:
        run_id = self.run_id

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is not None:
                run.score, run.checkpoints_reached, run.elapsed_s = score, reached, elapsed_s
                s.add(run)

        self.writer.submit(write)
        self.hub.publish(run_id, ScoreMsg(**score).dump())

    def progress(self, elapsed_s: float, trajectory: list[list[float]]) -> None:
        run_id, traj = self.run_id, trajectory[-TRAJECTORY_KEPT:]

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is not None and run.status in ACTIVE_STATUSES:
                run.elapsed_s, run.trajectory = elapsed_s, traj
                s.add(run)

        self.writer.submit(write)

    def checkpoint(self, sequence: int, mission_time_s: float) -> None:
        run_id = self.run_id

        def write(s: Any) -> None:
            s.add(CheckpointEvent(run_id=run_id, sequence=sequence, mission_time_s=mission_time_s))

        self.writer.submit(write)

    def finish(
        self, status: str, reason: str, score: dict, reached: int, elapsed_s: float, flipped: bool,
        trajectory: list[list[float]], recording: str | None,
    ) -> None:  # fmt: skip
        run_id, traj = self.run_id, trajectory[-TRAJECTORY_KEPT:]

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is None:
                return
            run.status, run.reason, run.ended_at = status, reason, utcnow()
            run.score, run.checkpoints_reached, run.elapsed_s, run.flipped = score, reached, elapsed_s, flipped
            run.trajectory, run.recording_path = traj, recording
            s.add(run)
            close_open_interventions(s, run_id, "closed when the run ended")

        self.writer.submit(write)


def close_open_interventions(s: Any, run_id: int, why: str) -> None:
    """An intervention still open when its run ends (or the server died) ends now, saying why."""
    for iv in s.exec(select(Intervention).where(Intervention.run_id == run_id, Intervention.ended_at == None)):  # noqa: E711
        iv.ended_at, iv.note = utcnow(), (iv.note + f" ({why})").strip()
        s.add(iv)


def mark_interrupted(engine: Engine, stop: Callable[[str | None], bool], data_dir: Path | None = None) -> list[int]:
    """At start: runs that were active when the server died are ``interrupted``; their rover gets a stop, and
    the recording the dead worker left (written as it went, never closed) is linked and marked partial."""
    ids: list[int] = []
    with session_scope(engine) as s:
        for run in s.exec(select(Run).where(Run.status.in_(ACTIVE_STATUSES))):  # type: ignore[attr-defined]
            delivered = stop(run.rover_url) if run.rover != "sim" else False
            run.status, run.reason = "interrupted", "the server stopped during the run"
            run.ended_at = run.ended_at or utcnow()
            rrd = data_dir / "runs" / str(run.id) / "run.rrd" if data_dir is not None else None
            partial = rrd is not None and rrd.is_file() and rrd.stat().st_size > 0
            if partial and not run.recording_path:
                run.recording_path = str(rrd)
            s.add(run)
            s.add(
                RunEvent(
                    run_id=run.id,
                    t=run.elapsed_s,
                    kind="interrupted",
                    data={"stop_sent": delivered, "rover": run.rover, "recording": "partial" if partial else None},
                )
            )
            close_open_interventions(s, int(run.id), "closed: server restart")  # type: ignore[arg-type]
            ids.append(int(run.id))
    return ids
