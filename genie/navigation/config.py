"""Every tuned number of the navigator, as a named field with its unit.

:class:`NavigatorConfig` groups them by the part that uses them: the collision guard, the checkpoint
protocol, stall watching and back-off, the run's exits, path choice, recovery behaviours. Field
overrides from the command line, the server and the evaluation go through
:meth:`NavigatorConfig.with_overrides`, which also takes the flat names the config had before it was
grouped (``guard_distance_m``, ``backoff_m``, ``stale_frame_abort_s`` …), so users' scripts keep working.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields, replace
from typing import Any, Literal

from genie.geometry.bev import BevProjector
from genie.geometry.grid import GridSpec
from genie.geometry.robots import RobotProfile
from genie.navigation.control.commands import ControlConfig
from genie.navigation.localization import LocalizationConfig
from genie.navigation.mapping.route import RouteConfig
from genie.navigation.turn_response import ResponseConfig
from genie.perception.wall_cue import WallCueConfig
from genie.planning import PlannerConfig


def navigator_planner(strategy: str = "fusion") -> PlannerConfig:
    """The BEV planner as the navigator runs it. A far dead end stays a plan here, its branches flagged
    ``dead_end``: the navigator answers ``no_path`` by creeping and then recovering, and with the planner's
    own default (a far dead end is ``no_path``) park_dead_end went from 4/4 in 595 s to 3/4 at the time
    limit (one lock-step run each); the robot learns the dead end by reaching it, as before."""
    return PlannerConfig(strategy=strategy, dead_end_is_no_path=False)  # type: ignore[arg-type]


@dataclass(frozen=True)
class GuardConfig:
    """The collision guard: a box in front of the footprint that must mostly read traversable."""

    distance_m: float = 0.8  #: how far the box reaches ahead of the footprint's front edge
    margin_m: float = 0.05  #: added to each side of the footprint's half width
    #: the box's far edge is pulled in by this: the BEV row there is already the camera's blurred near edge
    near_edge_trim_m: float = 0.25
    threshold: float = 0.5  #: a cell below this traversability counts as blocked
    blocked_fraction: float = 0.3  #: the guard trips when more than this share of the observed box is blocked
    min_cells: int = 10  #: fewer observed cells than this: no judgement (the box is mostly out of view)
    #: a fast model (the classical one unless the navigator is given another) judges every new frame for
    #: the guard alone, so a slow planning model costs plan age, never the guard's rate: "auto" while the
    #: planning model is slow, "always", or "off" (the planning cycle's own mask decides)
    fast_model: Literal["auto", "always", "off"] = "auto"
    #: with real time the planning model is slow once its perception took longer than this, or a cycle has
    #: been at work this long (about a frame period at 4 fps); with a stepped clock only an imposed
    #: ``perception_latency_s`` makes it slow, so a run repeats on any machine
    slow_model_s: float = 0.25


@dataclass(frozen=True)
class CheckpointConfig:
    """When and how a checkpoint is reported (the SDK's ``/checkpoint-reached`` protocol)."""

    radius_m: float = 15.0  #: assumed until the mission or the SDK's 400 says otherwise
    margin_m: float = 4.0  #: report when the fused pose is this far inside the radius
    #: ... or this far inside while recovering: stuck within the circle, the checkpoint is already there
    #: to take (reporting early in general makes the robot turn for the next one and cut corners)
    stuck_margin_m: float = 1.0
    #: a report is attempted no farther out than this (small radii: at least half of it, at most this)
    min_attempt_m: float = 2.0
    #: without an SDK mission (a mission file on a rover with none) a checkpoint counts at this share
    #: of its radius: nobody confirms it, so the fused pose must be well inside
    local_reach_fraction: float = 0.7
    retry_s: float = 2.0  #: at most one report this often
    final_stop_wait_s: float = 1.5  #: before the last report: wait this long for the rover to stop
    stopped_speed_mps: float = 0.05  #: ... or until it reports less than this


@dataclass(frozen=True)
class StallConfig:
    """A collision the camera missed, told from the rover's own speed and gyro, and backing off it.

    A stall is driving forward at ``cmd_mps`` or more while the rover reports less than ``speed_mps`` for
    ``stall_s``: a wall the mask called ground. It is remembered as an obstacle just ahead and recovery
    starts. Pinned is a turn in place (``|angular| >= pinned_angular``) or a drive that moves nothing —
    no speed and a gyro below ``pinned_yaw_rps`` — for ``stall_s``: the nose or a corner is against
    something, and turning in place swings that corner into it. Either way the robot backs straight off
    by ``backoff_m`` (at most ``backoff_s``) and goes on.
    """

    stall_s: float = 2.5  #: held this long while commanded to move: a stall (a kerb bump takes less)
    cmd_mps: float = 0.15  #: normalised linear command (not m/s): at or above it the robot is driving
    speed_mps: float = 0.03  #: the rover's reported speed below this is standing still
    pinned_angular: float = 0.2  #: normalised angular command at or above it is a turn in place
    pinned_yaw_rps: float = 0.05  #: gyro yaw rate below this is not turning
    speed_fresh_s: float = 1.0  #: a speed report older than this says nothing (no stall watch then)
    obstacle_ahead_m: float = 0.4  #: the missed obstacle is marked this far ahead of the footprint's front
    obstacle_radius_m: float = 0.5
    #: odometry over a stall is not trusted: the wheels may have turned all along (at least this many m)
    distrust_min_m: float = 1.0
    backoff_m: float = 0.4  #: reverse this far (clear of the footprint's corner swing) …
    backoff_s: float = 4.0  #: … or for at most this long
    backoff_linear: float = -0.4  #: normalised linear command while backing off


@dataclass(frozen=True)
class ExitConfig:
    """When the run holds still or ends because the rover stopped answering."""

    stale_frame_stop_s: float = 1.5  #: no new frame this long: hold still
    stale_frame_abort_s: float = 20.0  #: ... this long: end the run
    link_timeout_s: float = 8.0  #: no successful request this long: end the run (lost link)
    #: the IMU's mean vertical acceleration (g) over the last 20 readings below this: on its side or back
    flip_accel_g: float = 0.4
    final_stop_timeout_s: float = 5.0  #: each try of the last stop gives up after this long
    final_stop_tries: int = 3


@dataclass(frozen=True)
class PathChoiceConfig:
    """Which path of a plan to follow (see :mod:`genie.navigation.path_choice`)."""

    #: a chosen path shorter than this share of the BEV's forward extent is a stub …
    stub_fraction: float = 0.6
    #: … replaced by a branch that runs at least this share of it …
    full_fraction: float = 0.8
    #: … and ends within this of the goal bearing
    max_goal_angle_rad: float = math.radians(75.0)
    #: with no free path, creep along the free start of the candidate that gets furthest toward the goal
    creep_when_no_path: bool = True
    creep_min_free_m: float = 1.0  #: … at least this long
    creep_goal_weight_m: float = 1.5  #: metres of free length worth one radian of goal-bearing error
    creep_max_length_m: float = 4.0  #: free length beyond this earns nothing more


@dataclass(frozen=True)
class RecoveryConfig:
    """Stuck detection and the recovery behaviours (see :mod:`genie.navigation.behaviors`)."""

    no_path_cycles: int = 8  #: this many plans in a row with no path → stuck
    no_progress_s: float = 30.0  #: no progress toward the goal for this long → stuck
    progress_m: float = 1.5  #: progress means getting this much closer than the best so far
    guard_trips: int = 5  #: collision-guard stops within guard_window_s → stuck
    guard_window_s: float = 12.0  #: … counted over this window
    #: a route that grew by more than this (a blocked way, a dead end): progress counts from its new length
    route_rebase_m: float = 3.0
    #: the escalation at one stuck place: the n-th stuck event there runs ``escalation[(n - 1) % len]``;
    #: each backtrack walls off one more dead end, and the scan comes back every len-th time
    escalation: tuple[str, ...] = ("scan", "backtrack", "branch", "backtrack", "branch")
    #: recoveries at one place before asking for an intervention (an intervention costs points, and a
    #: run without an operator ends there)
    max_attempts: int = 10
    same_place_m: float = 6.0  #: a stuck event this close to the last one escalates
    # scan: turn in place in steps, replanning on a fresh frame after each
    scan_step_rad: float = math.radians(45.0)  #: each step turns this far (a new view per step)
    scan_steps: int = 8  #: a full turn at 45° steps; failed after it
    scan_turn_tolerance_rad: float = math.radians(8.0)  #: a scan step is reached within this
    #: the scan succeeds when a plan's path leads within this of the goal bearing
    scan_accept_rad: float = math.radians(70.0)
    scan_accept_at_m: float = 3.0  #: … measured at this distance along the path
    scan_timeout_s: float = 60.0
    # backtrack: mark a dead end ahead, drive back along the trail
    backtrack_m: float = 5.0  #: how far back along the trail to drive
    backtrack_arrive_m: float = 0.8  #: the trail point is reached this close
    backtrack_turn_rad: float = math.radians(30.0)  #: turn in place first when the trail point is farther off
    backtrack_speed_fraction: float = 0.6  #: of the nominal speed
    backtrack_timeout_s: float = 30.0
    dead_end_radius_m: float = 1.5  #: small: the route planner treats it as a wall, and a junction is near
    dead_end_ahead_m: float = 2.0  #: the dead end is marked this far ahead of where the robot stuck
    # branch: follow an untried branch of the last plan for a while
    branch_follow_m: float = 6.0  #: the subgoal is this far out along the branch: past the junction
    branch_timeout_s: float = 5.0  #: to choose one (a VLM may be asked)
    branch_probe_m: float = 3.0  #: a branch whose point this far out is a remembered dead end is skipped
    tried_heading_rad: float = math.radians(35.0)  #: a branch within this of one tried here counts as tried
    subgoal_reached_m: float = 1.5  #: the branch's subgoal is done this close …
    subgoal_timeout_s: float = 30.0  #: … or after this long
    #: after an operator intervention, dead ends this close are forgotten (the operator's judgement wins)
    intervention_clear_m: float = 10.0


@dataclass(frozen=True)
class NavigatorConfig:
    control: ControlConfig = field(default_factory=ControlConfig)  #: the controller: mode, speeds, gains
    planner: PlannerConfig = field(default_factory=lambda: navigator_planner())  #: the BEV planner
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)  #: stuck detection and behaviours
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)  #: the EKF's noise model
    route: RouteConfig = field(default_factory=RouteConfig)  #: the route over the remembered map
    #: the loop delay and turn rate, measured: heading loops add the turn still to come (Smith predictor)
    response: ResponseConfig = field(default_factory=ResponseConfig)
    guard: GuardConfig = field(default_factory=GuardConfig)  #: the collision guard
    checkpoints: CheckpointConfig = field(default_factory=CheckpointConfig)  #: reporting checkpoints
    stall: StallConfig = field(default_factory=StallConfig)  #: collisions the camera missed, backing off
    exits: ExitConfig = field(default_factory=ExitConfig)  #: holding still or ending on a silent rover
    paths: PathChoiceConfig = field(default_factory=PathChoiceConfig)  #: which path of a plan to follow
    tick_s: float = 0.1  #: command streaming period (~10 Hz)
    #: with real time, a command goes to the rover at least this often whatever the loop is waiting for (a
    #: slow model, a frame request that fails or hangs): the last command again while it is younger than
    #: ``command_hold_s``, a stop after that. The rover keeps its last command, and an SDK's watchdog that
    #: fires mid-mission stops it where it stands. None = off.
    command_refresh_s: float | None = 0.5
    command_hold_s: float = 1.0
    #: with real time, perception and planning run beside the loop, which keeps deciding and sending at
    #: ``tick_s`` on the newest plan and the odometry (a slow model then costs plan age, not command rate);
    #: with a stepped clock they stay in the loop, so simulated time never depends on this machine's speed
    perceive_concurrently: bool = True
    #: with a stepped clock, a perception cycle delivers its guard, map and plan this many simulated seconds
    #: after it started, as a model that slow would; the loop keeps deciding on the previous plan meanwhile
    #: and only the newest frame waits. Real time must leave it 0: there the model's own latency applies
    perception_latency_s: float = 0.0
    #: telemetry and frames are polled this often (the SDK has new telemetry at < 10 Hz and frames at
    #: 3–5 fps; asking every tick only loads the rover's link). Commands go out every tick.
    telemetry_poll_s: float = 0.15
    frame_poll_s: float = 0.15
    trajectory_every_s: float = 0.5  #: the run record keeps one pose this often
    pose_history: int = 200  #: poses kept to find the one a frame was taken at
    bev_grid: GridSpec = field(default_factory=lambda: GridSpec(120, 120, 8.0 / 120))
    #: traversability is resized to this (w, h) before the BEV projection (the projector is built for it)
    bev_image_size: tuple[int, int] = (256, 144)
    #: BEV cells farther ahead of the camera than this many camera heights are left unobserved: that
    #: ground lies within about four image rows of the horizon (at 256 x 144), where features blur into
    #: the sky and whatever stands on the horizon (a 0.25 m camera keeps its whole 8 m BEV, a 0.15 m one
    #: 4.8 m). None = off
    far_view_heights: float | None = 32.0
    #: ground cannot rise above the horizon: traversable surfaces that do are walls (None = off)
    wall_cue: WallCueConfig | None = field(default_factory=WallCueConfig)
    time_limit_s: float | None = None
    #: 1 = lamp on (night; the local map then weighs views by range, see LocalMap), None = leave it
    lamp: int | None = None
    #: turn in place to face the goal when it is more than this off the heading, until within the second
    align_goal_rad: float = math.radians(70.0)
    align_goal_done_rad: float = math.radians(20.0)
    #: a direction is free to turn to when, on the local map from ``probe_near_m`` to ``probe_far_m``
    #: along it, at most ``probe_blocked_fraction`` of the seen samples read below ``probe_threshold``
    probe_near_m: float = 0.6
    probe_far_m: float = 2.5
    probe_samples: int = 8
    probe_threshold: float = 0.5
    probe_blocked_fraction: float = 0.25

    def bev_projector(self, profile: RobotProfile) -> BevProjector:
        """The projector for this config's BEV grid and image size (the navigator's, and its recordings')."""
        w, h = self.bev_image_size
        return BevProjector(profile.camera.scaled(w, h), profile.mount, self.bev_grid)

    def with_overrides(self, overrides: dict[str, Any]) -> NavigatorConfig:
        """This config with fields replaced: top-level names, ``section.field`` names, or the flat names
        of fields that now live in a section (see :data:`FLAT_NAMES`). Unknown names are an error."""
        top: dict[str, Any] = {}
        sections: dict[str, dict[str, Any]] = {}
        names = {f.name for f in fields(self)}
        for key, value in overrides.items():
            if "." in key:
                section, name = key.split(".", 1)
            elif key in FLAT_NAMES:
                section, name = FLAT_NAMES[key]
            elif key in names:
                top[key] = value
                continue
            else:
                raise ValueError(f"NavigatorConfig has no field {key!r}")
            sub = getattr(self, section, None)
            if not dataclasses.is_dataclass(sub) or name not in {f.name for f in fields(sub)}:
                raise ValueError(f"NavigatorConfig has no field {key!r}")
            sections.setdefault(section, {})[name] = value
        for section, values in sections.items():
            top[section] = replace(getattr(self, section), **values)
        return replace(self, **top)


#: flat field names → (section, field), for overrides written before the config had sections
FLAT_NAMES: dict[str, tuple[str, str]] = {
    "guard_distance_m": ("guard", "distance_m"),
    "guard_margin_m": ("guard", "margin_m"),
    "guard_threshold": ("guard", "threshold"),
    "guard_blocked_fraction": ("guard", "blocked_fraction"),
    "checkpoint_radius_m": ("checkpoints", "radius_m"),
    "checkpoint_margin_m": ("checkpoints", "margin_m"),
    "checkpoint_stuck_margin_m": ("checkpoints", "stuck_margin_m"),
    "checkpoint_retry_s": ("checkpoints", "retry_s"),
    "final_stop_wait_s": ("checkpoints", "final_stop_wait_s"),
    "stale_frame_stop_s": ("exits", "stale_frame_stop_s"),
    "stale_frame_abort_s": ("exits", "stale_frame_abort_s"),
    "link_timeout_s": ("exits", "link_timeout_s"),
    "creep_when_no_path": ("paths", "creep_when_no_path"),
    "stall_s": ("stall", "stall_s"),
    "stall_cmd_mps": ("stall", "cmd_mps"),
    "stall_speed_mps": ("stall", "speed_mps"),
    "pinned_angular": ("stall", "pinned_angular"),
    "pinned_yaw_rps": ("stall", "pinned_yaw_rps"),
    "backoff_m": ("stall", "backoff_m"),
    "backoff_s": ("stall", "backoff_s"),
    "backoff_linear": ("stall", "backoff_linear"),
}
