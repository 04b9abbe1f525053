"""Rovers: what mission control can drive, and the emergency stop."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from starlette.concurrency import run_in_threadpool

from backend.api.deps import ManagerDep, Read, Write
from backend.schemas import EstopOut, Message, RoverOut

router = APIRouter(prefix="/api/rovers", tags=["rovers"])


@router.get("", response_model=list[RoverOut], dependencies=[Read])
async def list_rovers(manager: ManagerDep) -> list[RoverOut]:
    out = []
    for slot in manager.rovers.values():
        connected = await run_in_threadpool(slot.connected)
        out.append(
            RoverOut(
                id=slot.id,
                name=slot.name,
                kind=slot.kind,
                url=slot.url,
                active_run_id=slot.active_run_id,
                connected=connected,
            )
        )
    return out


@router.post("/{rover_id}/estop", response_model=EstopOut, dependencies=[Write], responses={404: {"model": Message}})
async def estop(rover_id: str, manager: ManagerDep) -> EstopOut:
    """Emergency stop: a stop command goes to the rover at once on its own connection; the active run
    (if any) is paused with reason ``e-stop`` so the navigator does not drive again until resumed."""
    if rover_id not in manager.rovers:
        raise HTTPException(404, f"rover {rover_id!r} not found; rovers: {', '.join(manager.rovers)}")
    return EstopOut(**await manager.estop(rover_id))
