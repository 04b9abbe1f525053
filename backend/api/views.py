"""Rows → API bodies: one place that knows how a mission and a run look to a client (REST and WebSocket)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from sqlalchemy import case
from sqlmodel import Session, func, select

from backend.models import ACTIVE_STATUSES, Intervention, Mission, Run
from backend.schemas import MissionOut, RunOut, ScoreOut
from backend.services.run import RunManager
from genie.geometry.geo import LocalFrame


@lru_cache(maxsize=64)
def scenario_origin(name: str) -> tuple[float, float] | None:
    """A bundled scenario's world origin (parsed once per name)."""
    try:
        from genie.sim.catalog import resolve_scenario

        o = resolve_scenario(name).world.origin
        return o.lat, o.lon
    except Exception:
        return None


def mission_origin(row: Mission) -> tuple[float, float]:
    """The ENU origin the map uses: the simulator scenario's origin, else the first checkpoint."""
    if row.scenario:
        o = scenario_origin(row.scenario)
        if o is not None:
            return o
    c = row.checkpoints[0]
    return float(c["lat"]), float(c["lon"])


def mission_out(s: Session, row: Mission) -> MissionOut:
    lat0, lon0 = mission_origin(row)
    frame = LocalFrame(lat0, lon0)
    enu = [[round(float(v), 2) for v in frame.to_enu(c["lat"], c["lon"])] for c in row.checkpoints]
    runs = s.exec(select(func.count()).select_from(Run).where(Run.mission_id == row.id)).one()
    return MissionOut.model_validate(
        {
            **row.model_dump(exclude={"original"}),
            "origin": {"lat": lat0, "lon": lon0},
            "checkpoints_enu": enu,
            "runs": runs,
        }
    )


def run_facts(s: Session, run_ids: list[int]) -> dict[int, tuple[str, int, int]]:
    """run id → (mission name, interventions, open interventions), in two queries for any number of runs."""
    if not run_ids:
        return {}
    names = dict(
        s.exec(
            select(Run.id, Mission.name).join(Mission, Mission.id == Run.mission_id).where(Run.id.in_(run_ids))
        ).all()
    )  # type: ignore[union-attr,attr-defined]
    counts = {
        rid: (int(n), int(o or 0))
        for rid, n, o in s.exec(
            select(
                Intervention.run_id,
                func.count(),
                func.sum(case((Intervention.ended_at == None, 1), else_=0)),  # noqa: E711
            )
            .where(Intervention.run_id.in_(run_ids))  # type: ignore[attr-defined]
            .group_by(Intervention.run_id)
        ).all()
    }
    return {rid: (names.get(rid, ""), *counts.get(rid, (0, 0))) for rid in run_ids}


def run_out(
    s: Session, run: Run, manager: RunManager | None = None, facts: dict[int, tuple[str, int, int]] | None = None
) -> RunOut:
    """The stored run, overlaid with the live state of its supervisor when it is active."""
    rid = int(run.id)  # type: ignore[arg-type]
    name, n_iv, open_iv = (facts or run_facts(s, [rid]))[rid]
    data = run.model_dump(exclude={"trajectory", "score"})
    data.update(
        mission_name=name,
        interventions=n_iv,
        intervention_active=open_iv > 0,
        score=ScoreOut.model_validate(run.score) if run.score else None,
        has_recording=bool(run.recording_path and Path(run.recording_path).is_file()),
    )
    sup = manager.get(rid) if manager is not None else None
    if sup is not None and run.status in ACTIVE_STATUSES:
        data.update(
            status=sup.status,
            reason=sup.reason,
            elapsed_s=round(sup.elapsed_s, 2),
            checkpoints_reached=len(sup.reached_times),
            started_at=run.started_at or sup.started_at,
            intervention_active=sup.intervention_id is not None,
            score=ScoreOut.model_validate(sup.score()),
        )
        if sup.recording_path is not None:
            data["has_recording"] = sup.recording_path.is_file()
    data["active"] = data["status"] in ACTIVE_STATUSES
    return RunOut.model_validate(data)
