"""Missions: upload (any format the ``missions`` readers know), list, show, original file, delete."""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, HTTPException, Request, Response, UploadFile, status
from sqlmodel import Session, select
from starlette.concurrency import run_in_threadpool

from backend.api.deps import Read, SessionDep, SettingsDep, Write
from backend.api.views import mission_out
from backend.models import ACTIVE_STATUSES, Mission, Run, utcnow
from backend.schemas import Message, MissionOut
from backend.services.missions import UploadError, to_row
from backend.services.parse_sandbox import parse_isolated
from missions import Mission as MissionSpec

router = APIRouter(prefix="/api/missions", tags=["missions"])

_ERRORS = {
    401: {"model": Message, "description": "no token"},
    403: {"model": Message, "description": "wrong token"},
    413: {"model": Message, "description": "file too large"},
    422: {"model": Message, "description": "invalid mission file (the message names file, line and problem)"},
    429: {"model": Message, "description": "too many uploads are being read at once"},
}


async def _read_limited(file: UploadFile, limit: int) -> bytes:
    data = await file.read(limit + 1)
    return data


@router.post(
    "", status_code=status.HTTP_201_CREATED, response_model=MissionOut, dependencies=[Write], responses=_ERRORS
)
async def upload_mission(request: Request, file: UploadFile, s: SessionDep, settings: SettingsDep) -> MissionOut:
    """Upload a mission file (multipart field ``file``): SDK checkpoints JSON, GPX, QGroundControl ``.plan``,
    CSV (``lat,lon[,name]``) or the native YAML. Nothing is stored unless the whole file is valid."""
    raw = await _read_limited(file, settings.max_upload_bytes)
    # read in a child process with time and memory limits, stored from a worker thread: neither the parse
    # nor the database write ever runs on the event loop the e-stop and the live streams use
    try:
        # its own thread pool, not the request threads: a parse may wait seconds for its child
        mission, name, fmt = await asyncio.to_thread(parse_isolated, file.filename, raw, settings.max_upload_bytes)
    except UploadError as exc:
        raise HTTPException(exc.status, str(exc)) from None
    return await run_in_threadpool(_store, s, mission, name, fmt, raw)


def _store(s: Session, mission: MissionSpec, name: str, fmt: str, raw: bytes) -> MissionOut:
    row = to_row(mission, name, fmt, raw)
    s.add(row)
    s.commit()
    s.refresh(row)
    return mission_out(s, row)


@router.get("", response_model=list[MissionOut], dependencies=[Read])
def list_missions(s: SessionDep) -> list[MissionOut]:
    rows = s.exec(select(Mission).where(Mission.deleted_at == None).order_by(Mission.id.desc())).all()  # type: ignore[union-attr]  # noqa: E711
    return [mission_out(s, r) for r in rows]


def _get(s: SessionDep, mission_id: int) -> Mission:
    row = s.get(Mission, mission_id)
    if row is None or row.deleted_at is not None:
        raise HTTPException(404, f"mission {mission_id} not found")
    return row


@router.get("/{mission_id}", response_model=MissionOut, dependencies=[Read], responses={404: {"model": Message}})
def get_mission(mission_id: int, s: SessionDep) -> MissionOut:
    return mission_out(s, _get(s, mission_id))


@router.get("/{mission_id}/file", dependencies=[Read], responses={404: {"model": Message}})
def mission_file(mission_id: int, s: SessionDep) -> Response:
    """The file exactly as uploaded."""
    row = _get(s, mission_id)
    return Response(
        row.original,
        media_type="application/octet-stream",
        headers={"Content-Disposition": f'attachment; filename="{row.filename}"'},
    )


@router.delete(
    "/{mission_id}", status_code=204, dependencies=[Write], responses={404: {"model": Message}, 409: {"model": Message}}
)
def delete_mission(mission_id: int, s: SessionDep) -> Response:
    """Delete a mission (409 while an active run uses it). Runs that used it keep it in their record:
    the mission is hidden from the list, not erased."""
    row = _get(s, mission_id)
    active = s.exec(select(Run.id).where(Run.mission_id == mission_id, Run.status.in_(ACTIVE_STATUSES))).first()  # type: ignore[attr-defined]
    if active is not None:
        raise HTTPException(409, f"mission {mission_id} is in use by active run {active}")
    row.deleted_at = utcnow()
    s.add(row)
    s.commit()
    return Response(status_code=204)
