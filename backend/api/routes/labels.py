"""Labelling frames from runs: a run's kept frames, marks, proposal masks, labelled sets (the project's
dataset format) and fine-tune jobs of the ground model on a set."""

from __future__ import annotations

import base64
import binascii
from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response, status
from fastapi.responses import FileResponse
from pydantic import BaseModel, Field

from backend.api.deps import Read, SessionDep, SettingsDep, Write
from backend.models import Run
from backend.schemas import Message
from backend.services import labels as lb
from backend.services.finetune import FineTuneJobs, JobError

router = APIRouter(prefix="/api", tags=["labels"])
_404 = {404: {"model": Message}}
_422 = {404: {"model": Message}, 422: {"model": Message}}


class MarkBody(BaseModel):
    indices: list[int] = Field(min_length=1, max_length=10_000)
    marked: bool = True


class LabelBody(BaseModel):
    run_id: int = Field(ge=1)
    index: int = Field(ge=0)
    #: the mask as a PNG, base64 (a ``data:image/png;base64,`` prefix is accepted): > 127 = reachable ground
    mask: str = Field(min_length=8)
    proposal: str | None = Field(None, max_length=64)  #: the model whose proposal the label started from
    edited: bool | None = None  #: whether the proposal was changed before saving


class FineTuneBody(BaseModel):
    steps: int = Field(10, ge=1, le=500)
    pixels_per_frame: int = Field(1200, ge=50, le=20_000)


def jobs(request: Request) -> FineTuneJobs:
    st = request.app.state
    if getattr(st, "finetune", None) is None:
        st.finetune = FineTuneJobs(st.settings.data_dir)
    return st.finetune


JobsDep = Annotated[FineTuneJobs, Depends(jobs)]


def _run(s: SessionDep, run_id: int) -> Run:
    run = s.get(Run, run_id)
    if run is None:
        raise HTTPException(404, f"run {run_id} not found")
    return run


@router.get("/runs/{run_id}/frames", dependencies=[Read], responses=_422)
def list_frames(
    run_id: int,
    s: SessionDep,
    settings: SettingsDep,
    set_: Annotated[str | None, Query(alias="set", max_length=64)] = None,
) -> dict[str, Any]:
    """The frames the run kept (``index``, ``t`` in run seconds, ``marked``; ``labelled`` in the set named by
    ``?set=``) and how they were kept (``info``: budget, stride, ``budget_reached``)."""
    _run(s, run_id)
    return lb.run_frames(settings.data_dir, run_id, set_)


@router.get(
    "/runs/{run_id}/frames/{index}/image",
    dependencies=[Read],
    responses={**_404, 200: {"content": {"image/jpeg": {}}}},
)
def frame_image(run_id: int, index: int, settings: SettingsDep) -> Response:
    """One kept frame (JPEG, as stored)."""
    _, path = lb.frame_record(settings.data_dir, run_id, index)
    return FileResponse(path, media_type="image/jpeg", headers={"Cache-Control": "private, max-age=3600"})


@router.post("/runs/{run_id}/frames/marks", dependencies=[Write], responses=_422)
def mark_frames(run_id: int, body: MarkBody, s: SessionDep, settings: SettingsDep) -> dict[str, Any]:
    """Mark (``marked: true``) or unmark frames for labelling; answers the run's marked frames."""
    _run(s, run_id)
    return {"run_id": run_id, "marked": lb.set_marks(settings.data_dir, run_id, body.indices, body.marked)}


@router.get(
    "/runs/{run_id}/frames/{index}/proposal",
    dependencies=[Read],
    responses={**_404, 200: {"content": {"image/png": {}}}},
)
def frame_proposal(run_id: int, index: int, s: SessionDep, settings: SettingsDep) -> Response:
    """The perception model's reachable ground on the frame as a PNG mask (255 = ground): the run's own
    perception (SAM-TP where a checkpoint is configured), else the classical model. ``X-Genie-Model``
    names the model."""
    run = _run(s, run_id)
    _, path = lb.frame_record(settings.data_dir, run_id, index)
    perception = run.perception or "classical"
    mask, name = lb.proposal(path, perception, settings.samtp_checkpoint)
    return Response(lb.png_mask(mask), media_type="image/png", headers={"X-Genie-Model": name})


@router.get("/labels", dependencies=[Read])
def list_sets(settings: SettingsDep) -> list[dict[str, Any]]:
    """Labelled sets: name, image count, split sizes, runs they came from, whether the set checks out."""
    return lb.list_sets(settings.data_dir)


@router.get("/labels/{name}", dependencies=[Read], responses=_422)
def show_set(name: str, settings: SettingsDep) -> dict[str, Any]:
    return lb.describe(lb.set_dir(settings.data_dir, name, must_exist=True))


@router.post("/labels/{name}/frames", status_code=status.HTTP_201_CREATED, dependencies=[Write], responses=_422)
def save_label(name: str, body: LabelBody, s: SessionDep, settings: SettingsDep) -> dict[str, Any]:
    """Save one frame's label into the set (created on first use); the same frame again replaces it."""
    _run(s, body.run_id)
    raw = body.mask.split(",", 1)[1] if body.mask.startswith("data:") else body.mask
    try:
        png = base64.b64decode(raw, validate=True)
    except (binascii.Error, ValueError):
        raise HTTPException(422, "mask: not base64 (send the PNG as base64 or a data: URL)") from None
    extra = {k: v for k, v in (("proposal", body.proposal), ("edited", body.edited)) if v is not None}
    return lb.save_label(settings.data_dir, name, body.run_id, body.index, png, extra)


@router.get(
    "/labels/{name}/runs/{run_id}/frames/{index}/mask",
    dependencies=[Read],
    responses={**_422, 200: {"content": {"image/png": {}}}},
)
def label_mask(name: str, run_id: int, index: int, settings: SettingsDep) -> Response:
    """The saved label of a run's frame in the set (PNG, 255 = ground), to edit it again."""
    path = lb.label_mask(settings.data_dir, name, run_id, index)
    return FileResponse(path, media_type="image/png", headers={"Cache-Control": "no-store"})


@router.post(
    "/labels/{name}/finetune",
    status_code=status.HTTP_202_ACCEPTED,
    dependencies=[Write],
    responses={**_422, 409: {"model": Message, "description": "a fine-tune job is already running"}},
)
def start_finetune(name: str, body: FineTuneBody, settings: SettingsDep, fine: JobsDep) -> dict[str, Any]:
    """Fine-tune the ground model on the set's ``dev`` split, in a process of its own; poll
    ``/api/finetune/{job_id}`` for the step and the loss curve."""
    root: Path = lb.set_dir(settings.data_dir, name, must_exist=True)
    if not lb.describe(root)["images"]:
        raise HTTPException(422, f"labelled set {name!r} has no frames yet")
    try:
        job = fine.start(root, name, body.steps, body.pixels_per_frame)
    except JobError as exc:
        raise HTTPException(409, str(exc)) from None
    return job.view()


@router.get("/finetune/{job_id}", dependencies=[Read], responses=_404)
def show_finetune(job_id: int, fine: JobsDep) -> dict[str, Any]:
    job = fine.get(job_id)
    if job is None:
        raise HTTPException(404, f"fine-tune job {job_id} not found")
    return job.view()


@router.post("/finetune/{job_id}/cancel", dependencies=[Write], responses=_404)
def cancel_finetune(job_id: int, fine: JobsDep) -> dict[str, Any]:
    job = fine.cancel(job_id)
    if job is None:
        raise HTTPException(404, f"fine-tune job {job_id} not found")
    return job.view()
