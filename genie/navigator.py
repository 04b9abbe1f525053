"""The navigator: drives a :class:`~genie.rover.base.Rover` through a mission's GPS checkpoints.

One async loop, one tick every ``tick_s`` (10 Hz): read telemetry (→ EKF pose), fetch the newest frame,
and on every *new* frame run traversability → BEV → collision guard → local map → plan toward the next
checkpoint; then checkpoint protocol, stuck detection / recovery, and one ``/control`` command. Commands
are sent every tick, so they stream at ~10 Hz while moving (the rover keeps executing its last command).

Safety: every way out of :meth:`Navigator.run` — done, cancel, error, exception, lost link, stale frames,
time limit, flip, stuck — goes through one ``finally`` that sends a stop. Before the final checkpoint is
reported the robot is stopped first, because the SDK ends its session on success and rejects commands
after it.

The navigator only uses the SDK's API (and optional ground-truth perception passed in by evaluation);
simulator-only endpoints never appear here.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import re
import time
from collections import deque
from collections.abc import Awaitable, Callable
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Protocol

import cv2
import numpy as np

from genie.bev import BevProjector
from genie.control import (
    STOP,
    Command,
    ContinuousController,
    ControlConfig,
    StopAndGoController,
    bearing_of,
    lookahead_point,
    odom_to_robot,
    robot_to_odom,
    turn_command,
    twist_to_command,
)
from genie.geo import wrap_pi
from genie.grid import GridSpec
from genie.localization import LocalizationConfig, Localizer, OdometryConfig, Pose
from genie.planning import Plan, Planner, PlannerConfig
from genie.recovery import LocalMap, RecoveryConfig, RecoveryPlanner, StuckDetector
from genie.response import CommandResponse, ResponseConfig
from genie.robots import RobotProfile
from genie.route_planner import Route, RouteConfig, RoutePlanner
from genie.rover.base import Frame, MissionNotStarted, Rover, RoverError, RoverUnavailable, Telemetry
from genie.wall_cue import WallCue, WallCueConfig

STATUSES = ("completed", "timeout", "cancelled", "error", "lost_link", "stale_frames", "stuck", "flipped")
_RADIUS_RE = re.compile(r"within\s+([0-9.]+)\s*met", re.I)


class Clock(Protocol):
    """Where the navigator gets time from (real time, or a simulator's lock-step clock in evaluation)."""

    def now(self) -> float: ...

    async def sleep(self, seconds: float) -> None: ...


class RealClock:
    def now(self) -> float:
        return time.monotonic()

    async def sleep(self, seconds: float) -> None:
        await asyncio.sleep(max(0.0, seconds))


@dataclass(frozen=True)
class Target:
    sequence: int
    latitude: float
    longitude: float
    radius_m: float | None = None
    name: str = ""


@dataclass(frozen=True)
class NavigatorConfig:
    control: ControlConfig = field(default_factory=ControlConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)
    route: RouteConfig = field(default_factory=RouteConfig)
    #: the loop delay and turn rate, measured: heading loops add the turn still to come (Smith predictor)
    response: ResponseConfig = field(default_factory=ResponseConfig)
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
    #: telemetry and frames are polled every other tick (the SDK has new telemetry at < 10 Hz and frames
    #: at 3–5 fps; asking for them every tick only loads the rover's link). Commands go out every tick.
    telemetry_poll_s: float = 0.15
    frame_poll_s: float = 0.15
    bev_grid: GridSpec = field(default_factory=lambda: GridSpec(120, 120, 8.0 / 120))
    #: traversability is resized to this (w, h) before the BEV projection (the projector is built for it)
    bev_image_size: tuple[int, int] = (256, 144)
    #: BEV cells farther ahead of the camera than this many camera heights are left unobserved: that
    #: ground lies within about four image rows of the horizon (at 256 x 144), where features blur into
    #: the sky and whatever stands on the horizon. The ERZ's 0.25 m camera keeps its whole 8 m BEV; the
    #: Mini's 0.15 m one keeps 4.8 m (it read the far road ahead, and the sidewalk past a crossing, as
    #: walls, and its routes went round them onto the road: mini_city). None = off
    far_view_heights: float | None = 32.0
    #: ground cannot rise above the horizon: traversable surfaces that do are walls (None = off)
    wall_cue: WallCueConfig | None = field(default_factory=WallCueConfig)
    # collision guard: the near-front box, and how much of it may read low traversability
    guard_distance_m: float = 0.8
    guard_margin_m: float = 0.05
    guard_threshold: float = 0.5
    guard_blocked_fraction: float = 0.3
    # checkpoints
    checkpoint_radius_m: float = 15.0  #: assumed until the mission or the SDK's 400 says otherwise
    checkpoint_margin_m: float = 4.0  #: report when the fused pose is this far inside the radius
    #: ... or this far inside while recovering: stuck within the circle, the checkpoint is already there
    #: to take (reporting early in general makes the robot turn for the next one and cut corners)
    checkpoint_stuck_margin_m: float = 1.0
    checkpoint_retry_s: float = 2.0
    final_stop_wait_s: float = 1.5
    # exits
    stale_frame_stop_s: float = 1.5  #: no new frame this long: hold still
    stale_frame_abort_s: float = 20.0  #: ... this long: end the run
    link_timeout_s: float = 8.0  #: no successful request this long: end the run (lost link)
    time_limit_s: float | None = None
    #: 1 = lamp on (night; the local map then weighs views by range, see LocalMap), None = leave it
    lamp: int | None = None
    #: with no free path, creep along the free start of the candidate that gets furthest toward the goal
    creep_when_no_path: bool = True
    #: a stall (driving forward at >= stall_cmd_mps while the rover reports < stall_speed_mps for
    #: stall_s) is a collision the camera missed — a wall the mask called ground: it is remembered as an
    #: obstacle just ahead and recovery starts at once
    stall_s: float = 2.5
    stall_cmd_mps: float = 0.15
    stall_speed_mps: float = 0.03
    #: pinned: a turn in place (|angular| >= pinned_angular) or a drive that moves nothing — no speed and
    #: a gyro below pinned_yaw_rps — for stall_s. The nose or a corner is against something the camera
    #: missed, and turning in place swings that corner into it (dusk_lamp: 230 s against a lamp post, every
    #: scan turn refused). The robot backs straight off by backoff_m (at most backoff_s) and goes on.
    pinned_angular: float = 0.2
    pinned_yaw_rps: float = 0.05
    backoff_m: float = 0.4
    backoff_s: float = 4.0
    backoff_linear: float = -0.4
    #: turn in place to face the goal when it is more than this off the heading, until within the second
    align_goal_rad: float = math.radians(70.0)
    align_goal_done_rad: float = math.radians(20.0)

    def bev_projector(self, profile: RobotProfile) -> BevProjector:
        """The projector for this config's BEV grid and image size (the navigator's, and its recordings')."""
        w, h = self.bev_image_size
        return BevProjector(profile.camera.scaled(w, h), profile.mount, self.bev_grid)


@dataclass
class RunResult:
    status: str = "error"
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


def path_length(path: np.ndarray | None) -> float:
    if path is None or len(path) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def prefer_full_branch(plan: Plan, horizon_m: float, max_goal_angle_rad: float = math.radians(75)) -> np.ndarray:
    """The path to follow: the plan's, unless it is a stub cut short by an obstacle or a remembered dead
    end while another branch runs the whole window roughly toward the goal (the planner's angular
    selection alone happily picks a 3 m stub that points at the goal: a local minimum in the making)."""
    chosen = plan.path_xy_m
    if chosen is None or path_length(chosen) >= 0.6 * horizon_m:
        return chosen
    best, best_err = None, math.inf
    for b in plan.branches:
        if path_length(b.path_xy_m) < 0.8 * horizon_m:
            continue
        end = b.path_xy_m[-1]
        err = abs(math.atan2(float(end[0]), float(end[1])) - plan.goal_bearing_rad)
        if err < max_goal_angle_rad and err < best_err:
            best, best_err = b.path_xy_m, err
    return chosen if best is None else best


def fallback_path(plan: Plan, min_free_m: float = 1.0, goal_weight_m: float = 1.5) -> np.ndarray | None:
    """When no whole path is free (myopic perception sees a metre or two), the free beginning of the
    candidate that gets furthest toward the goal, or None. Followed slowly: the speed limit is the free
    distance, and the collision guard still watches every frame."""
    cands, free = plan.candidates_xy_m, plan.free_points
    if cands is None or free is None or len(cands) == 0:
        return None
    best, best_score = None, -math.inf
    for i in np.flatnonzero(free >= 2):
        part = cands[i, : int(free[i])]
        length = path_length(part)
        if length < min_free_m:
            continue
        end = part[-1]
        err = abs(math.atan2(float(end[0]), float(end[1])) - plan.goal_bearing_rad)
        score = min(length, 4.0) - goal_weight_m * err
        if score > best_score:
            best, best_score = part, score
    return None if best is None else best.copy()


class NavigatorError(RuntimeError):
    """The run cannot start (no checkpoints anywhere, no usable rover)."""


class Navigator:
    """Runs one mission on one rover. ``await Navigator(...).run()`` → :class:`RunResult`."""

    def __init__(
        self,
        rover: Rover,
        model: Any,
        profile: RobotProfile,
        config: NavigatorConfig | None = None,
        targets: list[Target] | None = None,
        clock: Clock | None = None,
        planner: Planner | None = None,
        on_event: Callable[[dict], None] | None = None,
        on_cycle: Callable[[CycleInfo], None] | None = None,
        on_intervention: Callable[[dict], Awaitable[bool]] | None = None,
        vlm: Any = None,
        start_index: int = 0,
    ) -> None:
        self.rover, self.model, self.profile = rover, model, profile
        self.cfg = config or NavigatorConfig()
        self.mission_targets = targets or []
        self.clock = clock or RealClock()
        self.planner = planner or Planner(self.cfg.planner)
        self.on_event, self.on_cycle, self.on_intervention = on_event, on_cycle, on_intervention
        self.vlm = vlm
        self.projector = self.cfg.bev_projector(profile)
        self.wall_cue = (
            WallCue(self.projector.camera, profile.mount, self.cfg.wall_cue) if self.cfg.wall_cue is not None else None
        )
        self.loc = Localizer(
            None, self.cfg.localization, OdometryConfig.for_profile(profile.name, profile.footprint_width_m)
        )
        self.sng = StopAndGoController(self.cfg.control)
        self.pursuit = ContinuousController(self.cfg.control)
        self.stuck = StuckDetector(self.cfg.recovery)
        self.recovery = RecoveryPlanner(self.cfg.recovery)
        self.router = RoutePlanner(self.cfg.route)
        self.map: LocalMap | None = None
        self.result = RunResult()
        self._cancel = asyncio.Event()
        self._send_lock = asyncio.Lock()  #: one command on the wire at a time (the loop, the keeper, stop_now)
        self._guard_box = self._guard_cells()
        self._far_cells = self._beyond_view_cells()
        self.targets: list[Target] = []
        self.index = 0
        self.radius_known: float | None = None
        self.start_index = start_index  #: resume a mission-file run after this many checkpoints
        #: set from outside (the server): while not None the loop holds still (or drives ``override``)
        self.hold_reason: str | None = None
        #: while held, a callable giving the operator's command (teleop), or None for a stop
        self.override: Callable[[], Command | None] | None = None
        self.last_telemetry: Telemetry | None = None

    # -- public -------------------------------------------------------------------------------------

    def cancel(self) -> None:
        """Ask the loop to stop at the next tick (it sends a stop on the way out)."""
        self._cancel.set()

    def hold(self, reason: str, override: Callable[[], Command | None] | None = None) -> None:
        """Hold the robot (pause, e-stop, an operator intervention): every tick sends ``override()`` or a
        stop, perception keeps running for the live view, checkpoints are not reported."""
        self.override = override
        self.hold_reason = reason
        self._event("hold", reason=reason)

    def release(self) -> None:
        """Let the navigator drive again (the stuck detector starts afresh: holding is not being stuck)."""
        if self.hold_reason is None:
            return
        self._event("release", reason=self.hold_reason)
        self.hold_reason, self.override = None, None
        self.stuck.reset(self.clock.now())
        self.sng.reset()
        self.aligning = False

    async def run(self) -> RunResult:
        r = self.result
        self.t0 = self.clock.now()
        self._init_state()
        if hasattr(self.model, "reset"):  # a model with memory between frames (classical) starts afresh
            self.model.reset()
        keeper: asyncio.Task | None = None
        self._concurrent = self.cfg.perceive_concurrently and isinstance(self.clock, RealClock)
        self._perception: asyncio.Task | None = None
        self._newest_frame: Frame | None = None
        try:
            await self._setup()
            if self.cfg.command_refresh_s is not None and isinstance(self.clock, RealClock):
                keeper = asyncio.create_task(self._keep_commands(self.cfg.command_refresh_s))
            await self._loop()
        except asyncio.CancelledError:
            r.status, r.message = "cancelled", "task cancelled"
            raise
        except MissionNotStarted as exc:
            r.status, r.message = "error", f"the SDK session ended: {exc}"
        except RoverUnavailable as exc:
            r.status, r.message = "lost_link", str(exc)
        except Exception as exc:  # any bug or surprise still ends stopped
            r.status, r.message = "error", f"{type(exc).__name__}: {exc}"
        finally:
            for task in (keeper, self._perception):
                if task is not None:
                    task.cancel()
                    with contextlib.suppress(BaseException):
                        await task
            await self._final_stop()
            r.elapsed_s = self.clock.now() - self.t0
            if self._cycle_ms:
                r.mean_cycle_ms = float(np.mean(self._cycle_ms))
            self._event("run_end", status=r.status, message=r.message)
        return r

    # -- setup ---------------------------------------------------------------------------------------

    def _init_state(self) -> None:
        self.last_ok = self.clock.now()
        self.last_new_frame = self.clock.now()
        self.last_frame_ts: float | None = None
        self.rover_offset: float | None = None
        self.history: deque = deque(maxlen=200)  # (rover_t, odom, pose)
        self.path_odom: np.ndarray | None = None
        self.plan: Plan | None = None
        self.plan_frame_t = -math.inf
        self.plan_age_ref = 0.0
        self.guard_active = False
        self.last_attempt = -math.inf
        self.final_stopping_since: float | None = None
        self.cmd = STOP
        self.last_sent: Command | None = None
        self.last_sent_t = self.cmd_decided_t = self.clock.now()
        self.rec: dict | None = None
        self.subgoal: tuple[float, float] | None = None
        self.subgoal_until = 0.0
        self.route: Route | None = None  #: to the current checkpoint over the remembered map
        self.route_t = -math.inf
        self._telemetry_polled = self._frame_polled = -math.inf
        self.recent_frames: deque = deque(maxlen=3)
        self._cycle_ms: list[float] = []
        self._last_xy: tuple[float, float] | None = None
        self.speed = 0.0
        self.stall_since: float | None = None
        self.backoff: tuple[float, np.ndarray] | None = None  #: (until, odometry where it began) while backing off
        self.speed_t = -math.inf  #: when the rover last reported its speed (a rover that never does: no stall watch)
        self.aligning = False
        self._cycle_hook_failed = False
        self.response = CommandResponse(self.cfg.control.nominal_yaw_rate_rps, self.cfg.response)
        self.ctl = self.cfg.control  #: the control config with the measured turn rate
        self.sng.cfg = self.pursuit.cfg = self.ctl

    async def _setup(self) -> None:
        cl = None
        try:
            cl = await self.rover.checkpoints()
        except MissionNotStarted:
            start = getattr(self.rover, "start_mission", None)
            if start is None:
                raise NavigatorError("the SDK gates on /start-mission but this rover cannot start it") from None
            cl = await start()
            self._event("mission_started")
        except RoverUnavailable:
            raise
        except RoverError as exc:  # no mission configured on the SDK: drive the mission file's checkpoints
            if not self.mission_targets:
                raise NavigatorError(f"the rover has no mission ({exc}) and no mission file was given") from None
        if cl is not None and cl.checkpoints:
            self.result.sdk_mission = True
            self.targets = [Target(c.sequence, c.latitude, c.longitude) for c in cl.checkpoints]
            self.index = next((i for i, t in enumerate(self.targets) if t.sequence > cl.latest_scanned_checkpoint), 0)
            if cl.latest_scanned_checkpoint >= len(self.targets):
                self.index = len(self.targets)
            if self.mission_targets:
                radii = {t.sequence: t.radius_m for t in self.mission_targets}
                self.targets = [
                    Target(t.sequence, t.latitude, t.longitude, radii.get(t.sequence)) for t in self.targets
                ]
        else:
            if not self.mission_targets:
                raise NavigatorError("no checkpoints: the SDK lists none and no mission file was given")
            self.targets = list(self.mission_targets)
            self.index = min(max(0, self.start_index), len(self.targets))
        self.result.checkpoints_total = len(self.targets)
        self.result.checkpoints_reached = self.index
        self._event("setup", sdk_mission=self.result.sdk_mission, checkpoints=len(self.targets), start_index=self.index)

    # -- the loop ------------------------------------------------------------------------------------

    async def _loop(self) -> None:
        cfg, r = self.cfg, self.result
        while True:
            tick_start = self.clock.now()
            if self._cancel.is_set():
                r.status, r.message = "cancelled", "cancelled by the operator"
                return
            if self.index >= len(self.targets):
                r.status, r.message = "completed", "all checkpoints reached"
                return
            elapsed = tick_start - self.t0
            if cfg.time_limit_s is not None and elapsed > cfg.time_limit_s:
                r.status, r.message = "timeout", f"time limit {cfg.time_limit_s:g} s reached"
                return
            if tick_start - self._telemetry_polled >= cfg.telemetry_poll_s:
                self._telemetry_polled = tick_start
                await self._poll_telemetry()
            if r.flipped:
                r.status, r.message = "flipped", "the IMU says the robot is on its side or back"
                return
            frame = None
            if tick_start - self._frame_polled >= cfg.frame_poll_s:
                self._frame_polled = tick_start
                frame = await self._poll_frame()
            if frame is not None and not self._concurrent:
                await self._perceive(frame)
            elif self._concurrent:
                self._perceive_beside(frame)
            now = self.clock.now()
            if now - self.last_ok > cfg.link_timeout_s:
                r.status, r.message = "lost_link", f"no answer from the rover for {now - self.last_ok:.1f} s"
                return
            stale = now - self.last_new_frame
            if stale > cfg.stale_frame_abort_s:
                r.status, r.message = "stale_frames", f"no new camera frame for {stale:.1f} s"
                return
            if self.hold_reason is not None:
                override = self.override
                cmd = (override() if override is not None else None) or Command(0.0, 0.0, f"hold: {self.hold_reason}")
                await self._send(cmd)
                await self.clock.sleep(cfg.tick_s - (self.clock.now() - tick_start))
                continue
            done = await self._checkpoints()
            if done:
                r.status, r.message = "completed", "all checkpoints reached"
                return
            cmd = await self._decide(stale)
            if cmd is None:  # an intervention was refused / nobody answered
                r.status, r.message = "stuck", "recovery exhausted and no operator intervention"
                return
            await self._send(cmd)
            await self.clock.sleep(cfg.tick_s - (self.clock.now() - tick_start))

    # -- I/O -----------------------------------------------------------------------------------------

    def rover_now(self) -> float:
        return self.clock.now() + (self.rover_offset or 0.0)

    async def _io(self, coro: Awaitable, proves_alive: bool = True) -> Any:
        """One rover request; transport failures and 5xx count toward the lost-link limit. An answer
        refreshes the link only when it ``proves_alive``: an SDK keeps answering (cached telemetry, 503
        for frames) while its robot is gone, so telemetry and frames count only when they are new."""
        try:
            out = await coro
        except MissionNotStarted:
            raise
        except RoverUnavailable:
            return None
        except RoverError as exc:
            if exc.status >= 500 or exc.status == 0:
                return None
            raise
        if proves_alive:
            self.last_ok = self.clock.now()
        return out

    async def _poll_telemetry(self) -> None:
        tel: Telemetry | None = await self._io(self.rover.telemetry(), proves_alive=False)
        if tel is None:
            return
        prev = self.last_telemetry
        fresh = tel.timestamp is None or prev is None or tel.timestamp != prev.timestamp
        if fresh:
            self.last_ok = self.clock.now()
        self.last_telemetry = tel
        if tel.timestamp is not None:
            self.rover_offset = float(tel.timestamp) - self.clock.now()
        self.loc.update(tel)
        if fresh and self.cfg.response.enabled:
            self._observe_response()
        if tel.speed is not None:
            self.speed = abs(float(tel.speed))
            self.speed_t = self.clock.now()
        rows = [a for a in tel.accels if isinstance(a, list | tuple) and len(a) >= 4]
        if len(rows) >= 10 and float(np.mean([a[0] for a in rows[-20:]])) < 0.4:
            self.result.flipped = True
        pose = self.loc.pose
        if pose is None:
            return
        if self.map is None:
            self.map = LocalMap(centre_xy=(pose.east_m, pose.north_m))
        self.map.visit(pose.east_m, pose.north_m)
        self.history.append((self.rover_now(), self.loc.odom_at(self.rover_now()), pose))
        if self._last_xy is not None:
            self.result.distance_m += math.hypot(pose.east_m - self._last_xy[0], pose.north_m - self._last_xy[1])
        self._last_xy = (pose.east_m, pose.north_m)
        t = self.clock.now() - self.t0
        if not self.result.trajectory or t - self.result.trajectory[-1][0] >= 0.5:
            self.result.trajectory.append(
                [round(t, 2), round(pose.east_m, 3), round(pose.north_m, 3), round(pose.yaw_rad, 4)]
            )

    async def _poll_frame(self) -> Frame | None:
        frame: Frame | None = await self._io(self.rover.frame(), proves_alive=False)
        if frame is None:
            return None
        if self.last_frame_ts is not None and frame.timestamp <= self.last_frame_ts:
            return None
        self.last_ok = self.clock.now()
        self.last_frame_ts = frame.timestamp
        self.last_new_frame = self.clock.now()
        self.result.frames += 1
        return frame

    def _observe_response(self) -> None:
        self.response.observe(self.clock.now(), self.loc.w)
        rate = self.response.yaw_rate_per_unit
        if abs(rate - self.ctl.nominal_yaw_rate_rps) > 0.02 * rate:
            self.ctl = replace(self.cfg.control, nominal_yaw_rate_rps=rate)
            self.sng.cfg = self.pursuit.cfg = self.ctl

    def _odom_now(self) -> np.ndarray:
        """Dead-reckoned pose for a command sent now: heading as it will be once the commands already
        on their way have acted (telemetry shows the heading one loop delay ago)."""
        odom = self.loc.odom_at(self.rover_now())
        if self.cfg.response.enabled:
            odom[2] = self.loc.odom[2] + self.response.pending_yaw(self.clock.now())
        return odom

    def _pose_now(self) -> Pose | None:
        """The fused pose for a command sent now (see :meth:`_odom_now`)."""
        pose = self.loc.pose_at(self.rover_now())
        base = self.loc.pose
        if pose is None or base is None or not self.cfg.response.enabled:
            return pose
        return replace(pose, yaw_rad=float(wrap_pi(base.yaw_rad + self.response.pending_yaw(self.clock.now()))))

    async def _send(self, cmd: Command) -> None:
        self.cmd = cmd
        self.cmd_decided_t = self.clock.now()
        self.response.sent(self.clock.now(), cmd.angular)
        self.loc.command_hint(cmd.linear, cmd.angular)
        await self._transmit(cmd)
        self.result.commands_sent += 1
        self.last_sent = cmd

    async def _transmit(self, cmd: Command, unless_sent_within_s: float | None = None) -> bool:
        """Put one command on the rover link, one at a time so the rover sees them in order; with
        ``unless_sent_within_s``, only if no other command went out that recently. True when sent."""
        async with self._send_lock:
            if unless_sent_within_s is not None and self.clock.now() - self.last_sent_t < unless_sent_within_s:
                return False
            await self._io(self.rover.control(cmd.linear, cmd.angular, self.cfg.lamp), proves_alive=False)
            self.last_sent_t = self.clock.now()
        return True

    async def stop_now(self) -> None:
        """A stop on the rover link at once, after any command already on the wire (an e-stop from outside
        the loop; :meth:`hold` keeps the stops coming)."""
        await self._transmit(STOP)
        self.last_sent = STOP

    async def _keep_commands(self, period_s: float) -> None:
        """Beside the loop: no gap longer than ``period_s`` between commands while the loop is busy."""
        while True:
            await asyncio.sleep(period_s / 2)
            now = self.clock.now()
            if now - self.last_sent_t < period_s or self._send_lock.locked():
                continue
            last = self.last_sent or STOP
            moving = last.linear != 0.0 or last.angular != 0.0
            stale = moving and now - self.cmd_decided_t > self.cfg.command_hold_s
            cmd = Command(0.0, 0.0, "refresh: no fresh command") if stale else last
            if not await self._transmit(cmd, unless_sent_within_s=period_s):
                continue  # the loop sent one meanwhile
            self.result.commands_refreshed += 1
            if stale:
                self.last_sent = cmd

    async def _final_stop(self) -> None:
        """The one exit: stop, whatever happened. Retries a little; never raises."""
        for _ in range(3):
            try:
                await asyncio.wait_for(self.rover.control(0.0, 0.0, self.cfg.lamp), timeout=5.0)
                self.result.stop_sent = True
                self.last_sent = STOP
                return
            except MissionNotStarted:
                # the SDK ended the session (final checkpoint): our stop went out before the report
                self.result.stop_sent = self.result.stopped_before_final_report
                return
            except BaseException as exc:  # the stop must be attempted whatever happened
                self._event("stop_failed", error=f"{type(exc).__name__}: {exc}")
                if isinstance(exc, KeyboardInterrupt):
                    return
                with contextlib.suppress(BaseException):
                    await asyncio.sleep(0.05)

    # -- perception + planning -----------------------------------------------------------------------

    def _perceive_beside(self, frame: Frame | None) -> None:
        """Concurrent mode: the newest frame waits for the perception task; a finished task's error is raised
        here, in the loop, so it ends the run as any error does."""
        if frame is not None:
            self._newest_frame = frame
        task = self._perception
        if task is not None and task.done():
            self._perception = None
            task.result()
        if self._perception is None and self._newest_frame is not None:
            frame, self._newest_frame = self._newest_frame, None
            self._perception = asyncio.create_task(self._perceive(frame))

    def _guard_cells(self) -> np.ndarray:
        g = self.cfg.bev_grid
        rr, cc = np.mgrid[0 : g.rows, 0 : g.cols]
        xr, yf = g.cell_to_xy(rr, cc)
        half = self.profile.footprint_width_m / 2 + self.cfg.guard_margin_m
        front = self.profile.footprint_length_m / 2
        return (np.abs(xr) <= half) & (yf >= 0.0) & (yf <= front + self.cfg.guard_distance_m - 0.25)

    def _beyond_view_cells(self) -> np.ndarray | None:
        """BEV cells too far ahead for this camera's height to judge (see ``far_view_heights``)."""
        if self.cfg.far_view_heights is None:
            return None
        g = self.cfg.bev_grid
        _xr, yf = g.cell_to_xy(*np.mgrid[0 : g.rows, 0 : g.cols])
        far = yf - self.profile.mount.x_m > self.cfg.far_view_heights * self.profile.mount.height_m
        return far if far.any() else None

    def _pose_at(self, rover_t: float) -> tuple[np.ndarray, Pose] | None:
        if not self.history:
            return None
        best = min(self.history, key=lambda h: abs(h[0] - rover_t))
        return best[1], best[2]

    async def _traversability(self, frame: Frame) -> np.ndarray:
        if hasattr(self.model, "apredict"):
            return await self.model.apredict(frame)
        return await asyncio.to_thread(self.model.predict, frame.image)

    async def _perceive(self, frame: Frame) -> None:
        t_start = time.perf_counter()
        self.recent_frames.append(frame.image)
        trav = np.asarray(await self._traversability(frame), np.float32)
        w, h = self.cfg.bev_image_size
        small = cv2.resize(trav, (w, h), interpolation=cv2.INTER_AREA)
        if self.wall_cue is not None:
            wall = self.wall_cue.walls(frame.image, small)  # it resizes the frame to the BEV image size
            if wall.any():
                small[wall] = 0.0
                full = cv2.resize(wall.astype(np.uint8), trav.shape[::-1], interpolation=cv2.INTER_NEAREST) > 0
                trav = np.where(full, 0.0, trav).astype(np.float32)  # the overlay shows what the planner saw
        bev = np.clip(self.projector.project(small).values, 0.0, 1.0)
        if self._far_cells is not None:
            bev[self._far_cells] = np.nan
        guard = self._guard(bev)
        if guard and not self.guard_active:
            self.result.guard_stops += 1
            self.stuck.on_guard(self.clock.now())
            self._event("collision_guard")
            if self.cmd.linear > 0:
                await self._send(STOP)  # at once, before planning
        self.guard_active = guard
        at = self._pose_at(frame.timestamp)
        plan = None
        goal_xy = None
        if at is not None:
            odom, pose = at
            assert self.map is not None
            self.map.fuse(bev, self.cfg.bev_grid, pose, ranged=self.cfg.lamp == 1)
            self._update_route()
            bev_plan = self.map.apply_memory(bev, self.cfg.bev_grid, pose)
            goal_world = self._goal_world()
            if goal_world is not None:
                goal_xy = pose.to_robot(*goal_world)
                plan = await asyncio.to_thread(self.planner.plan, bev_plan, goal_xy, self.cfg.bev_grid.resolution_m)
                self.result.plans += 1
                follow = prefer_full_branch(plan, self.cfg.bev_grid.forward_extent_m) if plan.ok else None
                if follow is None and self.cfg.creep_when_no_path:
                    follow = fallback_path(plan)
                    if follow is not None:
                        self.result.fallback_plans += 1
                self.stuck.on_plan(follow is not None)
                if not plan.ok:
                    self.result.no_path_plans += 1
                self.plan, self.plan_frame_t = plan, frame.timestamp
                self.plan_pose = pose
                self.path_odom = robot_to_odom(follow, odom) if follow is not None else None
                if self.path_odom is not None and self.rec is None:
                    self.sng.new_plan(self.path_odom, frame.timestamp)
        self._cycle_ms.append((time.perf_counter() - t_start) * 1e3)
        if self.on_cycle is not None:
            info = CycleInfo(
                self.clock.now() - self.t0,
                frame,
                trav,
                bev,
                plan,
                self.loc.pose,
                goal_xy,
                guard,
                self.index,
                route_xy=self.route.path_xy if self.route is not None else None,
                to_go_m=self.goal_distance(),
            )
            try:
                self.on_cycle(info)
            except Exception as exc:  # a viewer's bug must not end the run
                if not self._cycle_hook_failed:
                    self._event("cycle_hook_failed", error=f"{type(exc).__name__}: {exc}")
                self._cycle_hook_failed = True

    def _guard(self, bev: np.ndarray) -> bool:
        vals = bev[self._guard_box]
        vals = vals[np.isfinite(vals)]
        if vals.size < 10:
            return False
        return float(np.mean(vals < self.cfg.guard_threshold)) > self.cfg.guard_blocked_fraction

    # -- goals and checkpoints -------------------------------------------------------------------------

    def _target_world(self, i: int) -> tuple[float, float] | None:
        if self.loc.frame is None or i >= len(self.targets):
            return None
        t = self.targets[i]
        e, n = self.loc.frame.to_enu(t.latitude, t.longitude)
        return float(e), float(n)

    def _goal_world(self) -> tuple[float, float] | None:
        """Where the BEV planner aims: a recovery subgoal, else a point along the route, else the checkpoint."""
        if self.subgoal is not None:
            return self.subgoal
        target, pose = self._target_world(self.index), self.loc.pose
        if self.route is None or target is None or pose is None:
            return target
        look = self.cfg.route.lookahead_m
        if self.target_distance() <= look:
            return target
        return self.route.ahead_of((pose.east_m, pose.north_m), look)

    def _update_route(self) -> None:
        """Replan the route to the checkpoint on the remembered map (at most every ``route.replan_s``)."""
        rc, pose, target = self.cfg.route, self.loc.pose, self._target_world(self.index)
        now = self.clock.now()
        if not rc.enabled or pose is None or target is None or self.map is None or now - self.route_t < rc.replan_s:
            return
        self.route_t = now
        here = (pose.east_m, pose.north_m)
        before = self.route.remaining_m(here) if self.route is not None else None
        self.route = self.router.plan(self.map, here, target, previous=self.route)
        if self.route is not None and before is not None and self.route.length_m > before + 3.0:
            # the map learnt that the way was longer (a blocked path, a dead end): progress counts from here
            self.stuck.rebase(self.route.length_m)

    def goal_distance(self) -> float | None:
        """Distance still to go: along the route when there is one, else straight to the checkpoint."""
        pose = self.loc.pose
        if self.route is not None and pose is not None:
            return self.route.remaining_m((pose.east_m, pose.north_m))
        return self.target_distance()

    def _radius(self) -> float:
        t = self.targets[self.index]
        return t.radius_m or self.radius_known or self.cfg.checkpoint_radius_m

    def target_distance(self) -> float | None:
        pose, goal = self.loc.pose, self._target_world(self.index)
        if pose is None or goal is None:
            return None
        return math.hypot(goal[0] - pose.east_m, goal[1] - pose.north_m)

    async def _checkpoints(self) -> bool:
        """Report the checkpoint when inside its radius; True when the mission is complete."""
        d = self.target_distance()
        if d is None:
            return False
        radius = self._radius()
        margin = self.cfg.checkpoint_stuck_margin_m if self.rec is not None else self.cfg.checkpoint_margin_m
        attempt_at = max(radius - margin, min(2.0, radius * 0.5))
        now = self.clock.now()
        final = self.index == len(self.targets) - 1
        if d > attempt_at:
            self.final_stopping_since = None
            return False
        if not self.result.sdk_mission:
            if d <= radius * 0.7:
                self._reached()
            return self.index >= len(self.targets)
        if now - self.last_attempt < self.cfg.checkpoint_retry_s:
            return False
        if final:
            # stop first: the SDK ends the session on success and refuses commands after it
            if self.final_stopping_since is None:
                self.final_stopping_since = now
                await self._send(STOP)
                return False
            await self._send(STOP)
            if self.speed > 0.05 and now - self.final_stopping_since < self.cfg.final_stop_wait_s:
                return False
            self.result.stopped_before_final_report = self.last_sent == STOP
        self.last_attempt = now
        try:
            res = await self.rover.checkpoint_reached()
        except (RoverUnavailable, RoverError) as exc:
            if isinstance(exc, MissionNotStarted):
                raise
            self._event("checkpoint_error", error=str(exc))
            self.final_stopping_since = None
            return False
        if res.reached:
            self._reached(sdk_message=res.message)
            if res.mission_completed or self.index >= len(self.targets):
                self.index = len(self.targets)
                return True
            return False
        m = _RADIUS_RE.search(res.message or "")
        if m:
            self.radius_known = float(m.group(1))
        self.final_stopping_since = None
        self._event("checkpoint_too_far", sdk_distance_m=res.distance_m, fused_distance_m=round(d, 2))
        return False

    def _reached(self, **info: Any) -> None:
        t = self.targets[self.index]
        self.result.reached_times_s.append(round(self.clock.now() - self.t0, 2))
        self.index += 1
        self.result.checkpoints_reached = self.index
        self.stuck.reset(self.clock.now())
        self.recovery.resolved()
        self.subgoal, self.rec = None, None
        self.route, self.route_t = None, -math.inf
        self.sng.reset()
        self._event("checkpoint_reached", sequence=t.sequence, **info)

    # -- deciding the command --------------------------------------------------------------------------

    async def _decide(self, stale_s: float) -> Command | None:
        cfg = self.cfg
        if stale_s > cfg.stale_frame_stop_s:
            return Command(0.0, 0.0, "stale frames: hold")
        if self.final_stopping_since is not None:
            return STOP
        pose = self.loc.pose
        if pose is None:
            return Command(0.0, 0.0, "waiting for GPS and compass")
        now = self.clock.now()
        if self.subgoal is not None:
            sg = self.subgoal
            if math.hypot(sg[0] - pose.east_m, sg[1] - pose.north_m) < 1.5 or now > self.subgoal_until:
                self.subgoal = None
        backing = self._back_off(now)
        if backing is not None:
            return backing
        if self._watch_stall(now, pose):
            return self._back_off(now)
        if self.rec is not None:
            return await self._recover(pose)
        reason = self.stuck.check(now, self.goal_distance())
        if reason is not None:
            behaviour = self.recovery.next_behaviour(pose.east_m, pose.north_m, reason)
            self.result.recoveries += 1
            self._event("stuck", reason=reason, behaviour=behaviour)
            self._start_recovery(behaviour, pose)
            if self.rec is None:  # nothing to do for this behaviour here (no trail yet): escalate next time
                self._event("recovery_end", behaviour=behaviour, ok=False)
                return STOP
            return await self._recover(pose)
        return self._drive()

    def _watch_stall(self, now: float, pose: Pose) -> bool:
        """Commanded to move, but neither rolling nor turning: something the camera did not see holds the
        robot. A forward stall remembers an obstacle just ahead and counts as stuck; any stall starts a
        back-off. True when one starts."""
        cfg = self.cfg
        fresh = now - self.speed_t < 1.0
        driving = self.cmd.linear >= cfg.stall_cmd_mps
        turning = abs(self.cmd.angular) >= cfg.pinned_angular and self.cmd.linear >= 0.0
        still = self.speed < cfg.stall_speed_mps and abs(self.loc.w) < cfg.pinned_yaw_rps
        if not fresh or not (driving or turning) or not still:
            self.stall_since = None
            return False
        if self.stall_since is None:
            self.stall_since = now
            return False
        if now - self.stall_since < cfg.stall_s:
            return False
        self.stall_since = None
        self.result.stalls += 1
        ahead = self.profile.footprint_length_m / 2 + 0.4
        x, y = pose.east_m + ahead * math.cos(pose.yaw_rad), pose.north_m + ahead * math.sin(pose.yaw_rad)
        if driving:
            if self.map is not None:
                self.map.mark_dead_end(x, y, 0.5)
            # the wheels may have turned all along: odometry over the stall is not to be trusted
            self.loc.distrust_odometry(max(1.0, self.cmd.linear * cfg.control.nominal_speed_mps * cfg.stall_s))
            if self.rec is None:
                self.stuck.on_collision()
        self.backoff = (now + cfg.backoff_s, self.loc.odom[:2].copy())
        self._event("stall", east_m=round(x, 2), north_m=round(y, 2), turning=not driving)
        return True

    def _back_off(self, now: float) -> Command | None:
        """Reverse straight out of a stall; None once far enough (or out of time)."""
        if self.backoff is None:
            return None
        until, start = self.backoff
        if now < until and float(np.hypot(*(self.loc.odom[:2] - start))) < self.cfg.backoff_m:
            return Command(self.cfg.backoff_linear, 0.0, "stalled: back off")
        self.backoff = None
        self.sng.reset()
        return STOP

    def _drive(self) -> Command:
        cfg = self.cfg
        odom = self._odom_now()
        # goal beside or behind: turn to face it first (with hysteresis), then let the planner pick the way
        goal, pose = self._goal_world(), self._pose_now()
        if goal is not None and pose is not None:
            gx, gy = pose.to_robot(*goal)
            b = bearing_of(gx, gy)
            wants = abs(b) > cfg.align_goal_rad or (self.aligning and abs(b) > cfg.align_goal_done_rad)
            if wants and self._direction_free(pose, pose.yaw_rad + b):
                self.aligning = True
                self.sng.reset()
                return turn_command(b, self.ctl, "face the goal")
            self.aligning = False
        if self.guard_active:
            return self._guarded(odom)
        return self._follow(odom)

    def _guarded(self, odom: np.ndarray) -> Command:
        """The near front is blocked: nothing drives, but the robot may turn in place toward the start of
        the planned path, which leads round what blocks it (held still at an angle to the edge of a
        crossing, the guard never clears). Stop-and-go starts over: align to a plan from after the stop."""
        if self.cfg.control.mode == "stop-and-go" and self.sng.state != "wait_plan":
            self.sng.halt(self.rover_now())
        if self.path_odom is not None:
            target = lookahead_point(odom_to_robot(self.path_odom, odom), self.cfg.control.step_m)
            if target is not None:
                b = bearing_of(float(target[0]), float(target[1]))
                if abs(b) > self.cfg.control.align_tolerance_rad:
                    return turn_command(b, self.ctl, "collision guard: turn to the path")
        return Command(0.0, 0.0, "collision guard")

    def _follow(self, odom: np.ndarray) -> Command:
        """The controller's command along the current path (stop-and-go or pursuit)."""
        if self.cfg.control.mode == "stop-and-go":
            return self.sng.command(odom, self.rover_now(), self.speed)
        if self.path_odom is None:
            return Command(0.0, 0.0, "no path")
        path = odom_to_robot(self.path_odom, odom)
        age = max(0.0, self.rover_now() - self.plan_frame_t)
        free = path_length(path)
        return self.pursuit.command(path, free, age)

    def _direction_free(self, pose: Pose, yaw: float) -> bool:
        """Could the robot drive off toward ``yaw``? Asks the local map (the goal is often outside the
        camera's view); never-seen ground counts as free, remembered obstacles or dead ends do not."""
        if self.map is None:
            return True
        d = np.linspace(0.6, 2.5, 8)
        px, py = pose.east_m + d * math.cos(yaw), pose.north_m + d * math.sin(yaw)
        if bool(self.map.is_dead(px, py).any()):
            return False
        vals = self.map.traversability(px, py)
        vals = vals[np.isfinite(vals)]
        return vals.size < 3 or float(np.mean(vals < 0.5)) <= 0.25

    # -- recovery ------------------------------------------------------------------------------------

    def _start_recovery(self, behaviour: str, pose: Pose) -> None:
        now = self.clock.now()
        odom = self._odom_now()
        self.sng.reset()
        self.subgoal = None
        if behaviour == "scan":
            self.rec = {"kind": "scan", "step": 0, "yaw": float(odom[2]) + self.cfg.recovery.scan_step_rad,
                        "wait_after": None, "until": now + 60}  # fmt: skip
        elif behaviour == "backtrack":
            assert self.map is not None
            ahead = self.cfg.recovery.dead_end_ahead_m
            self.map.mark_dead_end(
                pose.east_m + ahead * math.cos(pose.yaw_rad),
                pose.north_m + ahead * math.sin(pose.yaw_rad),
                self.cfg.recovery.dead_end_radius_m,
            )
            back = self.map.trail_point_back(self.cfg.recovery.backtrack_m)
            self._event("dead_end_marked", east_m=round(pose.east_m, 2), north_m=round(pose.north_m, 2))
            self.rec = {"kind": "backtrack", "to": back, "until": now + 30} if back else None
        elif behaviour == "branch":
            self.rec = {"kind": "branch", "until": now + 5}
        else:
            self.rec = {"kind": "intervention"}

    def _end_recovery(self, ok: bool) -> None:
        kind = self.rec["kind"] if self.rec else "?"
        self._event("recovery_end", behaviour=kind, ok=ok)
        self.rec = None
        self.stuck.reset(self.clock.now())

    async def _recover(self, pose: Pose) -> Command | None:
        rec, cfg = self.rec, self.cfg
        assert rec is not None
        now = self.clock.now()
        if rec["kind"] == "intervention":
            self.result.interventions_requested += 1
            info = {"east_m": pose.east_m, "north_m": pose.north_m, "checkpoint": self.index + 1}
            self._event("intervention_requested", **info)
            await self._send(STOP)
            if self.on_intervention is None or not await self.on_intervention(info):
                return None
            self.recovery.resolved()
            if self.map is not None:
                self.map.clear_dead_ends_near(pose.east_m, pose.north_m, 10.0)
            self._end_recovery(True)
            return STOP
        if now > rec.get("until", math.inf):
            self._end_recovery(False)
            return STOP
        odom = self._odom_now()
        if rec["kind"] == "scan":
            err = float(wrap_pi(rec["yaw"] - odom[2]))
            if rec["wait_after"] is None:
                if abs(err) > math.radians(8):
                    return turn_command(err, self.ctl, "scan: turn")
                rec["wait_after"] = self.rover_now() + cfg.control.settle_s
                return STOP
            plan = self.plan
            if plan is None or self.plan_frame_t < rec["wait_after"]:
                return STOP
            if plan.ok and abs(plan.heading_at(3.0) - plan.goal_bearing_rad) < cfg.recovery.scan_accept_rad:
                self._end_recovery(True)
                self.sng.new_plan(self.path_odom, self.plan_frame_t)
                return STOP
            rec["step"] += 1
            if rec["step"] >= cfg.recovery.scan_steps:
                self._end_recovery(False)
                return STOP
            rec["yaw"] += cfg.recovery.scan_step_rad
            rec["wait_after"] = None
            return STOP
        if rec["kind"] == "backtrack":
            tx, ty = rec["to"]
            if math.hypot(tx - pose.east_m, ty - pose.north_m) < 0.8:
                self._end_recovery(True)
                return STOP
            gx, gy = (self._pose_now() or pose).to_robot(tx, ty)
            b = bearing_of(gx, gy)
            if abs(b) > math.radians(30):
                return turn_command(b, self.ctl, "backtrack: turn")
            if self.guard_active:
                self._end_recovery(False)
                return STOP
            v = 0.6 * cfg.control.nominal_speed_mps
            return twist_to_command(v, self.ctl.heading_gain * b, self.ctl, "backtrack")
        if rec["kind"] == "branch":
            heading = await self._choose_branch(pose)
            self._end_recovery(heading is not None)
            if heading is not None:
                d = cfg.recovery.branch_follow_m
                self.subgoal = (pose.east_m + d * math.cos(heading), pose.north_m + d * math.sin(heading))
                self.subgoal_until = now + 30
                assert self.map is not None
                self.map.mark_tried(pose.east_m, pose.north_m, heading)
                self._event("branch_chosen", heading_deg=round(math.degrees(heading), 1))
            return STOP
        self._end_recovery(False)
        return STOP

    async def _choose_branch(self, pose: Pose) -> float | None:
        """World yaw of a branch to try: the VLM's pick when configured, else the first untried one."""
        cfg = self.cfg.recovery
        assert self.map is not None
        plan = self.plan
        headings: list[float] = []
        if plan is not None and plan.ok:
            for b in plan.branches:
                path = b.path_xy_m
                end = path[-1]
                headings.append(float(wrap_pi(pose.yaw_rad + bearing_of(float(end[0]), float(end[1])))))
        if self.vlm is not None:
            goal = self._target_world(self.index)
            situation = f"The robot is stuck ({self.recovery.place.history if self.recovery.place else []})."
            if goal is not None:
                gx, gy = pose.to_robot(*goal)
                situation += (
                    f" The goal is {math.hypot(gx, gy):.0f} m away, {math.degrees(bearing_of(gx, gy)):+.0f}° (left +)."
                )
            desc = [f"heading {math.degrees(wrap_pi(h - pose.yaw_rad)):+.0f}° (left +)" for h in headings]
            advice = await self.vlm.advise(list(self.recent_frames), situation, desc)
            self._event("vlm_advice", action=advice.action, branch=advice.branch, reason=advice.reason)
            if advice.usable:
                if advice.action == "branch" and advice.branch is not None:
                    return headings[advice.branch]
                turn = {"turn_left": math.pi / 2, "turn_right": -math.pi / 2, "forward": 0.0, "go_back": math.pi}
                return float(wrap_pi(pose.yaw_rad + turn[advice.action]))
        goal = self._target_world(self.index)
        goal_yaw = math.atan2(goal[1] - pose.north_m, goal[0] - pose.east_m) if goal else pose.yaw_rad
        order = sorted(headings, key=lambda h: abs(float(wrap_pi(h - goal_yaw))))
        for h in order:
            probe = (pose.east_m + 3 * math.cos(h), pose.north_m + 3 * math.sin(h))
            if self.map.was_tried(pose.east_m, pose.north_m, h, cfg.same_place_m, cfg.tried_heading_rad):
                continue
            if bool(self.map.is_dead(np.array(probe[0]), np.array(probe[1]))):
                continue
            return h
        return None

    # -- events --------------------------------------------------------------------------------------

    def _event(self, kind: str, **data: Any) -> None:
        ev = {"t": round(self.clock.now() - getattr(self, "t0", self.clock.now()), 2), "event": kind, **data}
        self.result.events.append(ev)
        if self.on_event is not None:
            with contextlib.suppress(Exception):
                self.on_event(ev)
