"""Scenario files: which world, route, weather, time of day, robot, sensor noise, link and clock.

YAML, validated with pydantic so that an unknown or mistyped field fails loading with a message that
names it (``world.seed: Input should be a valid integer``). The format is documented in
``missions/scenarios/README.md``; :func:`load_scenario` and :func:`parse_scenario` are the entry points.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from genie.geometry.robots import ROBOT_PROFILES


class ScenarioError(ValueError):
    """A scenario file is missing, not YAML, or has a bad field (the message names it)."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class LatLon(_Strict):
    lat: float = Field(ge=-90, le=90)
    lon: float = Field(ge=-180, le=180)


class WorldConfig(_Strict):
    layout: Literal["campus", "park", "city"] = "campus"
    seed: int = 0
    size_m: float = Field(200.0, ge=40, le=600)
    resolution_m: float = Field(0.05, ge=0.02, le=0.2)
    origin: LatLon = LatLon(lat=51.4988, lon=-0.1749)
    pedestrians: int = Field(6, ge=0, le=200)
    clutter: float = Field(1.0, ge=0, le=5)
    trees: int = Field(60, ge=0, le=2000)
    puddles: float = Field(1.0, ge=0, le=10)
    #: campus: spurs that end nowhere (1 = the layout's own dead end; up to 3)
    dead_ends: int = Field(1, ge=0, le=3)
    #: city: road segments a building closes (T junctions), per block along a side; never a whole street
    closed_streets: float = Field(0.5, ge=0, le=1)
    #: campus: the material of the loop and its spokes (default paved)
    path_surface: Literal["paved", "sidewalk", "gravel", "plaza"] = "paved"
    #: daylight mean colour of named materials ({sidewalk: [r, g, b]}), instead of the material table's
    surface_colours: dict[str, tuple[int, int, int]] = Field(default_factory=dict)

    @field_validator("surface_colours")
    @classmethod
    def _colours(cls, v: dict[str, tuple[int, int, int]]) -> dict[str, tuple[int, int, int]]:
        from genie.sim.materials import material_id

        for name, rgb in v.items():
            material_id(name)
            if not all(0 <= c <= 255 for c in rgb):
                raise ValueError(f"surface_colours.{name}: each channel must be within 0..255, got {list(rgb)}")
        return v


class StartPose(_Strict):
    east_m: float
    north_m: float
    heading_deg: float = Field(0.0, ge=0, lt=360)


class RobotConfig(_Strict):
    profile: str = "earth_rover_zero"
    rear_camera: bool | None = None  #: default: the Mini(+) has one, the Zero not
    #: render the front camera at this fraction of the profile's resolution (the intrinsics scaled with
    #: it). 1 = the real rover's frames; the mission-suite evaluation uses less for speed, since the
    #: navigator works on a 256-px-wide image whatever the camera sends.
    front_camera_scale: float = Field(1.0, ge=0.25, le=1.0)
    #: the real camera's mount and lens against the profile's (which the navigator assumes): a robot built
    #: within tolerance, seen by a navigator that does not know it
    camera_height_offset_m: float = Field(0.0, ge=-0.05, le=0.05)
    camera_pitch_offset_deg: float = Field(0.0, ge=-5, le=5)
    lens_focal_scale: float = Field(1.0, ge=0.9, le=1.1)
    start: StartPose | None = None
    battery_pct: float = Field(96.0, ge=0, le=100)

    @field_validator("profile")
    @classmethod
    def _known(cls, v: str) -> str:
        if v not in ROBOT_PROFILES:
            raise ValueError(f"unknown robot profile {v!r}; known: {', '.join(sorted(ROBOT_PROFILES))}")
        return v


class MissionConfig(_Strict):
    slug: str | None = None  #: default ``sim-<scenario name>``
    checkpoints: int | None = Field(None, ge=1, le=100)  #: spread this many along the route
    checkpoint_list: list[LatLon] | None = None  #: or give them explicitly
    radius_m: float = Field(15.0, gt=0, le=200)  #: /checkpoint-reached accepts within this distance


class EnvironmentConfig(_Strict):
    time_of_day: str | float = "13:00"
    weather: Literal["clear", "overcast", "rain", "fog"] = "clear"
    glare: float = Field(0.0, ge=0, le=1)

    @field_validator("time_of_day")
    @classmethod
    def _time(cls, v: str | float) -> str | float:
        hours(v)
        return v


class SensorsConfig(_Strict):
    gps_noise_m: float | None = Field(None, ge=0, le=50)  #: default by profile (Zero 0.8, Mini 2.0)
    gps_bias_m: float | None = Field(None, ge=0, le=50)
    gps_jump_prob: float | None = Field(None, ge=0, le=1)
    gps_jump_m: float = Field(8.0, ge=0, le=200)
    compass_noise_deg: float | None = Field(None, ge=0, le=90)
    compass_bias_deg: float | None = Field(None, ge=0, le=90)


class LinkConfig(_Strict):
    latency_ms: float = Field(120.0, ge=0, le=10000)  #: one way, rover ⇄ SDK
    jitter_ms: float = Field(40.0, ge=0, le=5000)
    loss: float = Field(0.01, ge=0, le=1)  #: command / telemetry message loss
    fps: float = Field(4.0, ge=0.5, le=30)  #: camera frames per second (ERC: 3–5)
    telemetry_hz: float = Field(5.0, gt=0, le=10)
    jpeg_quality: int = Field(55, ge=5, le=100)
    frame_drop: float = Field(0.03, ge=0, le=1)
    late_frame_prob: float = Field(0.03, ge=0, le=1)
    late_frame_ms: float = Field(900.0, ge=0, le=10000)
    signal_level: int = Field(4, ge=0, le=5)
    effects: bool = True  #: rain streaks, glare, motion blur, noise on frames


class ClockConfig(_Strict):
    mode: Literal["realtime", "fast", "lockstep"] = "realtime"
    speed: float = Field(1.0, gt=0, le=1000)
    epoch: float | None = None


class Scenario(_Strict):
    name: str = "default"
    description: str = ""
    points: int = Field(1, ge=1, le=10)  #: ERC-style difficulty
    world: WorldConfig = WorldConfig()
    robot: RobotConfig = RobotConfig()
    mission: MissionConfig | None = MissionConfig()  #: null = no mission configured (no gating)
    environment: EnvironmentConfig = EnvironmentConfig()
    sensors: SensorsConfig = SensorsConfig()
    link: LinkConfig = LinkConfig()
    clock: ClockConfig = ClockConfig()
    watchdog_s: float = Field(3.0, ge=0, le=60)  #: 0 = off, as CONTROL_WATCHDOG_S
    strict_control: bool = False  #: reject out-of-range /control values with 400 (the SDK clamps nowhere)

    @property
    def mission_slug(self) -> str | None:
        if self.mission is None:
            return None
        return self.mission.slug or f"sim-{self.name}"

    @property
    def has_rear_camera(self) -> bool:
        if self.robot.rear_camera is not None:
            return self.robot.rear_camera
        return "mini" in self.robot.profile


def hours(value: str | float) -> float:
    """'HH:MM' or a number of hours → hours in [0, 24]."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        h = float(value)
    elif isinstance(value, str) and (m := re.fullmatch(r"(\d{1,2}):(\d{2})", value.strip())):
        h = int(m.group(1)) + int(m.group(2)) / 60.0
        if int(m.group(2)) >= 60:
            raise ValueError(f"time_of_day {value!r}: minutes must be < 60")
    else:
        raise ValueError(f"time_of_day must be 'HH:MM' or hours, got {value!r}")
    if not 0 <= h <= 24:
        raise ValueError(f"time_of_day must be within 00:00..24:00, got {value!r}")
    return h


def _format(err: ValidationError, source: str) -> str:
    lines = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "(top level)"
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown field"
        lines.append(f"{loc}: {msg}")
    return f"scenario {source}: " + "; ".join(lines)


def parse_scenario(data: Any, source: str = "<dict>") -> Scenario:
    """Validate a mapping (e.g. from YAML or a /sim/scenario request)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario {source}: the top level must be a mapping, got {type(data).__name__}")
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(_format(exc, source)) from None


def load_scenario(path: str | Path) -> Scenario:
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file {path} not found")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f"scenario {path}: not valid YAML: {exc}") from None
    scenario = parse_scenario(data, str(path))
    if isinstance(data, dict) and "name" not in data:
        scenario = scenario.model_copy(update={"name": path.stem})
    return scenario


def bundled_dir() -> Path:
    """``missions/scenarios`` of this checkout."""
    return Path(__file__).resolve().parents[2] / "missions" / "scenarios"


def bundled() -> dict[str, Path]:
    return {p.stem: p for p in sorted(bundled_dir().glob("*.yaml"))}
