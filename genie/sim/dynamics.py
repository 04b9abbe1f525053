"""Robot motion: a unicycle with acceleration and turn-rate limits, collisions and flips.

Commands are the SDK's normalised ``linear``/``angular`` in [-1, 1]; +angular turns left (CCW). The
surface under the robot scales its speed; entering a curb or a steep edge faster than the material
allows flips the robot (a flipped robot scores 0 in ERC and stays down until a reset). A collision
undoes the step, stops the robot and is counted once per contact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from genie.geometry.robots import RobotProfile
from genie.sim import materials as M
from genie.sim.world import World


@dataclass
class DriveLimits:
    """Per-profile motion limits (assumed; the SDK publishes only the ~4 km/h top speed)."""

    max_speed_mps: float
    max_reverse_mps: float
    max_yaw_rate: float  #: rad/s at angular = ±1
    accel: float  #: m/s²
    yaw_accel: float  #: rad/s²


def limits_for(profile: RobotProfile) -> DriveLimits:
    if "mini" in profile.name:
        return DriveLimits(profile.max_speed_mps * 0.9, 0.5, 2.0, 1.6, 7.0)
    return DriveLimits(profile.max_speed_mps, 0.5, 1.4, 1.0, 4.0)


@dataclass
class RobotState:
    x: float
    y: float
    yaw: float
    v: float = 0.0
    w: float = 0.0
    flipped: bool = False
    flip_reason: str = ""
    collisions: int = 0
    in_contact: bool = False
    odometer_m: float = 0.0
    accel_fwd: float = 0.0  #: last step's longitudinal acceleration (IMU)
    material: int = M.PAVED
    contact_xy: tuple[float, float] = (0.0, 0.0)


def _approach(value: float, target: float, max_delta: float) -> float:
    return value + max(-max_delta, min(max_delta, target - value))


class Dynamics:
    """Steps one robot in one world."""

    def __init__(self, world: World, profile: RobotProfile) -> None:
        self.world = world
        self.profile = profile
        self.limits = limits_for(profile)

    def step(self, s: RobotState, linear: float, angular: float, dt: float, t: float) -> None:
        """Advance ``s`` by ``dt`` seconds under a command held for the whole step."""
        lim = self.limits
        if s.flipped:
            s.v = s.w = s.accel_fwd = 0.0
            return
        linear = max(-1.0, min(1.0, linear))
        angular = max(-1.0, min(1.0, angular))
        s.material = int(self.world.material_at(s.x, s.y))
        factor = float(M.SPEED_FACTOR[s.material])
        v_target = linear * (lim.max_speed_mps if linear >= 0 else lim.max_reverse_mps) * factor
        w_target = angular * lim.max_yaw_rate
        v_old = s.v
        v = _approach(s.v, v_target, lim.accel * dt)
        w = _approach(s.w, w_target, lim.yaw_accel * dt)
        yaw_mid = s.yaw + 0.5 * w * dt
        nx, ny = s.x + v * math.cos(yaw_mid) * dt, s.y + v * math.sin(yaw_mid) * dt
        nyaw = math.remainder(s.yaw + w * dt, 2 * math.pi)
        if (v != 0.0 or w != 0.0) and self.world.collides(
            nx, ny, nyaw, self.profile.footprint_length_m, self.profile.footprint_width_m, t
        ):
            if not s.in_contact:
                s.collisions += 1
                s.contact_xy = (s.x, s.y)
            s.in_contact = True
            s.v = s.w = 0.0
            s.accel_fwd = -v_old / dt if dt > 0 else 0.0
            return
        if s.in_contact and math.hypot(nx - s.contact_xy[0], ny - s.contact_xy[1]) > 0.05:
            s.in_contact = False  # one contact until the robot has really moved away
        # what the front (or back, reversing) edge rolls onto decides a flip
        edge = math.copysign(self.profile.footprint_length_m / 2, v) if v else 0.0
        ahead = int(self.world.material_at(nx + edge * math.cos(nyaw), ny + edge * math.sin(nyaw)))
        if ahead != s.material and abs(v) > M.FLIP_SPEED[ahead]:
            s.flipped = True
            s.flip_reason = f"entered {M.MATERIALS[ahead].name} at {abs(v):.2f} m/s"
            v = w = 0.0
        s.accel_fwd = (v - v_old) / dt if dt > 0 else 0.0
        s.odometer_m += abs(v) * dt
        s.x, s.y, s.yaw, s.v, s.w = nx, ny, nyaw, v, w
