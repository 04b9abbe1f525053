"""The live WebSocket's JSON messages (``/api/runs/{id}/live``), as models like the REST bodies.

Every message the server publishes is built from one of these, so its fields are declared once and the
OpenAPI-less socket has a schema (``LIVE_MESSAGE_SCHEMA``). Messages are dumped with ``exclude_unset``:
a field is in the JSON exactly when the sender set it (telemetry before the first fix has no position),
and ``type`` always.
Binary messages carry JPEG frames: the first byte is the kind (1 camera, 2 BEV), the rest the image.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter

from backend.schemas import MissionOut, RunOut, ScoreOut

Polyline = list[list[float]]


class _Msg(BaseModel):
    model_config = ConfigDict(extra="forbid")

    def dump(self) -> dict[str, Any]:
        return _dump(self)


def _dump(msg: BaseModel) -> dict[str, Any]:
    return {"type": msg.type, **msg.model_dump(mode="json", exclude_unset=True)}  # type: ignore[attr-defined]


class HelloMsg(_Msg):
    """First message on connect: the run and its mission as REST shows them."""

    type: Literal["hello"] = "hello"
    run: RunOut
    mission: MissionOut | None

    def dump(self) -> dict[str, Any]:  # the whole run and mission, defaults included, as REST shows them
        return {"type": "hello", **self.model_dump(mode="json", exclude={"type"})}


class CommandOut(BaseModel):
    linear: float
    angular: float
    reason: str


class GpsFix(BaseModel):
    lat: float
    lon: float
    east_m: float
    north_m: float
    sigma_m: float
    signal: float | None = None


class TelemetryMsg(_Msg):
    """About 5 Hz while a run drives: pose in the mission's ENU frame, the command, the rover's report."""

    type: Literal["telemetry"] = "telemetry"
    t: float
    target_index: int
    command: CommandOut
    frame_age_s: float
    cycle_ms: float | None
    reports_dropped: int
    distance_to_go_m: float | None
    east_m: float | None = None
    north_m: float | None = None
    yaw_rad: float | None = None
    heading_deg: float | None = None
    speed_mps: float | None = None
    position_sigma_m: float | None = None
    battery: float | None = None
    signal_level: float | None = None
    orientation_deg: float | None = None
    gps: GpsFix | None = None


class PlanMsg(_Msg):
    """With each live frame: the plan in the robot frame (metres, x right, y forward) and the route."""

    type: Literal["plan"] = "plan"
    t: float
    status: str | None
    candidates: list[Polyline | None]  #: None where a path has fewer than two points
    branches: list[Polyline | None]
    chosen: Polyline | None
    goal_xy_m: list[float] | None
    route: Polyline | None = None


class EventMsg(_Msg):
    """A run event as stored (``GET /api/runs/{id}/events`` has the same ``id``)."""

    type: Literal["event"] = "event"
    id: int | None
    t: float
    kind: str
    data: dict[str, Any]


class RunStateMsg(_Msg):
    type: Literal["run_state"] = "run_state"
    status: str
    reason: str
    link_back: bool | None = None  #: after a link loss: the rover answers again, the operator may resume
    intervention_active: bool


class AttentionMsg(_Msg):
    """The navigator asks for an intervention (recovery exhausted), with where it stands."""

    type: Literal["attention"] = "attention"
    message: str
    east_m: float  #: in the navigator's frame
    north_m: float
    checkpoint: int  #: the checkpoint it was driving to (1-based)


class ScoreMsg(ScoreOut):  # type: ignore[misc, valid-type]
    model_config = ConfigDict(extra="forbid")
    type: Literal["score"] = "score"

    def dump(self) -> dict[str, Any]:
        return _dump(self)


LiveMessage = Annotated[
    HelloMsg | TelemetryMsg | PlanMsg | EventMsg | RunStateMsg | AttentionMsg | ScoreMsg,
    Field(discriminator="type"),
]
LIVE_MESSAGE = TypeAdapter(LiveMessage)
LIVE_MESSAGE_SCHEMA = LIVE_MESSAGE.json_schema()
