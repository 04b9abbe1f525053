"""What goes in and out of the navigator: targets, the run result, one cycle's products, a status snapshot."""

from __future__ import annotations

import enum
from dataclasses import asdict, dataclass, field

import numpy as np

from genie.geometry.geo import LocalFrame
from genie.navigation.localization import Pose
from genie.planning import Plan
from genie.rover.base import Frame, Telemetry


class Status(enum.StrEnum):
    """How a run ended (``RunResult.status``)."""

    COMPLETED = "completed"
    TIMEOUT = "timeout"
    CANCELLED = "cancelled"
    ERROR = "error"
    LOST_LINK = "lost_link"
    STALE_FRAMES = "stale_frames"
    STUCK = "stuck"
    FLIPPED = "flipped"


STATUSES = tuple(s.value for s in Status)


class NavigatorError(RuntimeError):
    """The run cannot start (no checkpoints anywhere, no usable rover)."""


@dataclass(frozen=True)
class Target:
    sequence: int
    latitude: float
    longitude: float
    radius_m: float | None = None
    name: str = ""


@dataclass
class RunResult:
    status: str = Status.ERROR.value
    message: str = ""
    checkpoints_total: int = 0
    checkpoints_reached: int = 0
    reached_times_s: list[float] = field(default_factory=list)
    elapsed_s: float = 0.0
    distance_m: float = 0.0
    guard_stops: int = 0
    stalls: int = 0  #: collisions the camera missed (driving, but not moving)
    recoveries: int = 0
    interventions_requested: int = 0
    flipped: bool = False
    sdk_mission: bool = False
    frames: int = 0
    plans: int = 0
    no_path_plans: int = 0
    fallback_plans: int = 0  #: no whole path free: crept along the free start of the best candidate
    commands_sent: int = 0
    commands_refreshed: int = 0  #: sent by the command keeper while the loop was busy
    stop_sent: bool = False
    stopped_before_final_report: bool = False
    mean_cycle_ms: float = 0.0
    events: list[dict] = field(default_factory=list)
    trajectory: list[list[float]] = field(default_factory=list)  #: [t_s, east_m, north_m, yaw_rad]

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class CycleInfo:
    """What one perception cycle produced (for progress lines, recordings and the server's overlays)."""

    t: float
    frame: Frame
    traversability: np.ndarray
    bev: np.ndarray
    plan: Plan | None
    pose: Pose | None
    goal_xy_m: tuple[float, float] | None
    guard: bool
    target_index: int
    route_xy: np.ndarray | None = None  #: (N, 2) the route to the checkpoint in the navigator's ENU frame
    to_go_m: float | None = None  #: distance still to go to the checkpoint (along the route when there is one)
    frame_index: int = 0  #: new frames seen so far in the run (this one included)
    #: milliseconds per stage: perception, bev (wall cue and projection), guard, plan (map, route, planner), cycle
    timings_ms: dict[str, float] = field(default_factory=dict)
    telemetry: Telemetry | None = None  #: the rover's last report
    enu_frame: LocalFrame | None = None  #: the navigator's ENU frame (positions above), None before a fix


@dataclass(frozen=True)
class NavigatorStatus:
    """A read-only snapshot of a running navigator: what a supervisor shows and records, nothing to steer by.

    Positions are in the navigator's own ENU frame, ``frame``."""

    t: float  #: seconds since the run started
    target_index: int  #: checkpoints reached so far (the next one's index)
    targets: int
    command_linear: float
    command_angular: float
    command_reason: str
    distance_to_go_m: float | None  #: straight to the checkpoint
    last_cycle_ms: float | None
    frame: LocalFrame | None  #: the ENU frame of positions (None until the first GPS fix)
    pose: Pose | None  #: the fused pose
    telemetry: Telemetry | None  #: the rover's last report
    rover_time: float  #: the rover's clock now (its telemetry timestamps), for frame ages
    trajectory_points: int  #: how many points ``RunResult.trajectory`` holds
    recovering: str | None  #: the recovery behaviour running, if any
    hold_reason: str | None
