"""Request and response bodies of the API (pydantic), with the examples OpenAPI shows."""

from __future__ import annotations

import dataclasses
import datetime as dt
import typing
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, create_model

from missions.scoring import ScoreBreakdown


def _utc(v: dt.datetime | None) -> dt.datetime | None:
    """SQLite hands back naive datetimes; every time the API shows is UTC with its offset."""
    if v is not None and v.tzinfo is None:
        return v.replace(tzinfo=dt.UTC)
    return v


Utc = Annotated[dt.datetime, AfterValidator(_utc)]

STRATEGIES = ("fusion", "no_fusion", "kmeans_only", "euclidean")
CONTROLS = ("continuous", "stop-and-go")
PERCEPTIONS = ("ground", "classical", "samtp")


class _Out(BaseModel):
    model_config = ConfigDict(from_attributes=True)


class CheckpointOut(BaseModel):
    sequence: int
    lat: float
    lon: float
    name: str = ""
    radius_m: float | None = None


class LatLonOut(BaseModel):
    lat: float
    lon: float


class MissionOut(_Out):
    id: int
    name: str
    description: str
    filename: str
    format: str
    points: int
    radius_m: float
    rules: str
    time_limit_s: float | None
    scenario: str | None
    created_at: Utc
    checkpoints: list[CheckpointOut]
    origin: LatLonOut
    checkpoints_enu: list[list[float]]
    runs: int = 0


class CheckpointIn(BaseModel):
    """One checkpoint as the map editor sends it; ranges are checked by the mission readers' own rules."""

    model_config = ConfigDict(extra="forbid", strict=True)
    lat: float
    lon: float
    name: str = Field("", max_length=200)
    radius_m: float | None = None  #: None = the mission's default


class MissionEdit(BaseModel):
    """A mission drawn or edited in the dashboard: what the native YAML format holds (minus checkpoint ids)."""

    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        json_schema_extra={
            "examples": [
                {
                    "name": "Campus loop",
                    "radius_m": 15,
                    "rules": "erc",
                    "checkpoints": [
                        {"lat": 51.49845403, "lon": -0.17424602, "name": "CP1"},
                        {"lat": 51.49914597, "lon": -0.17424601, "name": "CP2", "radius_m": 8},
                    ],
                }
            ]
        },
    )
    name: str = Field(max_length=200)
    description: str = Field("", max_length=2000)
    radius_m: float = 15.0
    points: int = Field(1, ge=1, le=10)
    rules: str = Field("erc", max_length=64)
    time_limit_s: float | None = None
    scenario: str | None = Field(None, max_length=64)
    checkpoints: list[CheckpointIn]


class RoverImport(BaseModel):
    """Which rover's SDK to ask for its checkpoints (``GET /checkpoints-list``), and the new mission's name."""

    model_config = ConfigDict(extra="forbid", strict=True, json_schema_extra={"examples": [{"rover": "sim"}]})
    rover: str = Field(max_length=32)
    name: str | None = Field(None, max_length=200)


def _score_fields() -> dict[str, Any]:
    """:class:`missions.scoring.ScoreBreakdown`'s fields, so the API's score cannot drift from the scorer's.
    ``timed_out`` and ``rules`` get defaults: scores stored before they existed still load."""
    hints = typing.get_type_hints(ScoreBreakdown)
    out: dict[str, Any] = {}
    for f in dataclasses.fields(ScoreBreakdown):
        if f.default_factory is not dataclasses.MISSING:
            out[f.name] = (hints[f.name], Field(default_factory=f.default_factory))
        else:
            out[f.name] = (hints[f.name], f.default if f.default is not dataclasses.MISSING else ...)
    out["timed_out"] = (bool, False)
    out["rules"] = (str, "erc")
    return out


#: the score of a run: the scorer's breakdown plus what the server adds (the penalty total, printable
#: lines, per-checkpoint times)
ScoreOut = create_model(
    "ScoreOut",
    **_score_fields(),
    penalty=(float, ...),
    lines=(list[str], Field(default_factory=list)),
    per_checkpoint=(list[dict[str, Any]], Field(default_factory=list)),
)


class RunCreate(BaseModel):
    model_config = ConfigDict(
        extra="forbid",
        strict=True,
        json_schema_extra={
            "examples": [{"mission_id": 1, "rover": "sim", "strategy": "fusion", "control": "continuous"}]
        },
    )
    mission_id: int = Field(ge=1, lt=2**63)
    rover: str = Field("sim", max_length=32)
    strategy: Literal["fusion", "no_fusion", "kmeans_only", "euclidean"] = "fusion"
    control: Literal["continuous", "stop-and-go"] = "continuous"
    perception: Literal["ground", "classical", "samtp"] | None = None  #: None = SAM-TP when a checkpoint is configured


class RunOut(_Out):
    id: int
    mission_id: int
    mission_name: str = ""
    rover: str
    strategy: str
    control: str
    perception: str
    status: str
    reason: str
    active: bool
    created_at: Utc
    started_at: Utc | None
    ended_at: Utc | None
    elapsed_s: float
    checkpoints_total: int
    checkpoints_reached: int
    interventions: int = 0
    intervention_active: bool = False
    score: ScoreOut | None = None
    has_recording: bool = False


class EventOut(_Out):
    id: int
    run_id: int
    t: float
    at: Utc
    kind: str
    data: dict[str, Any]


class InterventionCreate(BaseModel):
    model_config = ConfigDict(
        extra="forbid", json_schema_extra={"examples": [{"reason": "stuck on a kerb", "who": "alice"}]}
    )
    reason: str = Field("", max_length=500)
    who: str = Field("", max_length=100)


class InterventionEnd(BaseModel):
    model_config = ConfigDict(extra="forbid")
    note: str = Field("", max_length=500)


class InterventionOut(_Out):
    id: int
    run_id: int
    started_at: Utc
    ended_at: Utc | None
    reason: str
    who: str
    note: str
    requested_by_robot: bool = False


class Teleop(BaseModel):
    # strict: ``true`` is not 1.0, ``"0.5"`` is not a number
    model_config = ConfigDict(
        extra="forbid", strict=True, json_schema_extra={"examples": [{"linear": 0.5, "angular": 0.0}]}
    )
    linear: float = Field(ge=-1, le=1, allow_inf_nan=False)
    angular: float = Field(ge=-1, le=1, allow_inf_nan=False)


class RoverOut(BaseModel):
    id: str
    name: str
    kind: str
    url: str | None
    active_run_id: int | None
    connected: bool


class EstopOut(BaseModel):
    rover: str
    stop_delivered: bool
    run_id: int | None


class ViewerOut(BaseModel):
    url: str | None
    live: bool
    reason: str = ""


class CompareIntervention(BaseModel):
    t_s: float | None  #: mission time it started
    duration_s: float | None  #: None while it is still open
    reason: str
    requested_by_robot: bool = False


class CompareInterventions(BaseModel):
    count: int
    total_s: float
    items: list[CompareIntervention]


class CompareRecovery(BaseModel):
    t_s: float
    reason: str | None  #: why the navigator judged itself stuck
    behaviour: str | None
    ok: bool | None  #: None: the behaviour had not ended when the run did


class CompareRecoveries(BaseModel):
    count: int
    succeeded: int
    items: list[CompareRecovery]


class CompareGuardStops(BaseModel):
    count: int
    t_s: list[float]


class CompareRunOut(BaseModel):
    """One run of a comparison; times are mission time (s), positions the frame of ``CompareOut.frame_mission_id``."""

    run_id: int
    run: RunOut
    mission_id: int
    trajectory: list[list[float]]  #: ``[t_s, east_m, north_m]``, thinned for drawing
    distance_m: float  #: along the whole stored trajectory
    duration_s: float
    checkpoint_times_s: list[float | None]  #: per checkpoint of the run's mission; None = not reached
    score_timeline: list[list[float]]  #: ``[t_s, score]`` at every change, ending at the run's score
    final_score: float | None
    max_score: float
    interventions: CompareInterventions
    recoveries: CompareRecoveries
    collision_guard_stops: CompareGuardStops  #: the collision guard stopped the rover before an obstacle


class CompareOut(BaseModel):
    runs: list[CompareRunOut]
    missions: list[MissionOut]  #: each mission of the runs once, in the order of the runs
    same_mission: bool
    frame_mission_id: int  #: every trajectory is in this mission's ENU frame (the first run's)
    max_runs: int


class Message(BaseModel):
    detail: str
