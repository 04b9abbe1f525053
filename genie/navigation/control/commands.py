"""Commands and the geometry both controllers share.

Paths come from the planner in the robot frame of the camera frame they were planned on; the navigator
moves them into the odometry frame (smooth dead reckoning, never jumps with a GPS correction) so that
they can be followed between frames. Commands are the SDK's normalised ``linear``/``angular`` in [-1, 1]
(angular +1 = turn left); speeds in m/s and rad/s are mapped with the nominal top speed and turn rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from genie.geometry.geo import wrap_pi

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
    #: advance once the path point is within this of the heading (the advance steers out the rest): a
    #: tighter tolerance spends a large share of a stop-and-go run turning back and forth to align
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


def heading_error(target_yaw: float, yaw: float) -> float:
    return float(wrap_pi(target_yaw - yaw))
