"""Where the robot is: an EKF fusing GPS, compass, wheel odometry and IMU yaw rate in the local ENU frame.

Why an EKF over the raw fixes: the SDK's GPS is ~1 Hz with metre-level noise, a drifting bias and
occasional jumps of several metres, the compass is biased by a few degrees, and the navigator needs a
pose at 10 Hz to turn checkpoint coordinates into a goal in the robot frame. Wheel odometry (the
``rpms`` rows) carries the pose between fixes; GPS fixes pull position; the compass pulls yaw plus an
estimated bias (observable once the robot drives, through GPS position vs odometry heading).

State ``[east_m, north_m, yaw_rad, compass_offset_rad, gps_bias_east_m, gps_bias_north_m]`` with
``compass_yaw = yaw + offset`` and ``fix = position + gps_bias + noise``; the GPS bias is a slow
Ornstein-Uhlenbeck process (consumer receivers wander by a metre or two over minutes). Modelling it keeps
that slow wander from being read as heading error, and keeps the jump gate tight (the innovation of a
fix is small once position + bias is tracked), so an 8 m jump stands out.
GPS fixes whose Mahalanobis distance exceeds a χ² gate are rejected (jumps); after several consecutive
rejections that agree with each other the filter accepts the new position (it was the filter that was
wrong, e.g. after wheel slip). Compass readings are gated too (magnetic disturbances near metal).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from genie.geometry.geo import LocalFrame, compass_deg_to_yaw, wrap_pi
from genie.rover.base import Telemetry

#: χ² 99.9 % quantiles, 2 and 1 degrees of freedom
CHI2_2 = 13.82
CHI2_1 = 10.83
N_STATE = 6


@dataclass(frozen=True)
class OdometryConfig:
    """Wheel geometry for turning ``rpms`` into speed and turn rate (assumed: not published by FrodoBots)."""

    wheel_radius_m: float = 0.075
    track_m: float = 0.32

    @classmethod
    def for_profile(cls, profile_name: str, footprint_width_m: float) -> OdometryConfig:
        radius = 0.05 if "mini" in profile_name else 0.075
        return cls(wheel_radius_m=radius, track_m=footprint_width_m * 0.85)


@dataclass(frozen=True)
class LocalizationConfig:
    gps_sigma_m: float = 1.0  #: white noise of one fix
    gps_bias_sigma_m: float = 1.5  #: stationary spread of the slowly drifting bias
    gps_bias_tau_s: float = 120.0
    compass_sigma_deg: float = 3.0
    compass_bias_prior_deg: float = 6.0
    #: process noise: share of distance travelled (slip) and of rotation
    odom_pos_sigma_frac: float = 0.05
    odom_yaw_sigma_frac: float = 0.05
    yaw_random_walk_deg_per_s: float = 0.5
    bias_random_walk_deg_per_s: float = 0.02
    gps_gate_chi2: float = CHI2_2
    compass_gate_chi2: float = CHI2_1
    #: after this many consecutive rejected fixes that agree within gps_agree_m, re-anchor on GPS
    gps_reanchor_after: int = 6
    gps_agree_m: float = 4.0
    #: after the navigator reports a slip (a stall), fixes are let through for this long
    distrust_s: float = 3.0
    #: a gyro sample this close in time to an odometry row replaces its wheel-derived turn rate (the
    #: SDK reports the gyro once per 2 s, so a sample says nothing about the turn rate a second later)
    gyro_max_age_s: float = 0.15
    #: after this many consecutive rejected compass readings that agree, trust the compass again
    compass_reanchor_after: int = 10
    #: speed and turn rate at linear/angular = 1 (used only when the rover reports no wheel rpms)
    nominal_speed_mps: float = 1.1
    nominal_yaw_rate_rps: float = 1.4


@dataclass(frozen=True)
class Pose:
    """The fused pose at ``t`` (rover clock, Unix seconds)."""

    east_m: float
    north_m: float
    yaw_rad: float
    t: float
    covariance: np.ndarray  #: 3×3 over (east, north, yaw)
    compass_offset_rad: float
    speed_mps: float = 0.0
    yaw_rate_rps: float = 0.0

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.east_m, self.north_m])

    @property
    def position_sigma_m(self) -> float:
        """1-σ radius of the position uncertainty (square root of the largest eigenvalue)."""
        return float(math.sqrt(max(np.linalg.eigvalsh(self.covariance[:2, :2]).max(), 0.0)))

    @property
    def yaw_sigma_rad(self) -> float:
        return float(math.sqrt(max(self.covariance[2, 2], 0.0)))

    def to_robot(self, east_m: float, north_m: float) -> tuple[float, float]:
        """A world point → planner coordinates (x_right_m, y_forward_m)."""
        dx, dy = east_m - self.east_m, north_m - self.north_m
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return float(s * dx - c * dy), float(c * dx + s * dy)

    def to_world(self, x_right_m: np.ndarray, y_forward_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        xr, yf = np.asarray(x_right_m), np.asarray(y_forward_m)
        return self.east_m + c * yf + s * xr, self.north_m + s * yf - c * xr


@dataclass
class LocalizationStats:
    gps_accepted: int = 0
    gps_rejected: int = 0
    gps_reanchored: int = 0
    compass_accepted: int = 0
    compass_rejected: int = 0
    odometry_steps: int = 0
    events: list[str] = field(default_factory=list)


class Localizer:
    """Feed it every telemetry message (:meth:`update`); read :attr:`pose`."""

    def __init__(
        self,
        frame: LocalFrame | None = None,
        config: LocalizationConfig | None = None,
        odometry: OdometryConfig | None = None,
    ) -> None:
        self.frame = frame
        self.cfg = config or LocalizationConfig()
        self.odo = odometry or OdometryConfig()
        self.x = np.zeros(N_STATE)
        self.P = np.eye(N_STATE)
        self.t: float | None = None
        self.initialized = False
        self._have_xy = self._have_yaw = False
        self._last_fix: tuple[float, float] | None = None
        self._last_rpm_t: float | None = None
        self._last_gyro_t: float | None = None
        self._gyro_rate: float | None = None
        self._last_compass: float | None = None
        self._rejects: list[np.ndarray] = []
        self._compass_rejects: list[float] = []
        self._distrust: tuple[float, float] | None = None  #: (until rover time, position sigma m)
        self._cmd = (0.0, 0.0)
        self.v = 0.0
        self.w = 0.0
        self.stats = LocalizationStats()
        #: dead-reckoned pose (x, y, yaw) from odometry alone: smooth, never jumps with a GPS correction,
        #: so paths seen in one frame can be tracked in it until the next frame
        self.odom = np.zeros(3)

    # -- public -----------------------------------------------------------------------------------

    @property
    def ready(self) -> bool:
        return self._have_xy and self._have_yaw

    @property
    def pose(self) -> Pose | None:
        if not self.ready:
            return None
        return Pose(
            float(self.x[0]),
            float(self.x[1]),
            float(wrap_pi(self.x[2])),
            float(self.t or 0.0),
            self.P[:3, :3].copy(),
            float(wrap_pi(self.x[3])),
            self.v,
            self.w,
        )

    def pose_at(self, t: float) -> Pose | None:
        """The pose extrapolated to rover time ``t`` with the last speed and turn rate (telemetry is
        100–300 ms old when it arrives; at 0.5 rad/s that is several degrees of heading)."""
        p = self.pose
        if p is None:
            return None
        dt = min(max(t - p.t, 0.0), 1.0)
        if dt == 0.0:
            return p
        mid = p.yaw_rad + 0.5 * self.w * dt
        return Pose(
            p.east_m + self.v * math.cos(mid) * dt,
            p.north_m + self.v * math.sin(mid) * dt,
            float(wrap_pi(p.yaw_rad + self.w * dt)),
            t,
            p.covariance,
            p.compass_offset_rad,
            self.v,
            self.w,
        )

    def odom_at(self, t: float) -> np.ndarray:
        """The dead-reckoned (x, y, yaw) extrapolated to rover time ``t``."""
        o = self.odom.copy()
        dt = 0.0 if self.t is None else min(max(t - self.t, 0.0), 1.0)
        mid = o[2] + 0.5 * self.w * dt
        o += (self.v * math.cos(mid) * dt, self.v * math.sin(mid) * dt, self.w * dt)
        return o

    def distrust_odometry(self, sigma_m: float) -> None:
        """The wheels slipped (the robot pushed against something): the odometry of the last seconds is
        wrong by up to about ``sigma_m``, so widen the position uncertainty and let the next GPS fix
        through the jump gate instead of rejecting the truth as a jump."""
        if self._have_xy and self.t is not None:
            # for a few seconds: the fixes in flight still show where the robot was before the slip
            self._distrust = (self.t + self.cfg.distrust_s, float(sigma_m))

    def command_hint(self, linear: float, angular: float) -> None:
        """The last command sent (drives the motion model when the rover reports no wheel rpms)."""
        self._cmd = (float(linear), float(angular))

    def update(self, tel: Telemetry) -> Pose | None:
        """Fuse one /data message: odometry rows first (they carry time), then compass, then a new GPS fix."""
        t = tel.timestamp
        self._gyro(tel)
        used_rpms = self._odometry(tel)
        if t is not None and not used_rpms:
            self._predict_to(float(t), *self._model_twist(tel))
        if tel.orientation_deg is not None:
            self._compass(float(tel.orientation_deg))
        if tel.has_fix:
            self._gps(float(tel.latitude), float(tel.longitude))
        return self.pose

    # -- motion -------------------------------------------------------------------------------------

    def _gyro(self, tel: Telemetry) -> None:
        rows = [r for r in tel.gyros if isinstance(r, list | tuple) and len(r) >= 4]
        if rows:
            r = max(rows, key=lambda r: r[-1])
            if self._last_gyro_t is None or r[-1] > self._last_gyro_t:
                self._last_gyro_t, self._gyro_rate = float(r[-1]), math.radians(float(r[0]))

    def _turn_rate(self, wheel_w: float, t: float) -> float:
        if (
            self._gyro_rate is not None
            and self._last_gyro_t is not None
            and abs(t - self._last_gyro_t) < self.cfg.gyro_max_age_s
        ):
            return self._gyro_rate
        return wheel_w

    def _odometry(self, tel: Telemetry) -> bool:
        rows = sorted((r for r in tel.rpms if isinstance(r, list | tuple) and len(r) >= 5), key=lambda r: r[-1])
        if not rows:
            return False
        k = 2 * math.pi * self.odo.wheel_radius_m / 60.0
        for r in rows:
            rt = float(r[-1])
            if self._last_rpm_t is not None and rt <= self._last_rpm_t:
                continue
            vl = 0.5 * (float(r[0]) + float(r[2])) * k
            vr = 0.5 * (float(r[1]) + float(r[3])) * k
            v, w = 0.5 * (vl + vr), (vr - vl) / self.odo.track_m
            self._predict_to(rt, v, self._turn_rate(w, rt))
            self._last_rpm_t = rt
        return True

    def _model_twist(self, tel: Telemetry) -> tuple[float, float]:
        lin, ang = self._cmd
        v = abs(tel.speed) * (1 if lin >= 0 else -1) if tel.speed is not None else lin * self.cfg.nominal_speed_mps
        t = tel.timestamp or 0.0
        return v, self._turn_rate(ang * self.cfg.nominal_yaw_rate_rps, t)

    def _predict_to(self, t: float, v: float, w: float) -> None:
        self.v, self.w = v, w
        if self.t is None:
            self.t = t
            return
        dt = t - self.t
        if dt <= 0:
            return
        dt = min(dt, 2.0)  # a gap in telemetry must not fling the pose: the GPS will catch up
        c = self.cfg
        yaw = self.x[2]
        mid = yaw + 0.5 * w * dt
        self.x[0] += v * math.cos(mid) * dt
        self.x[1] += v * math.sin(mid) * dt
        self.x[2] = wrap_pi(yaw + w * dt)
        omid = self.odom[2] + 0.5 * w * dt
        self.odom += (v * math.cos(omid) * dt, v * math.sin(omid) * dt, w * dt)
        F = np.eye(N_STATE)
        a = math.exp(-dt / c.gps_bias_tau_s)
        F[4, 4] = F[5, 5] = a
        self.x[4:6] *= a
        F[0, 2] = -v * math.sin(mid) * dt
        F[1, 2] = v * math.cos(mid) * dt
        ds, dth = abs(v) * dt, abs(w) * dt
        q_pos = (c.odom_pos_sigma_frac * ds) ** 2 + 1e-4 * dt
        q_yaw = (c.odom_yaw_sigma_frac * dth) ** 2 + (math.radians(c.yaw_random_walk_deg_per_s) ** 2) * dt
        q_b = (math.radians(c.bias_random_walk_deg_per_s) ** 2) * dt
        q_g = (1 - a * a) * c.gps_bias_sigma_m**2
        self.P = F @ self.P @ F.T + np.diag([q_pos, q_pos, q_yaw, q_b, q_g, q_g])
        self.t = t
        self.stats.odometry_steps += 1

    # -- measurements -------------------------------------------------------------------------------

    def _kalman(self, H: np.ndarray, innov: np.ndarray, R: np.ndarray) -> None:
        S = H @ self.P @ H.T + R
        K = self.P @ H.T @ np.linalg.inv(S)
        self.x = self.x + K @ innov
        self.x[2], self.x[3] = wrap_pi(self.x[2]), wrap_pi(self.x[3])
        I_KH = np.eye(N_STATE) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ R @ K.T  # Joseph form: stays symmetric positive definite

    def _compass(self, deg: float) -> None:
        self._last_compass = deg
        z = float(compass_deg_to_yaw(deg))
        c = self.cfg
        r = math.radians(c.compass_sigma_deg) ** 2
        if not self._have_yaw:
            sb = math.radians(c.compass_bias_prior_deg) ** 2
            self.x[2], self.x[3] = z, 0.0
            self.P[2, 2], self.P[3, 3], self.P[2, 3] = r + sb, sb, -sb
            self.P[3, 2] = -sb
            self._have_yaw = True
            return
        H = np.array([[0.0, 0.0, 1.0, 1.0, 0.0, 0.0]])
        innov = np.array([float(wrap_pi(z - self.x[2] - self.x[3]))])
        S = float((H @ self.P @ H.T)[0, 0]) + r
        if innov[0] ** 2 / S > c.compass_gate_chi2:
            self.stats.compass_rejected += 1
            self._compass_rejects.append(float(innov[0]))
            recent = np.asarray(self._compass_rejects[-c.compass_reanchor_after :])
            if len(recent) >= c.compass_reanchor_after and np.ptp(recent) < math.radians(20):
                # the compass keeps disagreeing, consistently: the filter's yaw drifted (slip), not the compass
                self.x[2] = wrap_pi(self.x[2] + float(np.median(recent)))
                self.P[2, :] = self.P[:, 2] = 0.0
                self.P[2, 2] = r + self.P[3, 3]
                self.P[2, 3] = self.P[3, 2] = -self.P[3, 3]
                self._compass_rejects.clear()
                self.stats.events.append("re-anchored yaw on the compass")
            return
        self._compass_rejects.clear()
        self._kalman(H, innov, np.array([[r]]))
        self.stats.compass_accepted += 1

    def _gps(self, lat: float, lon: float) -> None:
        if self._last_fix == (lat, lon):
            return  # telemetry repeats the last 1 Hz fix: fuse each fix once
        self._last_fix = (lat, lon)
        if self.frame is None:
            self.frame = LocalFrame(lat, lon)
        e, n = self.frame.to_enu(lat, lon)
        z = np.array([float(e), float(n)])
        c = self.cfg
        R = np.eye(2) * c.gps_sigma_m**2
        if not self._have_xy:
            sb = c.gps_bias_sigma_m**2
            self.x[:2], self.x[4:6] = z, 0.0
            self.P[:2, :2] = np.eye(2) * (c.gps_sigma_m**2 + sb)
            self.P[4:6, 4:6] = np.eye(2) * sb
            self.P[0, 4] = self.P[4, 0] = self.P[1, 5] = self.P[5, 1] = -sb
            self._have_xy = True
            self.stats.gps_accepted += 1
            return
        if self._distrust is not None:
            until, sigma = self._distrust
            if self.t is not None and self.t <= until:
                for i in (0, 1):  # at least this uncertain until the window ends
                    self.P[i, i] = max(self.P[i, i], sigma**2)
            else:
                self._distrust = None
        H = np.zeros((2, N_STATE))
        H[0, 0] = H[1, 1] = H[0, 4] = H[1, 5] = 1.0
        innov = z - self.x[:2] - self.x[4:6]
        S = H @ self.P @ H.T + R
        d2 = float(innov @ np.linalg.solve(S, innov))
        if d2 > c.gps_gate_chi2:
            self.stats.gps_rejected += 1
            self._rejects.append(z)
            recent = self._rejects[-c.gps_reanchor_after :]
            if len(recent) >= c.gps_reanchor_after and np.ptp(np.asarray(recent), axis=0).max() < c.gps_agree_m * 2:
                # the fixes agree with each other and not with us: we drifted (slip, a push), re-anchor
                self.x[:2] = np.mean(recent, axis=0) - self.x[4:6]
                self.P[:2, :] = 0.0
                self.P[:, :2] = 0.0
                self.P[:2, :2] = R * 2 + np.eye(2) * c.gps_bias_sigma_m**2
                self._rejects.clear()
                self.stats.gps_reanchored += 1
                self.stats.events.append(f"re-anchored on GPS after {c.gps_reanchor_after} rejected fixes")
            return
        self._rejects.clear()
        self._kalman(H, innov, R)
        self.stats.gps_accepted += 1
