"""Runs: start a mission on a rover, pause / resume / stop, list, show, compare, score, events, trajectory,
the ``.rrd`` recording and its Rerun viewer link."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query, Request, Response, status
from fastapi.responses import FileResponse
from sqlalchemy.orm import defer
from sqlmodel import select
from starlette.concurrency import run_in_threadpool

from backend.api.deps import ManagerDep, Read, SessionDep, SettingsDep, Write
from backend.api.views import mission_origin, mission_out, run_facts, run_out
from backend.models import ACTIVE_STATUSES, FINAL_STATUSES, CheckpointEvent, Intervention, Mission, Run, RunEvent
from backend.schemas import (
    CompareOut,
    CompareRunOut,
    EventOut,
    InterventionOut,
    Message,
    RunCreate,
    RunOut,
    ScoreOut,
    ViewerOut,
)
from backend.services.compare import MAX_COMPARE, compare_entry, parse_ids, reframe
from backend.services.missions import from_row
from backend.services.run import RunStateError, Supervision
from backend.services.scoring import run_score
from genie.evaluation.options import RunOptions

router = APIRouter(prefix="/api/runs", tags=["runs"])
_404 = {404: {"model": Message}}
_409 = {404: {"model": Message}, 409: {"model": Message, "description": "not possible in the run's current state"}}


def get_run(s: SessionDep, run_id: int) -> Run:
    run = s.get(Run, run_id)
    if run is None:
        raise HTTPException(404, f"run {run_id} not found")
    return run


@router.post(
    "",
    status_code=status.HTTP_201_CREATED,
    response_model=RunOut,
    dependencies=[Write],
    responses={**_409, 422: {"model": Message}},
)
def start_run(body: RunCreate, s: SessionDep, manager: ManagerDep, settings: SettingsDep) -> RunOut:
    """Start a mission on a rover (the built-in simulator is ``sim``). One active run per rover: 409."""
    mission = s.get(Mission, body.mission_id)
    if mission is None or mission.deleted_at is not None:
        raise HTTPException(404, f"mission {body.mission_id} not found")
    slot = manager.rovers.get(body.rover)
    if slot is None:
        raise HTTPException(404, f"rover {body.rover!r} not found; rovers: {', '.join(manager.rovers)}")
    if slot.active_run_id is not None:  # the manager, not the database, knows what is active (see run_manager)
        raise HTTPException(409, f"rover {body.rover!r} already has an active run ({slot.active_run_id})")
    perception = body.perception or ("samtp" if settings.samtp_checkpoint else "classical")
    if perception == "samtp" and not settings.samtp_checkpoint:
        raise HTTPException(422, "perception samtp needs GENIE_SAMTP_CHECKPOINT on the server")
    run = Run(
        mission_id=mission.id,
        rover=body.rover,
        rover_url=slot.url if slot.kind == "sdk" else None,  # type: ignore[arg-type]
        strategy=body.strategy,
        control=body.control,
        perception=perception,
        checkpoints_total=len(mission.checkpoints),
    )
    s.add(run)
    s.commit()
    s.refresh(run)
    opts = RunOptions(
        strategy=body.strategy,
        control=body.control,
        perception=perception,
        samtp_checkpoint=settings.samtp_checkpoint,
        clock=settings.sim_clock,
        rrd_frame_every_s=settings.recording_frame_every_s,
        rrd_frame_width=settings.recording_frame_width,
    )
    supervision = Supervision(
        live_fps=settings.live_fps,
        teleop_deadman_s=settings.teleop_deadman_s,
        stop_retry_s=settings.rover_stop_retry_s,
        priority_boost=settings.worker_priority_boost,
        frames_max_mb=settings.run_frames_max_mb,
        frames_width=settings.run_frames_width,
    )
    try:
        manager.start(int(run.id), from_row(mission), mission_origin(mission), body.rover, opts, supervision)  # type: ignore[arg-type]
    except RunStateError as exc:
        run.status, run.reason = "failed", str(exc)
        s.add(run)
        s.commit()
        raise HTTPException(409, str(exc)) from None
    return run_out(s, run, manager)


@router.get("", response_model=list[RunOut], dependencies=[Read])
def list_runs(
    s: SessionDep,
    manager: ManagerDep,
    status_: str | None = Query(None, alias="status", max_length=16),
    mission_id: int | None = None,
    limit: int = Query(200, ge=1, le=1000),
) -> list[RunOut]:
    q = select(Run).order_by(Run.id.desc()).limit(limit)  # type: ignore[union-attr]
    if status_ is not None:
        known = (*ACTIVE_STATUSES, *FINAL_STATUSES)
        if status_ not in known:
            raise HTTPException(422, f"status must be one of {', '.join(known)}")
        q = q.where(Run.status == status_)
    if mission_id is not None:
        q = q.where(Run.mission_id == mission_id)
    rows = s.exec(q.options(defer(Run.trajectory))).all()  # type: ignore[arg-type]
    facts = run_facts(s, [int(r.id) for r in rows])  # type: ignore[arg-type]
    return [run_out(s, r, manager, facts) for r in rows]


@router.get(
    "/compare",
    response_model=CompareOut,
    dependencies=[Read],
    responses={404: {"model": Message}, 422: {"model": Message}},
)
def compare_runs(
    s: SessionDep,
    manager: ManagerDep,
    ids: Annotated[list[str] | None, Query(max_length=64, description="run ids: ids=1,2 or ids=1&ids=2")] = None,
) -> CompareOut:
    """Two to six runs side by side: trajectories, score over time, checkpoint times, interventions,
    recoveries. Runs of different missions compare too (``same_mission`` says so)."""
    try:
        run_ids = parse_ids([i[:200] for i in ids or []])
    except ValueError as exc:
        raise HTTPException(422, str(exc)) from None
    runs = {r.id: r for r in s.exec(select(Run).where(Run.id.in_(run_ids))).all()}  # type: ignore[union-attr]
    missing = [i for i in run_ids if i not in runs]
    if missing:
        raise HTTPException(404, f"run{'s' if len(missing) > 1 else ''} {', '.join(map(str, missing))} not found")
    missions: dict[int, Mission] = {}
    for r in runs.values():
        m = s.get(Mission, r.mission_id)
        if m is None:
            raise HTTPException(404, f"mission {r.mission_id} of run {r.id} not found")
        missions[r.mission_id] = m
    facts = run_facts(s, run_ids)
    frame_mission = missions[runs[run_ids[0]].mission_id]
    frame = mission_origin(frame_mission)
    out = []
    for rid in run_ids:
        run, mission = runs[rid], missions[runs[rid].mission_id]
        sup = manager.get(rid)
        trajectory = list(sup.trajectory) if sup is not None else list(run.trajectory or [])
        elapsed = sup.elapsed_s if sup is not None else run.elapsed_s
        score = sup.score() if sup is not None else run.score
        entry = compare_entry(
            run,
            mission,
            trajectory,
            list(s.exec(select(CheckpointEvent).where(CheckpointEvent.run_id == rid)).all()),
            list(s.exec(select(Intervention).where(Intervention.run_id == rid).order_by(Intervention.id)).all()),  # type: ignore[arg-type]
            list(
                s.exec(
                    select(RunEvent)
                    .where(
                        RunEvent.run_id == rid,
                        RunEvent.kind.in_(("stuck", "recovery_end", "collision_guard", "intervention_start")),  # type: ignore[attr-defined]
                    )
                    .order_by(RunEvent.id)  # type: ignore[arg-type]
                ).all()
            ),
            float(elapsed),
            score,
        )
        entry["trajectory"] = reframe(entry["trajectory"], mission_origin(mission), frame)
        out.append(CompareRunOut(run=run_out(s, run, manager, facts), **entry))
    order = list(dict.fromkeys(runs[i].mission_id for i in run_ids))
    return CompareOut(
        runs=out,
        missions=[mission_out(s, missions[m]) for m in order],
        same_mission=len(order) == 1,
        frame_mission_id=int(frame_mission.id),  # type: ignore[arg-type]
        max_runs=MAX_COMPARE,
    )


@router.get("/{run_id}", response_model=RunOut, dependencies=[Read], responses=_404)
def show_run(run_id: int, s: SessionDep, manager: ManagerDep) -> RunOut:
    return run_out(s, get_run(s, run_id), manager)


async def _control(run_id: int, s: SessionDep, manager: ManagerDep, action: str) -> RunOut:
    # the action first, on the event loop from the manager's state: neither a failing database nor busy
    # request threads may delay a pause or a stop
    sup = manager.get(run_id)
    if sup is None:
        return await run_in_threadpool(_inactive, run_id, s, manager, action)
    try:
        getattr(sup, action)()
    except RunStateError as exc:
        raise HTTPException(409, str(exc)) from None
    if action == "stop":
        await asyncio.to_thread(sup.done.wait, 10.0)  # not a request thread: those serve the reads
        s.expire_all()
    return await run_in_threadpool(lambda: run_out(s, get_run(s, run_id), manager))


def _inactive(run_id: int, s: SessionDep, manager: ManagerDep, action: str) -> RunOut:
    run = get_run(s, run_id)
    if action == "stop" and run.status in ACTIVE_STATUSES:  # a record no supervisor owns: end it
        run.status, run.reason = "interrupted", "no run was active for this record; ended on stop"
        s.add(run)
        s.commit()
        return run_out(s, run, manager)
    raise HTTPException(409, f"run {run_id} is not active ({run.status})")


@router.post("/{run_id}/pause", response_model=RunOut, dependencies=[Write], responses=_409)
async def pause_run(run_id: int, s: SessionDep, manager: ManagerDep) -> RunOut:
    """Hold the robot (it gets stops); perception and the live view go on."""
    return await _control(run_id, s, manager, "pause")


@router.post("/{run_id}/resume", response_model=RunOut, dependencies=[Write], responses=_409)
async def resume_run(run_id: int, s: SessionDep, manager: ManagerDep) -> RunOut:
    """Resume a paused run (after the operator, an e-stop, or a lost link once the rover answers again)."""
    return await _control(run_id, s, manager, "resume")


@router.post("/{run_id}/stop", response_model=RunOut, dependencies=[Write], responses=_409)
async def stop_run(run_id: int, s: SessionDep, manager: ManagerDep) -> RunOut:
    """End the run: the navigator sends a stop and the score is stored."""
    return await _control(run_id, s, manager, "stop")


@router.get("/{run_id}/score", response_model=ScoreOut, dependencies=[Read], responses=_404)
def run_score_route(run_id: int, s: SessionDep, manager: ManagerDep) -> ScoreOut:
    run = get_run(s, run_id)
    sup = manager.get(run_id)
    if sup is not None:
        return ScoreOut.model_validate(sup.score())
    if run.score:
        return ScoreOut.model_validate(run.score)
    mission = s.get(Mission, run.mission_id)
    assert mission is not None
    n_iv = len(s.exec(select(Intervention.id).where(Intervention.run_id == run_id)).all())
    return ScoreOut.model_validate(
        run_score(
            rules_name=mission.rules,
            points=mission.points,
            checkpoints_total=len(mission.checkpoints),
            reached_times_s=[],
            interventions=n_iv,
            flipped=run.flipped,
            elapsed_s=run.elapsed_s,
            time_limit_s=mission.time_limit_s,
        )
    )


@router.get("/{run_id}/events", response_model=list[EventOut], dependencies=[Read], responses=_404)
def run_events(
    run_id: int,
    s: SessionDep,
    after: int = Query(0, ge=0),
    limit: int = Query(1000, ge=1, le=10000),
    kind: str | None = Query(None, max_length=64),
) -> list[EventOut]:
    get_run(s, run_id)
    q = select(RunEvent).where(RunEvent.run_id == run_id, RunEvent.id > after).order_by(RunEvent.id).limit(limit)  # type: ignore[operator,arg-type]
    if kind:
        q = q.where(RunEvent.kind == kind)
    return [EventOut.model_validate(e) for e in s.exec(q).all()]


@router.get("/{run_id}/interventions", response_model=list[InterventionOut], dependencies=[Read], responses=_404)
def run_interventions(run_id: int, s: SessionDep) -> list[InterventionOut]:
    get_run(s, run_id)
    rows = s.exec(select(Intervention).where(Intervention.run_id == run_id).order_by(Intervention.id)).all()  # type: ignore[arg-type]
    return [InterventionOut.model_validate(r) for r in rows]


@router.get("/{run_id}/trajectory", dependencies=[Read], responses=_404)
def run_trajectory(run_id: int, s: SessionDep, manager: ManagerDep) -> dict:
    """``points``: ``[t_s, east_m, north_m, yaw_rad]`` in the mission's ENU frame (``MissionOut.origin``)."""
    run = get_run(s, run_id)
    sup = manager.get(run_id)
    if sup is not None:
        return {"points": list(sup.trajectory)}
    return {"points": run.trajectory or []}


def _recording_path(run: Run, manager: ManagerDep) -> Path | None:
    sup = manager.get(int(run.id))  # type: ignore[arg-type]
    if sup is not None and sup.recording_path is not None:
        return sup.recording_path
    return Path(run.recording_path) if run.recording_path else None


@router.get(
    "/{run_id}/recording", dependencies=[Read], responses={**_404, 200: {"content": {"application/octet-stream": {}}}}
)
def run_recording(run_id: int, s: SessionDep, manager: ManagerDep) -> Response:
    """The run's Rerun recording (``.rrd``); opens in the Rerun viewer."""
    run = get_run(s, run_id)
    path = _recording_path(run, manager)
    if path is None or not path.is_file():
        raise HTTPException(404, f"run {run_id} has no recording")
    data_dir = Path(manager.data_dir).resolve()
    if data_dir not in path.resolve().parents:
        raise HTTPException(404, f"run {run_id} has no recording")
    return FileResponse(
        path,
        media_type="application/octet-stream",
        filename=f"genie-run-{run_id}.rrd",
        headers={"Access-Control-Allow-Origin": "*"},
    )


@router.get("/compare/viewer", response_model=ViewerOut, dependencies=[Read], responses=_404)
def compare_viewer(
    request: Request,
    s: SessionDep,
    manager: ManagerDep,
    settings: SettingsDep,
    ids: Annotated[list[int], Query(min_length=2, max_length=8)],
) -> ViewerOut:
    """A Rerun web viewer link with the recordings of two or more finished runs loaded together."""
    viewer = manager.rerun
    if viewer is None or not viewer.running:
        return ViewerOut(url=None, live=False, reason="the Rerun viewer is off or failed")
    host = settings.host_for_links or request.url.hostname or "127.0.0.1"
    urls = []
    for run_id in ids:
        run = get_run(s, run_id)
        if not run.recording_path:
            raise HTTPException(409, f"run {run_id} has no recording")
        urls.append(str(request.url_for("run_recording", run_id=run_id).replace(hostname=host)))
    return ViewerOut(url=viewer.files_url(host, urls), live=False)


@router.get("/{run_id}/viewer", response_model=ViewerOut, dependencies=[Read], responses=_404)
def run_viewer(run_id: int, request: Request, s: SessionDep, manager: ManagerDep, settings: SettingsDep) -> ViewerOut:
    """A Rerun web viewer link: the live stream for the active run, the ``.rrd`` for a finished one."""
    run = get_run(s, run_id)
    viewer = manager.rerun
    if viewer is None or not viewer.running:
        why = "the Rerun viewer is off (GENIE_RERUN)" if viewer is None else f"the Rerun viewer failed: {viewer.error}"
        return ViewerOut(url=None, live=False, reason=why)
    host = settings.host_for_links or request.url.hostname or "127.0.0.1"
    if manager.get(run_id) is not None:
        return ViewerOut(url=viewer.live_url(host), live=True)
    if not run.recording_path:
        return ViewerOut(url=None, live=False, reason="no recording")
    rrd = str(request.url_for("run_recording", run_id=run_id).replace(hostname=host))
    return ViewerOut(url=viewer.file_url(host, rrd), live=False)
