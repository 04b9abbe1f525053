"""From a planned path to ``/control`` commands: the paper's stop-and-go policy and a continuous mode.

Paths come from the planner in the robot frame of the camera frame they were planned on; the navigator
moves them into the odometry frame (smooth dead reckoning, never jumps with a GPS correction) so that
they can be followed between frames. Commands are the SDK's normalised ``linear``/``angular`` in [-1, 1]
(angular +1 = turn left); speeds in m/s and rad/s are mapped with the nominal top speed and turn rate.

- **stop-and-go** (paper): align the heading with the path point ``step_m`` ahead, advance ``step_m``,
  stop, wait for a frame taken after the stop, replan. Safe and slow (the paper lost two missions to
  time-outs with it).
- **continuous**: pure pursuit on the latest path, speed limited by the free distance ahead (near-front
  traversability), by the path curvature and by the age of the frame the path came from (latency).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from genie.geo import wrap_pi

ControlMode = Literal["stop-and-go", "continuous"]
CONTROL_MODES: tuple[str, ...] = ("stop-and-go", "continuous")


@dataclass(frozen=True)
class Command:
    linear: float
    angular: float
    reason: str = ""

    @property
    def moving(self) -> bool:
        return self.linear != 0.0 or self.angular != 0.0


STOP = Command(0.0, 0.0, "stop")


@dataclass(frozen=True)
class ControlConfig:
    mode: ControlMode = "continuous"
    nominal_speed_mps: float = 1.1  #: speed at linear = 1 (Earth Rover top speed ~4 km/h)
    nominal_yaw_rate_rps: float = 1.4  #: turn rate at angular = 1 (assumed)
    max_linear: float = 0.85
    #: top speed in both modes: a kerb or ramp taken faster than ~0.8 m/s can tip a small rover over
    #: (the simulator's curb rule says so too), and no mask tells a kerb line from the paving joints
    cruise_speed_mps: float = 0.75
    min_linear: float = 0.25  #: below this a skid-steer base barely moves
    max_angular: float = 0.8
    heading_gain: float = 1.8  #: desired turn rate (rad/s) per radian of heading error
    lookahead_m: float = 3.0
    #: continuous: slow down when the free distance ahead is shorter than this
    slow_distance_m: float = 2.5
    #: continuous: slow down as frames get older (the path describes the world that long ago)
    latency_slowdown_s: float = 0.8
    #: continuous: turn in place first when the path starts more than this off the heading
    turn_in_place_rad: float = math.radians(50.0)
    # stop-and-go (paper)
    step_m: float = 1.0
    #: advance once the path point is within this of the heading (the advance steers out the rest):
    #: at 8° a third of the stop-and-go time went into aligning (dusk_lamp: 358 s of 1581 s)
    align_tolerance_rad: float = math.radians(15.0)
    settle_s: float = 0.3  #: a replanning frame must be captured this long after the stop

    def __post_init__(self) -> None:
        if self.mode not in CONTROL_MODES:
            raise ValueError(f"ControlConfig.mode must be one of {CONTROL_MODES}, got {self.mode!r}")


def twist_to_command(v_mps: float, w_rps: float, cfg: ControlConfig, reason: str = "") -> Command:
    lin = float(np.clip(v_mps / cfg.nominal_speed_mps, -cfg.max_linear, cfg.max_linear))
    ang = float(np.clip(w_rps / cfg.nominal_yaw_rate_rps, -cfg.max_angular, cfg.max_angular))
    return Command(lin, ang, reason)


def turn_command(heading_error_rad: float, cfg: ControlConfig, reason: str = "turn") -> Command:
    """Turn in place toward a heading error (+ = target to the left, as yaw)."""
    w = cfg.heading_gain * heading_error_rad
    cmd = twist_to_command(0.0, w, cfg, reason)
    # a minimum turn command, or small errors stall on static friction
    ang = math.copysign(max(abs(cmd.angular), 0.25), cmd.angular) if abs(heading_error_rad) > 1e-3 else 0.0
    return Command(0.0, ang, reason)


# ----------------------------------------------------------------------------------------------
# frames: planner (x_right, y_forward) ⇄ odometry (x, y, yaw)
# ----------------------------------------------------------------------------------------------


def robot_to_odom(path_xy_m: np.ndarray, odom: np.ndarray) -> np.ndarray:
    """Planner-frame path seen at odometry pose ``odom`` = (x, y, yaw) → odometry-frame points."""
    p = np.asarray(path_xy_m, float).reshape(-1, 2)
    c, s = math.cos(odom[2]), math.sin(odom[2])
    xr, yf = p[:, 0], p[:, 1]
    return np.stack([odom[0] + c * yf + s * xr, odom[1] + s * yf - c * xr], axis=1)


def odom_to_robot(points: np.ndarray, odom: np.ndarray) -> np.ndarray:
    """Odometry-frame points → planner frame (x_right, y_forward) at pose ``odom``."""
    p = np.asarray(points, float).reshape(-1, 2)
    dx, dy = p[:, 0] - odom[0], p[:, 1] - odom[1]
    c, s = math.cos(odom[2]), math.sin(odom[2])
    return np.stack([s * dx - c * dy, c * dx + s * dy], axis=1)


def bearing_of(x_right: float, y_forward: float) -> float:
    """Yaw-style bearing of a planner-frame point: 0 ahead, + to the LEFT (so it adds to yaw)."""
    return math.atan2(-x_right, y_forward)


def lookahead_point(path_robot: np.ndarray, lookahead_m: float) -> np.ndarray | None:
    """The first path point at least ``lookahead_m`` from the robot and ahead of it (else the last one)."""
    if path_robot is None or len(path_robot) == 0:
        return None
    d = np.hypot(path_robot[:, 0], path_robot[:, 1])
    ahead = path_robot[:, 1] > -0.2
    idx = np.flatnonzero((d >= lookahead_m) & ahead)
    if idx.size:
        return path_robot[idx[0]]
    idx = np.flatnonzero(ahead)
    return path_robot[idx[-1]] if idx.size else None


def remaining_length(path_robot: np.ndarray) -> float:
    """Length of the path still ahead of the robot (points from the nearest one on)."""
    if path_robot is None or len(path_robot) < 2:
        return 0.0
    k = int(np.argmin(np.hypot(path_robot[:, 0], path_robot[:, 1])))
    return float(np.linalg.norm(np.diff(path_robot[k:], axis=0), axis=1).sum())


# ----------------------------------------------------------------------------------------------
# continuous: pure pursuit with speed limits
# ----------------------------------------------------------------------------------------------


class ContinuousController:
    """Pure pursuit on the latest path, slowed by obstacles ahead, curvature and frame latency."""

    def __init__(self, cfg: ControlConfig) -> None:
        self.cfg = cfg

    def command(self, path_robot: np.ndarray | None, free_m: float, frame_age_s: float) -> Command:
        cfg = self.cfg
        target = lookahead_point(path_robot, cfg.lookahead_m) if path_robot is not None else None
        if target is None or remaining_length(path_robot) < 0.3:
            return Command(0.0, 0.0, "end of path")
        b = bearing_of(float(target[0]), float(target[1]))
        if abs(b) > cfg.turn_in_place_rad:
            return turn_command(b, cfg, "turn toward path")
        ld2 = float(target[0] ** 2 + target[1] ** 2)
        curvature = 2.0 * (-float(target[0])) / max(ld2, 1e-6)  # + = left
        v = min(cfg.max_linear * cfg.nominal_speed_mps, cfg.cruise_speed_mps)
        v *= float(np.clip(free_m / cfg.slow_distance_m, 0.0, 1.0))
        v *= 1.0 / (1.0 + max(frame_age_s, 0.0) / cfg.latency_slowdown_s)
        v /= 1.0 + 1.5 * abs(curvature)
        v_min = cfg.min_linear * cfg.nominal_speed_mps
        if free_m < 0.4:
            return Command(0.0, 0.0, "blocked ahead")
        v = max(v, v_min)
        return twist_to_command(v, v * curvature, cfg, "pursuit")


# ----------------------------------------------------------------------------------------------
# stop-and-go (paper)
# ----------------------------------------------------------------------------------------------


class StopAndGoController:
    """align → advance ``step_m`` → stop → (wait for a frame taken after the stop) → replan."""

    def __init__(self, cfg: ControlConfig) -> None:
        self.cfg = cfg
        self.state = "wait_plan"
        self.path_odom: np.ndarray | None = None
        self.start_xy: np.ndarray | None = None
        self.stopped_at_t: float | None = None

    def new_plan(self, path_odom: np.ndarray, frame_t: float) -> bool:
        """Take a new plan; only a frame captured after the last stop counts (else: keep going)."""
        if self.state != "wait_plan":
            return False
        if self.stopped_at_t is not None and frame_t < self.stopped_at_t + self.cfg.settle_s:
            return False
        self.path_odom = path_odom
        self.state = "align"
        return True

    def reset(self) -> None:
        self.state, self.path_odom, self.start_xy = "wait_plan", None, None

    def command(self, odom: np.ndarray, now_t: float, speed_mps: float) -> Command:
        cfg = self.cfg
        if self.state == "wait_plan" or self.path_odom is None:
            return Command(0.0, 0.0, "wait for plan")
        path = odom_to_robot(self.path_odom, odom)
        target = lookahead_point(path, cfg.step_m)
        if target is None:
            return self._stop(now_t, "end of path")
        b = bearing_of(float(target[0]), float(target[1]))
        if self.state == "align":
            if abs(b) > cfg.align_tolerance_rad:
                return turn_command(b, cfg, "align")
            self.state, self.start_xy = "advance", odom[:2].copy()
        if self.state == "advance":
            if np.hypot(*(odom[:2] - self.start_xy)) >= cfg.step_m:
                return self._stop(now_t, "advanced one step")
            v = min(cfg.max_linear * cfg.nominal_speed_mps * 0.8, cfg.cruise_speed_mps)
            return twist_to_command(v, cfg.heading_gain * b, cfg, "advance")
        return Command(0.0, 0.0, "wait for plan")

    def halt(self, now_t: float) -> None:
        """Stopped from outside (the collision guard): wait for a plan from a frame after this."""
        self._stop(now_t, "halted")

    def _stop(self, now_t: float, reason: str) -> Command:
        self.state, self.path_odom = "wait_plan", None
        self.stopped_at_t = now_t
        return Command(0.0, 0.0, reason)


def heading_error(target_yaw: float, yaw: float) -> float:
    return float(wrap_pi(target_yaw - yaw))
