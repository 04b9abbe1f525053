"""Missions: upload (any format the ``missions`` readers know), create or update from the dashboard's map
editor, import a rover's checkpoints, list, show, original file, export in any format, delete."""

from __future__ import annotations

import asyncio
import contextlib
import json
from typing import Literal

import httpx
from fastapi import APIRouter, HTTPException, Query, Request, Response, UploadFile, status
from sqlmodel import Session, select
from starlette.concurrency import run_in_threadpool

from backend.api.deps import ManagerDep, Read, SessionDep, SettingsDep, Write
from backend.api.views import mission_out
from backend.models import ACTIVE_STATUSES, Mission, Run, utcnow
from backend.schemas import Message, MissionEdit, MissionOut, RoverImport
from backend.services.missions import UploadError, edited_row, from_row, mission_from_edit, to_row
from backend.services.parse_sandbox import parse_isolated
from missions import Mission as MissionSpec
from missions.writers import CONTENT_TYPES, export_filename, write_mission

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


#: what an edit replaces: everything but the id, the creation time and the deletion mark
_EDITABLE = (
    "name",
    "description",
    "filename",
    "format",
    "sha256",
    "original",
    "checkpoints",
    "points",
    "radius_m",
    "rules",
    "time_limit_s",
    "scenario",
)
_EDIT_ERRORS = {
    401: _ERRORS[401],
    403: _ERRORS[403],
    422: {"model": Message, "description": "invalid mission (the message names the field and the problem)"},
}


@router.post(
    "/new", status_code=status.HTTP_201_CREATED, response_model=MissionOut, dependencies=[Write], responses=_EDIT_ERRORS
)
def create_mission(body: MissionEdit, s: SessionDep) -> MissionOut:
    """A mission drawn on the dashboard's map: checkpoints as JSON, checked as the file readers check them.
    Stored as native YAML (its "original file")."""
    try:
        mission = mission_from_edit(body)
    except UploadError as exc:
        raise HTTPException(exc.status, str(exc)) from None
    row = edited_row(mission)
    s.add(row)
    s.commit()
    s.refresh(row)
    return mission_out(s, row)


@router.put(
    "/{mission_id}",
    response_model=MissionOut,
    dependencies=[Write],
    responses={**_EDIT_ERRORS, 404: {"model": Message}, 409: {"model": Message}},
)
def update_mission(mission_id: int, body: MissionEdit, s: SessionDep) -> MissionOut:
    """Replace a mission's checkpoints and fields (same checks as creating one). 409 once a run has used it:
    a finished run is scored against the checkpoints it drove, so those stay; save the edit as a new mission."""
    row = _get(s, mission_id)
    used = s.exec(select(Run.id).where(Run.mission_id == mission_id)).first()
    if used is not None:
        raise HTTPException(
            409,
            f"mission {mission_id} was used by run {used}: its checkpoints are kept; save the edit as a new mission",
        )
    try:
        mission = mission_from_edit(body)
    except UploadError as exc:
        raise HTTPException(exc.status, str(exc)) from None
    new = edited_row(mission)
    for key in _EDITABLE:
        setattr(row, key, getattr(new, key))
    s.add(row)
    s.commit()
    s.refresh(row)
    return mission_out(s, row)


@router.post(
    "/import-rover",
    status_code=status.HTTP_201_CREATED,
    response_model=MissionOut,
    dependencies=[Write],
    responses={
        **_EDIT_ERRORS,
        404: {"model": Message, "description": "unknown rover"},
        409: {"model": Message, "description": "the rover's SDK has no started mission"},
        429: _ERRORS[429],
        502: {"model": Message, "description": "the rover is unreachable or sent an invalid list"},
    },
)
async def import_from_rover(body: RoverImport, s: SessionDep, settings: SettingsDep, manager: ManagerDep) -> MissionOut:
    """A new mission from the checkpoints a rover's SDK reports (``GET {rover_url}/checkpoints-list``), read by
    the SDK JSON reader in the same sandbox as an upload."""
    slot = manager.rovers.get(body.rover)
    if slot is None:
        raise HTTPException(404, f"rover {body.rover!r} not found; rovers: {', '.join(manager.rovers)}")
    if slot.url is None and hasattr(slot, "start"):  # the built-in simulator starts on first use
        await run_in_threadpool(slot.start)
    url = slot.url
    if not url:
        raise HTTPException(502, f"rover {body.rover!r} has no SDK address")
    raw = await _fetch_checkpoints(body.rover, url, settings.max_upload_bytes)
    filename = f"rover_{body.rover}_checkpoints.json"
    try:
        mission, name, fmt = await asyncio.to_thread(parse_isolated, filename, raw, settings.max_upload_bytes)
    except UploadError as exc:
        if exc.status == 429:
            raise HTTPException(429, str(exc)) from None
        raise HTTPException(502, f"rover {body.rover!r}: its checkpoints list is not valid: {exc}") from None
    mission.name = (body.name or "").strip() or f"{slot.name} checkpoints"
    return await run_in_threadpool(_store, s, mission, name, fmt, raw)


async def _fetch_checkpoints(rover: str, url: str, limit: int) -> bytes:
    """The rover's ``/checkpoints-list`` body, at most ``limit`` bytes; its errors as 409 / 502 naming them."""
    from genie.rover.stop import client_options

    where = f"rover {rover!r} at {url}"
    try:
        async with (
            httpx.AsyncClient(**client_options(url, 5.0)) as client,
            client.stream("GET", f"{url.rstrip('/')}/checkpoints-list") as r,
        ):
            raw = b""
            async for chunk in r.aiter_bytes():
                raw += chunk
                if len(raw) > limit:
                    raise HTTPException(502, f"{where}: the checkpoints list is larger than {limit} bytes")
    except httpx.HTTPError as exc:
        raise HTTPException(502, f"{where} is not reachable: {type(exc).__name__}: {exc}"[:300]) from None
    if r.status_code == 200:
        return raw
    detail = raw[:300].decode("utf-8", "replace")
    with contextlib.suppress(ValueError, AttributeError, RecursionError):  # the SDK's {"detail": ...}, if it is
        detail = str(json.loads(raw[:4000]).get("detail", detail))[:300]
    if r.status_code == 400:
        raise HTTPException(
            409, f"{where} has no started mission to list ({detail}); start one on the rover, then import"
        )
    raise HTTPException(502, f"{where}: GET /checkpoints-list answered {r.status_code}: {detail}")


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


@router.get(
    "/{mission_id}/export",
    dependencies=[Read],
    responses={
        200: {"description": "the mission as a file of that format", "content": {"application/octet-stream": {}}},
        404: {"model": Message},
    },
)
def export_mission(
    mission_id: int,
    s: SessionDep,
    fmt: Literal["sdk-json", "gpx", "qgc-plan", "csv", "yaml"] = Query("yaml", alias="format"),
) -> Response:
    """The stored mission written in ``format``; what a format cannot carry (names, radii, rules) is listed in
    ``missions.writers``. The file name's extension reads back as the same format when uploaded."""
    row = _get(s, mission_id)
    text = write_mission(from_row(row), fmt)
    return Response(
        text.encode(),
        media_type=CONTENT_TYPES[fmt],
        headers={"Content-Disposition": f'attachment; filename="{export_filename(row.name, fmt)}"'},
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
