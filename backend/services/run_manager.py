"""Runs on the server's side: one supervisor per active run, and the manager that owns them.

Each run drives its rover from a worker process of its own (:mod:`backend.services.run_worker`), so the
API, the database and the browsers can never slow or stall the control loop or its stops. A supervisor
is the run as the API sees it: the operator's state (paused, e-stop, intervention, teleop) is decided
here and sent to the worker as directives; the worker's reports (events, trajectory, telemetry, frames)
are written to the database and fanned out to live viewers here. The supervisor's in-memory state is the
truth about whether a run is active: a database that fails for a while delays writes, never the run.

Safety: the worker ends every way out with a stop; if the worker dies, the supervisor stops the rover on
a fresh connection; the e-stop sends its own stop from the server whatever the worker is doing.
"""

from __future__ import annotations

import asyncio
import contextlib
import datetime as dt
import logging
import multiprocessing as mp
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy.engine import Engine
from sqlalchemy.exc import DBAPIError, OperationalError
from sqlmodel import select

from backend.db import session_scope
from backend.models import ACTIVE_STATUSES, CheckpointEvent, Intervention, Run, RunEvent, utcnow
from backend.services import run_channel as ch
from backend.services.live import LiveHub
from backend.services.rovers import Prepared, RoverSlot
from backend.services.run_worker import WorkerSpec, worker_main
from backend.services.scoring import run_score
from genie.rover.stop import stop_url_async
from missions import Mission

log = logging.getLogger(__name__)

#: waits between retries of a database write that failed for a reason that may pass (read-only, locked, gone)
RETRY_BACKOFF_S = (0.2, 0.5, 1.0, 2.0, 5.0)


class RunStateError(Exception):
    """The request does not fit the run's current state (the API answers 409)."""


class DbWriter:
    """A single thread that applies database writes in order; ``submit`` never blocks the caller.

    A write that fails with an operational error (the file read-only, the disk full, the server gone) is
    retried with backoff until it succeeds, so nothing is lost and the order holds; meanwhile ``degraded``
    names the problem (the health endpoint and the page show it). Any other error is a bug in that write:
    it is logged and dropped so it cannot block the ones behind it.
    """

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self.q: queue.Queue[Callable[[Any], None] | None] = queue.Queue()
        self.degraded: str | None = None
        self.failures = 0
        self._closing = False
        self.thread = threading.Thread(target=self._work, daemon=True, name="genie-db-writer")
        self.thread.start()

    def submit(self, fn: Callable[[Any], None]) -> None:
        self.q.put(fn)

    @property
    def backlog(self) -> int:
        return self.q.qsize()

    def flush(self, timeout_s: float = 10.0) -> bool:
        done = threading.Event()
        self.q.put(lambda _s: done.set())
        return done.wait(timeout_s)

    def close(self) -> None:
        self._closing = True
        self.q.put(None)
        self.thread.join(timeout=10)

    def _work(self) -> None:
        while True:
            fn = self.q.get()
            if fn is None:
                return
            attempt = 0
            while True:
                try:
                    with session_scope(self.engine) as s:
                        fn(s)
                    if self.degraded is not None:
                        log.warning("database writable again after %d failed attempts", attempt)
                    self.degraded = None
                    break
                except (OperationalError, DBAPIError) as exc:
                    if not _transient(exc) or (self._closing and attempt >= 3):
                        log.exception("database write failed")
                        break
                    self.failures += 1
                    reason = str(getattr(exc, "orig", exc)).splitlines()[0][:200]
                    if self.degraded is None:
                        log.warning("database write failed (%s); retrying", reason)
                    self.degraded = reason
                    time.sleep(RETRY_BACKOFF_S[min(attempt, len(RETRY_BACKOFF_S) - 1)])
                    attempt += 1
                except Exception:
                    log.exception("database write failed")
                    break


#: SQLite's words for a fault of the file or the disk, not of the statement ("no such table" is a bug)
_SQLITE_TRANSIENT = ("readonly", "read-only", "locked", "disk i/o", "unable to open", "missing", "disk is full", "busy")


def _transient(exc: Exception) -> bool:
    """An operational error that may pass (a read-only or missing file, a full disk, a lost server)."""
    if getattr(exc, "connection_invalidated", False):
        return True
    if not isinstance(exc, OperationalError):
        return False
    text = str(getattr(exc, "orig", exc)).lower()
    if "sqlite" in type(getattr(exc, "orig", exc)).__module__ or "no such" in text or "syntax" in text:
        return any(w in text for w in _SQLITE_TRANSIENT)
    return True


@dataclass
class RunOptions:
    strategy: str = "fusion"
    control: str = "continuous"
    perception: str = "classical"
    samtp_checkpoint: str | None = None
    sim_clock: str = "realtime"
    live_fps: float = 5.0
    teleop_deadman_s: float = 0.5
    stop_retry_s: float = 1.0
    navigator: dict | None = None  #: NavigatorConfig field overrides (tests)
    priority_boost: int = 5  #: the worker's nice value this much below the server's, where allowed


class RunSupervisor:
    """One run as the API sees it: the operator's state, and the worker process that drives the rover."""

    def __init__(
        self,
        manager: RunManager,
        run_id: int,
        mission: Mission,
        frame_origin: tuple[float, float],
        rover: RoverSlot,
        opts: RunOptions,
    ) -> None:
        self.m, self.run_id, self.mission, self.rover, self.opts = manager, run_id, mission, rover, opts
        self.frame_origin = frame_origin
        self.status = "starting"
        self.reason = ""
        self.pause_reason: str | None = None
        self.started_at: dt.datetime | None = None
        self.intervention_id: int | None = None
        self.iv_seq = 0
        self.reached_times: list[float] = []
        self.interventions = 0
        self.flipped = False
        self.trajectory: list[list[float]] = []
        self.recording_path: Path | None = None
        self.robot_request_pending = False  #: the navigator is waiting for an operator intervention
        self.final_override: tuple[str, str] | None = None  #: (status, reason) to end with instead (shutdown)
        self.worker_pid: int | None = None
        self._clock = (0.0, time.monotonic(), False)  #: (elapsed reported, when, running)
        self._link_back = False
        self._live = False
        self._last_persist = time.monotonic()
        self._lock = threading.Lock()  #: directives go out one at a time, in order
        self._cmds: Any = None
        self._stop_requested = False
        self.thread = threading.Thread(target=self._thread_main, daemon=True, name=f"genie-run-{run_id}")
        self.done = threading.Event()

    # -- controls (called from the API; none of them waits on the worker) -----------------------------------

    def start(self) -> None:
        self.thread.start()

    @property
    def elapsed_s(self) -> float:
        elapsed, at, running = self._clock
        return elapsed + (time.monotonic() - at if running else 0.0)

    def _send(self, msg: Any) -> None:
        """A directive to the worker; before it exists (or after it died) there is nobody to tell."""
        with self._lock:
            conn = self._cmds
            if conn is None:
                return
            try:
                conn.send(msg)
            except (OSError, ValueError):
                self._cmds = None

    def _hold_directive(self) -> Any:
        """What the navigator should do now, from the operator's state."""
        if self.pause_reason == "e-stop":
            return ch.Hold("e-stop")
        if self.intervention_id is not None:
            return ch.Hold("intervention", teleop=True)
        if self.pause_reason is not None:
            return ch.Hold(self.pause_reason)
        return ch.Release()

    def pause(self, reason: str = "operator") -> None:
        if self.status not in ("running", "paused", "starting"):
            raise RunStateError(f"run {self.run_id} is {self.status}: cannot pause")
        if self.pause_reason == "link_lost":
            return
        if reason != "e-stop" and self.pause_reason == "e-stop":
            return  # an e-stop stays until resumed
        self.pause_reason = reason
        self._send(self._hold_directive())
        self._set_status("paused", reason if self.intervention_id is None or reason == "e-stop" else "intervention")

    def resume(self) -> None:
        if self.status != "paused":
            raise RunStateError(f"run {self.run_id} is {self.status}, not paused")
        if self.pause_reason == "e-stop" and self.intervention_id is not None:
            # clear the e-stop; the intervention goes on (teleop allowed again), the navigator still holds
            self.pause_reason = None
            self._send(self._hold_directive())
            self._set_status("paused", "intervention")
            return
        if self.intervention_id is not None:
            raise RunStateError("an intervention is active: end it first")
        if self.pause_reason == "link_lost":
            if not self._link_back:
                raise RunStateError("the rover link is still down: the run resumes once the rover answers")
            self.pause_reason = None
            self._link_back = False
            self._send(ch.ResumeLink())
            self._set_status("running", "")
            return
        self.pause_reason = None
        self._send(ch.Release())
        self._set_status("running", "")

    def stop(self) -> None:
        if self.status not in ACTIVE_STATUSES:
            raise RunStateError(f"run {self.run_id} already ended ({self.status})")
        self._stop_requested = True
        self._send(ch.Cancel())

    def check_intervention_possible(self) -> None:
        if self.status not in ("running", "paused", "starting"):
            raise RunStateError(f"run {self.run_id} is {self.status}: no intervention possible")
        if self.intervention_id is not None:
            raise RunStateError("an intervention is already active")

    def start_intervention(self, intervention_id: int) -> None:
        self.check_intervention_possible()
        self.intervention_id = intervention_id
        self.interventions += 1
        self.iv_seq += 1
        self._send(ch.InterventionState(True, self.iv_seq))
        self._send(self._hold_directive())
        self._set_status("paused", "e-stop" if self.pause_reason == "e-stop" else "intervention")
        self._publish_score()

    def end_intervention(self) -> None:
        if self.intervention_id is None:
            raise RunStateError("no intervention is active")
        self.intervention_id = None
        self._send(ch.InterventionState(False, self.iv_seq))
        self._send(self._hold_directive())
        if self.pause_reason is None:
            self._set_status("running", "")
        else:
            self._set_status("paused", self.pause_reason)

    def set_teleop(self, linear: float, angular: float) -> None:
        if self.intervention_id is None:
            raise RunStateError("teleop needs an active intervention")
        if self.pause_reason == "e-stop":
            raise RunStateError("the e-stop is on: resume the run to teleop again")
        self._send(ch.Teleop(max(-1.0, min(1.0, linear)), max(-1.0, min(1.0, angular))))

    # -- state + persistence ----------------------------------------------------------------------------

    def _set_status(self, status: str, reason: str) -> None:
        self.status, self.reason = status, reason
        if status == "running" and self.started_at is None:
            self.started_at = utcnow()
        run_id, started = self.run_id, self.started_at

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is None:
                return
            run.status, run.reason = status, reason
            if started is not None and run.started_at is None:
                run.started_at = started
            s.add(run)

        self.m.writer.submit(write)
        self.event("status", {"status": status, "reason": reason})
        self.m.hub.publish(
            run_id,
            {
                "type": "run_state",
                "status": status,
                "reason": reason,
                "intervention_active": self.intervention_id is not None,
            },
        )

    def event(self, kind: str, data: dict, t: float | None = None) -> None:
        t = round(self.elapsed_s if t is None else t, 2)
        run_id = self.run_id
        hub = self.m.hub

        def write(s: Any) -> None:
            ev = RunEvent(run_id=run_id, t=t, kind=kind, data=data)
            s.add(ev)
            s.flush()
            hub.publish(run_id, {"type": "event", "id": ev.id, "t": t, "kind": kind, "data": data})

        self.m.writer.submit(write)

    def score(self) -> dict:
        mission = self.mission
        return run_score(
            rules_name=mission.rules,
            points=mission.points,
            checkpoints_total=len(mission.checkpoints),
            reached_times_s=self.reached_times,
            interventions=self.interventions,
            flipped=self.flipped,
            elapsed_s=self.elapsed_s,
            time_limit_s=mission.time_limit_s,
        )

    def _publish_score(self) -> None:
        sc = self.score()
        run_id, reached, elapsed = self.run_id, len(self.reached_times), round(self.elapsed_s, 2)

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is not None:
                run.score, run.checkpoints_reached, run.elapsed_s = sc, reached, elapsed
                s.add(run)

        self.m.writer.submit(write)
        self.m.hub.publish(run_id, {"type": "score", **sc})

    def _persist_progress(self) -> None:
        run_id, elapsed, traj = self.run_id, round(self.elapsed_s, 2), self.trajectory[-4000:]

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is not None and run.status in ACTIVE_STATUSES:
                run.elapsed_s, run.trajectory = elapsed, traj
                s.add(run)

        self.m.writer.submit(write)

    # -- the supervisor thread: prepare the rover, start the worker, apply its reports ------------------------

    def _thread_main(self) -> None:
        try:
            self._supervise()
        except BaseException:  # the supervisor itself failed: make sure the rover stops
            log.exception("run %s supervisor failed", self.run_id)
            self.rover.stop_now()
            self._finish("failed", "supervisor error (see the server log)", None)
        finally:
            self.m._finished(self)  # free the rover before anyone waiting on done is told the run ended
            self.done.set()

    def _supervise(self) -> None:
        try:
            prep = self.rover.prepare(self.mission, self.opts.sim_clock)
        except Exception as exc:
            self.event("start_failed", {"error": f"{type(exc).__name__}: {exc}"})
            self._finish("failed", f"could not start: {exc}", None)
            return
        self.recording_path = self.m.data_dir / "runs" / str(self.run_id) / "run.rrd"
        spec = self._spec(prep)
        ctx = mp.get_context("spawn")  # a fresh interpreter: no threads or locks inherited from the server
        cmd_r, cmd_w = ctx.Pipe(duplex=False)
        rep_r, rep_w = ctx.Pipe(duplex=False)
        proc = ctx.Process(
            target=worker_main, args=(spec, cmd_r, rep_w), daemon=True, name=f"genie-run-worker-{self.run_id}"
        )
        proc.start()
        cmd_r.close()
        rep_w.close()
        self.worker_pid = proc.pid
        with self._lock:
            self._cmds = cmd_w
        # what the operator decided while the worker started
        self._send(self._hold_directive())
        if self.intervention_id is not None:
            self._send(ch.InterventionState(True, self.iv_seq, mirror=False))
        if self._stop_requested:
            self._send(ch.Cancel())
        finished: ch.Finished | None = None
        try:
            while finished is None:
                try:
                    msg = rep_r.recv()
                except (EOFError, OSError):
                    break
                finished = self._apply(msg)
        finally:
            with self._lock:
                self._cmds = None
            with contextlib.suppress(Exception):
                cmd_w.close()
            proc.join(timeout=10)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5)
        if finished is None:  # the worker died without its last report: stop the rover from here
            delivered = self.rover.stop_now()
            self.event("worker_died", {"exit_code": proc.exitcode, "stop_delivered": delivered})
            self._finish("failed", f"the run worker died (exit code {proc.exitcode})", self._recording_if_any())
            return
        self.flipped = self.flipped or finished.flipped
        self._clock = (finished.elapsed_s, time.monotonic(), False)
        status, reason = finished.status, finished.reason
        if self._stop_requested and status == "failed" and reason.startswith("could not start"):
            status = "stopped"
        self._finish(status, reason, finished.recording)

    def _recording_if_any(self) -> str | None:
        p = self.recording_path
        return str(p) if p is not None and p.is_file() else None

    def _spec(self, prep: Prepared) -> WorkerSpec:
        o = self.opts
        viewer = self.m.rerun
        return WorkerSpec(
            run_id=self.run_id,
            mission=self.mission,
            frame_origin=self.frame_origin,
            rover_url=prep.url,
            profile=prep.profile,
            scenario=prep.scenario,
            lamp=prep.lamp,
            strategy=o.strategy,
            control=o.control,
            perception=o.perception,
            samtp_checkpoint=o.samtp_checkpoint,
            live_fps=o.live_fps,
            teleop_deadman_s=o.teleop_deadman_s,
            stop_retry_s=o.stop_retry_s,
            navigator=o.navigator,
            recording_path=str(self.recording_path),
            rerun_grpc_url=viewer.grpc_url if viewer is not None and getattr(viewer, "running", False) else None,
            rover_id=self.rover.id,
            priority_boost=o.priority_boost,
        )

    def _apply(self, msg: Any) -> ch.Finished | None:
        """One report from the worker (supervisor thread)."""
        hub = self.m.hub
        if isinstance(msg, ch.Finished):
            return msg
        if isinstance(msg, ch.HubMessage):
            hub.publish(self.run_id, msg.msg)
            live = hub.watchers(self.run_id) > 0
            if live != self._live:
                self._live = live
                self._send(ch.Live(live))
        elif isinstance(msg, ch.Frame):
            hub.publish_frame(self.run_id, msg.kind, msg.data)
        elif isinstance(msg, ch.Event):
            self.event(msg.kind, msg.data, t=msg.t)
            if msg.kind == "checkpoint_reached":
                self._checkpoint(msg)
        elif isinstance(msg, ch.Clock):
            self._clock = (msg.elapsed_s, time.monotonic(), msg.running)
            now = time.monotonic()
            if now - self._last_persist >= 10.0:  # a crash then loses at most this much time and trajectory
                self._last_persist = now
                self._persist_progress()
        elif isinstance(msg, ch.Trajectory):
            self.trajectory.extend(msg.points)
        elif isinstance(msg, ch.Started):
            if self.status == "starting":
                self._set_status("running" if self.pause_reason is None else "paused", self.pause_reason or "")
        elif isinstance(msg, ch.Attention):
            self.robot_request_pending = msg.pending
            if msg.pending:
                hub.publish(
                    self.run_id, {"type": "attention", "message": "the robot asks for an intervention", **msg.info}
                )
        elif isinstance(msg, ch.LinkLost):
            self.pause_reason = "link_lost"
            self._link_back = False
            self._set_status("paused", "link_lost")
        elif isinstance(msg, ch.LinkBack):
            self._link_back = True
            hub.publish(
                self.run_id,
                {
                    "type": "run_state",
                    "status": "paused",
                    "reason": "link_lost",
                    "link_back": True,
                    "intervention_active": self.intervention_id is not None,
                },
            )
        return None

    def _checkpoint(self, msg: ch.Event) -> None:
        self.reached_times.append(round(msg.t, 2))
        seq = int(msg.data.get("sequence", len(self.reached_times)))
        run_id, t = self.run_id, round(msg.t, 2)

        def write(s: Any) -> None:
            s.add(CheckpointEvent(run_id=run_id, sequence=seq, mission_time_s=t))

        self.m.writer.submit(write)
        self._publish_score()

    def _finish(self, status: str, reason: str, recording: str | None) -> None:
        if self.final_override is not None:
            status, reason = self.final_override
        self.status, self.reason = status, reason
        score = self.score()
        run_id = self.run_id
        traj = self.trajectory[-4000:]
        reached = len(self.reached_times)
        elapsed = round(self.elapsed_s, 2)
        flipped = self.flipped

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is None:
                return
            run.status, run.reason, run.ended_at = status, reason, utcnow()
            run.score, run.checkpoints_reached, run.elapsed_s, run.flipped = score, reached, elapsed, flipped
            run.trajectory, run.recording_path = traj, recording
            s.add(run)
            close_open_interventions(s, run_id, "closed when the run ended")

        self.m.writer.submit(write)
        self.event("run_finished", {"status": status, "reason": reason, "score": score["score"]})
        self.m.writer.flush()
        self.m.hub.publish(
            run_id, {"type": "run_state", "status": status, "reason": reason, "intervention_active": False}
        )
        self.m.hub.publish(run_id, {"type": "score", **score})


class RunManager:
    """Owns the rovers, the supervisors of active runs, the live hub and the database writer."""

    def __init__(self, engine: Engine, rovers: dict[str, RoverSlot], data_dir: Path, rerun: Any = None) -> None:
        self.engine = engine
        self.rovers = rovers
        self.data_dir = data_dir
        self.hub = LiveHub()
        self.writer = DbWriter(engine)
        self.active: dict[int, RunSupervisor] = {}
        self.rerun = rerun
        self._lock = threading.Lock()
        self._tasks: set[asyncio.Task] = set()

    def start(
        self, run_id: int, mission: Mission, origin: tuple[float, float], rover_id: str, opts: RunOptions
    ) -> RunSupervisor:
        with self._lock:
            slot = self.rovers[rover_id]
            if slot.active_run_id is not None:
                raise RunStateError(f"rover {rover_id!r} is busy with run {slot.active_run_id}")
            sup = RunSupervisor(self, run_id, mission, origin, slot, opts)
            slot.active_run_id = run_id
            self.active[run_id] = sup
        sup.start()
        return sup

    def get(self, run_id: int) -> RunSupervisor | None:
        return self.active.get(run_id)

    def _finished(self, sup: RunSupervisor) -> None:
        with self._lock:
            self.active.pop(sup.run_id, None)
            if sup.rover.active_run_id == sup.run_id:
                sup.rover.active_run_id = None

    async def estop(self, rover_id: str) -> dict:
        """Stop the rover now: the run's worker is told first (it holds the navigator and sends a stop at
        once on its own link), then a stop goes from here on a fresh connection. No worker thread, no
        database: nothing the API is busy with stands in the way."""
        slot = self.rovers[rover_id]
        run_id = slot.active_run_id
        sup = self.active.get(run_id) if run_id is not None else None
        if sup is not None:  # hold the navigator first so its next tick does not undo the stop
            with contextlib.suppress(RunStateError):
                sup.pause("e-stop")
        ok = await stop_url_async(slot.url)
        if sup is not None:  # a command the loop was already sending may land after ours: stop again soon
            sup.event("estop", {"stop_delivered": ok})
            task = asyncio.get_running_loop().create_task(self._second_stop(slot, sup))
            self._tasks.add(task)
            task.add_done_callback(self._tasks.discard)
        return {"rover": rover_id, "stop_delivered": ok, "run_id": run_id}

    async def _second_stop(self, slot: RoverSlot, sup: RunSupervisor) -> None:
        await asyncio.sleep(0.15)
        if not await stop_url_async(slot.url):
            sup.event("estop_repeat_failed", {"url": slot.url})

    def shutdown(self, timeout_s: float = 15.0) -> None:
        """Server going down: stop every run (each ends with a stop command) and flush the database."""
        for sup in list(self.active.values()):
            sup.final_override = ("interrupted", "the server shut down during the run")
            with contextlib.suppress(RunStateError):
                sup.stop()
        deadline = time.monotonic() + timeout_s
        for sup in list(self.active.values()):
            sup.done.wait(max(0.1, deadline - time.monotonic()))
        self.writer.flush(timeout_s=5.0)
        self.writer.close()
        for slot in self.rovers.values():
            with contextlib.suppress(Exception):
                slot.close()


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
