"""Rows → API bodies: one place that knows how a mission and a run look to a client (REST and WebSocket)."""

from __future__ import annotations

from pathlib import Path

from sqlmodel import Session, func, select

from backend.models import ACTIVE_STATUSES, Intervention, Mission, Run
from backend.schemas import MissionOut, RunOut, ScoreOut
from backend.services.run_manager import RunManager
from genie.geo import LocalFrame


def mission_origin(row: Mission) -> tuple[float, float]:
    """The ENU origin the map uses: the simulator scenario's origin, else the first checkpoint."""
    if row.scenario:
        try:
            from genie.commands.sim import resolve_scenario

            o = resolve_scenario(row.scenario).world.origin
            return o.lat, o.lon
        except Exception:
            pass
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


def run_out(s: Session, run: Run, manager: RunManager | None = None) -> RunOut:
    """The stored run, overlaid with the live state of its supervisor when it is active."""
    mission = s.get(Mission, run.mission_id)
    n_iv = s.exec(select(func.count()).select_from(Intervention).where(Intervention.run_id == run.id)).one()
    open_iv = s.exec(
        select(func.count())
        .select_from(Intervention)
        .where(Intervention.run_id == run.id, Intervention.ended_at == None)  # noqa: E711
    ).one()
    data = run.model_dump(exclude={"trajectory", "score"})
    data.update(
        mission_name=mission.name if mission else "",
        interventions=n_iv,
        intervention_active=open_iv > 0,
        score=ScoreOut.model_validate(run.score) if run.score else None,
        has_recording=bool(run.recording_path and Path(run.recording_path).is_file()),
    )
    sup = manager.get(int(run.id)) if manager is not None and run.id is not None else None
    if sup is not None and run.status in ACTIVE_STATUSES:
        data.update(
            status=sup.status,
            reason=sup.reason,
            elapsed_s=round(sup.elapsed_s, 2),
            checkpoints_reached=len(sup.reached_times),
            intervention_active=sup.intervention_id is not None,
            score=ScoreOut.model_validate(sup.score()),
        )
        if sup.recorder is not None and getattr(sup.recorder, "path", None):
            data["has_recording"] = Path(sup.recorder.path).is_file()
    data["active"] = data["status"] in ACTIVE_STATUSES
    return RunOut.model_validate(data)
