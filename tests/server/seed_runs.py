"""Finished runs written straight to the database, as a run's worker and supervisor would have left them:
the row (trajectory, score), its checkpoint events, interventions and navigator events. Tests of views of
past runs (the comparison) need several runs, and driving each on the simulator takes minutes."""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass, field
from pathlib import Path

from sqlalchemy.engine import Engine
from sqlmodel import Session

from backend.models import CheckpointEvent, Intervention, Run, RunEvent
from backend.services.scoring import run_score

T0 = dt.datetime(2026, 5, 1, 12, 0, tzinfo=dt.UTC)


@dataclass
class SeedRun:
    """What a seeded run did: checkpoints reached at these mission times, interventions ``(t, duration)``,
    recoveries ``(t, ok)``, collision-guard stops at these times; ``offset_m`` shifts its path sideways."""

    reached_s: list[float]
    elapsed_s: float
    interventions: list[tuple[float, float]] = field(default_factory=list)
    recoveries: list[tuple[float, bool]] = field(default_factory=list)
    guard_stops: list[float] = field(default_factory=list)
    offset_m: float = 0.0
    strategy: str = "fusion"
    control: str = "continuous"
    perception: str = "classical"
    status: str = "completed"


def _path(checkpoints_enu: list[list[float]], offset_m: float, n: int) -> list[tuple[float, float]]:
    """A path from 8 m before the first checkpoint through all of them, shifted ``offset_m`` to the left."""
    (e1, n1), (e2, n2) = checkpoints_enu[0], checkpoints_enu[min(1, len(checkpoints_enu) - 1)]
    d = math.hypot(e2 - e1, n2 - n1) or 1.0
    ue, un = (e2 - e1) / d, (n2 - n1) / d
    corners = [(e1 - 8 * ue, n1 - 8 * un), *[(float(e), float(nn)) for e, nn in checkpoints_enu]]
    out = []
    for k in range(n):
        f = k / (n - 1) * (len(corners) - 1)
        i = min(int(f), len(corners) - 2)
        a, b = corners[i], corners[i + 1]
        w = f - i
        bend = math.sin(math.pi * w) * offset_m
        out.append((a[0] + (b[0] - a[0]) * w - un * bend, a[1] + (b[1] - a[1]) * w + ue * bend))
    return out


def seed_run(engine: Engine, mission: dict, spec: SeedRun, recording_dir: Path | None = None) -> int:
    """One finished run of ``mission`` (a ``MissionOut`` as the API returns it); returns its id. With
    ``recording_dir`` (the server's data folder) it gets a placeholder ``runs/<id>/run.rrd``, so it counts
    as a run with a recording."""
    total = len(mission["checkpoints"])
    ivs_t = [t for t, _ in spec.interventions]
    score = run_score(
        rules_name=mission["rules"],
        points=mission["points"],
        checkpoints_total=total,
        reached_times_s=spec.reached_s,
        interventions=len(ivs_t),
        flipped=False,
        elapsed_s=spec.elapsed_s,
        time_limit_s=mission["time_limit_s"],
    )
    n = 120
    xy = _path(mission["checkpoints_enu"], spec.offset_m, n)
    # the part of the path driven: up to the last checkpoint reached (or a little way past it)
    upto = n if len(spec.reached_s) >= total else max(2, int(n * (len(spec.reached_s) + 0.4) / total))
    dt_s = spec.elapsed_s / (upto - 1)
    traj = [[round(k * dt_s, 2), round(e, 2), round(nn, 2), 0.0] for k, (e, nn) in enumerate(xy[:upto])]
    with Session(engine) as s:
        run = Run(
            mission_id=mission["id"],
            rover="sim",
            strategy=spec.strategy,
            control=spec.control,
            perception=spec.perception,
            status=spec.status,
            reason="all checkpoints reached" if spec.status == "completed" else "stopped by the operator",
            created_at=T0,
            started_at=T0,
            ended_at=T0 + dt.timedelta(seconds=spec.elapsed_s),
            elapsed_s=spec.elapsed_s,
            checkpoints_total=total,
            checkpoints_reached=len(spec.reached_s),
            score=score,
            trajectory=traj,
        )
        s.add(run)
        s.commit()
        rid = int(run.id)  # type: ignore[arg-type]
        for i, t in enumerate(spec.reached_s, 1):
            s.add(CheckpointEvent(run_id=rid, sequence=i, mission_time_s=t, reached_at=T0 + dt.timedelta(seconds=t)))
            s.add(RunEvent(run_id=rid, t=t, kind="checkpoint_reached", data={"sequence": i}))
        for t, dur in spec.interventions:
            iv = Intervention(
                run_id=rid,
                started_at=T0 + dt.timedelta(seconds=t),
                ended_at=T0 + dt.timedelta(seconds=t + dur),
                reason="stuck on a kerb",
                who="tester",
            )
            s.add(iv)
            s.flush()
            s.add(RunEvent(run_id=rid, t=t, kind="intervention_start", data={"id": iv.id, "reason": iv.reason}))
            s.add(RunEvent(run_id=rid, t=t + dur, kind="intervention_end", data={"id": iv.id}))
        for t, ok in spec.recoveries:
            s.add(RunEvent(run_id=rid, t=t, kind="stuck", data={"reason": "no_progress", "behaviour": "back_off"}))
            s.add(RunEvent(run_id=rid, t=t + 3, kind="recovery_end", data={"behaviour": "back_off", "ok": ok}))
        for t in spec.guard_stops:
            s.add(RunEvent(run_id=rid, t=t, kind="collision_guard", data={}))
        if recording_dir is not None:
            rrd = recording_dir / "runs" / str(rid) / "run.rrd"
            rrd.parent.mkdir(parents=True, exist_ok=True)
            rrd.write_bytes(b"RRF2")  # a placeholder: only its presence is read here
            run.recording_path = str(rrd)
            s.add(run)
        s.commit()
    return rid
