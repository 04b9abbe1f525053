"""Interventions: an operator takes over (ERC penalty per intervention); teleop passes through meanwhile."""

from __future__ import annotations

import contextlib

from fastapi import APIRouter, HTTPException, status
from sqlmodel import select

from backend.api.deps import ManagerDep, SessionDep, Write
from backend.api.routes.runs import get_run
from backend.models import Intervention, utcnow
from backend.schemas import InterventionCreate, InterventionEnd, InterventionOut, Message, Teleop
from backend.services.run import RunStateError

router = APIRouter(prefix="/api/runs/{run_id}", tags=["interventions"])
_409 = {404: {"model": Message}, 409: {"model": Message}}


@router.post(
    "/interventions",
    status_code=status.HTTP_201_CREATED,
    response_model=InterventionOut,
    dependencies=[Write],
    responses=_409,
)
def start_intervention(run_id: int, body: InterventionCreate, s: SessionDep, manager: ManagerDep) -> InterventionOut:
    """Start an intervention: the navigator holds, the rover's ``/interventions/start`` is called, and
    teleop commands pass through until it ends."""
    get_run(s, run_id)
    sup = manager.get(run_id)
    if sup is None:
        raise HTTPException(409, f"run {run_id} is not active")
    if sup.intervention_id is not None:
        raise HTTPException(409, f"intervention {sup.intervention_id} is already active")
    iv = Intervention(
        run_id=run_id, reason=body.reason.strip(), who=body.who.strip(), requested_by_robot=sup.robot_request_pending
    )
    try:
        sup.check_intervention_possible()
    except RunStateError as exc:
        raise HTTPException(409, str(exc)) from None
    # stored first: once the supervisor announces the intervention (live socket, status), reading it back
    # must find it
    s.add(iv)
    s.commit()
    s.refresh(iv)
    try:
        sup.start_intervention(int(iv.id))  # type: ignore[arg-type]
    except RunStateError as exc:  # the run ended in between: the record says so
        iv.ended_at, iv.note = utcnow(), f"refused: {exc}"
        s.add(iv)
        s.commit()
        raise HTTPException(409, str(exc)) from None
    sup.event("intervention_start", {"id": iv.id, "reason": iv.reason, "who": iv.who})
    return InterventionOut.model_validate(iv)


@router.post("/interventions/end", response_model=InterventionOut, dependencies=[Write], responses=_409)
def end_intervention(run_id: int, body: InterventionEnd, s: SessionDep, manager: ManagerDep) -> InterventionOut:
    get_run(s, run_id)
    sup = manager.get(run_id)
    iv = s.exec(select(Intervention).where(Intervention.run_id == run_id, Intervention.ended_at == None)).first()  # noqa: E711
    if iv is None:
        raise HTTPException(409, f"run {run_id} has no active intervention")
    if sup is not None and sup.intervention_id is None:
        raise HTTPException(409, "no intervention is active")
    iv.ended_at, iv.note = utcnow(), body.note.strip()
    s.add(iv)
    s.commit()  # stored before the supervisor announces the end (see start_intervention)
    s.refresh(iv)
    if sup is not None:
        with contextlib.suppress(RunStateError):  # ended meanwhile by the run's own end
            sup.end_intervention()
        sup.event("intervention_end", {"id": iv.id, "note": iv.note})
    return InterventionOut.model_validate(iv)


@router.post("/teleop", status_code=status.HTTP_202_ACCEPTED, dependencies=[Write], responses=_409)
def teleop(run_id: int, body: Teleop, s: SessionDep, manager: ManagerDep) -> dict:
    """One teleop command (+angular = turn left); it holds for GENIE_TELEOP_DEADMAN_S, then the rover stops."""
    get_run(s, run_id)
    sup = manager.get(run_id)
    if sup is None:
        raise HTTPException(409, f"run {run_id} is not active")
    try:
        sup.set_teleop(body.linear, body.angular)
    except RunStateError as exc:
        raise HTTPException(409, str(exc)) from None
    return {"ok": True, "linear": body.linear, "angular": body.angular}
