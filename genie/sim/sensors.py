"""Sensor models: GPS (≈1 Hz, metre-level noise, drifting bias, occasional jumps), compass (noise +
bias), IMU and wheel rpm rows in the SDK's layout, battery.

SDK axes (facts file): accels in g with x up, y left, z backwards; gyros in deg/s with x yaw, y pitch,
z roll; mags raw LSB (/3000 = gauss) with x up, y west, z south for a north-facing robot, i.e. the same
body axes as the accelerometer; rpms ``[fl, fr, rl, rr, t]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from genie.geometry.geo import yaw_to_compass_deg

G = 9.80665
MAG_LSB_PER_GAUSS = 3000.0
_FIELD_H_GAUSS, _FIELD_DOWN_GAUSS = 0.19, 0.44  # a mid-latitude Earth field


@dataclass
class GpsConfig:
    noise_m: float = 1.0
    bias_sigma_m: float = 1.5  #: stationary spread of the slowly drifting bias
    bias_tau_s: float = 120.0
    jump_prob: float = 0.01  #: per fix
    jump_m: float = 8.0
    jump_duration_s: float = 4.0
    rate_hz: float = 1.0


@dataclass
class CompassConfig:
    noise_deg: float = 2.0
    bias_deg: float = 3.0


class Gps:
    """Noisy fixes of the true ENU position; the bias is an Ornstein-Uhlenbeck process."""

    def __init__(self, cfg: GpsConfig, rng: np.random.Generator) -> None:
        self.cfg, self.rng = cfg, rng
        self.bias = rng.normal(0, cfg.bias_sigma_m, 2)
        self.jump = np.zeros(2)
        self.jump_until = -1.0
        self.last_t: float | None = None

    def fix(self, x: float, y: float, t: float) -> tuple[float, float]:
        c = self.cfg
        dt = 0.0 if self.last_t is None else t - self.last_t
        self.last_t = t
        if dt > 0:
            a = math.exp(-dt / c.bias_tau_s)
            self.bias = a * self.bias + math.sqrt(1 - a * a) * c.bias_sigma_m * self.rng.normal(size=2)
        if t >= self.jump_until:
            self.jump = np.zeros(2)
            if self.rng.random() < c.jump_prob:
                ang = self.rng.uniform(0, 2 * math.pi)
                self.jump = c.jump_m * self.rng.uniform(0.5, 1.5) * np.array([math.cos(ang), math.sin(ang)])
                self.jump_until = t + c.jump_duration_s
        e = self.bias + self.jump + self.rng.normal(0, c.noise_m, 2)
        return x + float(e[0]), y + float(e[1])


class Compass:
    def __init__(self, cfg: CompassConfig, rng: np.random.Generator) -> None:
        self.cfg, self.rng = cfg, rng
        self.bias = rng.normal(0, 1) * cfg.bias_deg

    def heading_deg(self, yaw: float) -> float:
        return float(yaw_to_compass_deg(yaw)) + self.bias + float(self.rng.normal(0, self.cfg.noise_deg))


class Imu:
    """Accelerometer/gyro/magnetometer samples in the SDK's body axes."""

    def __init__(self, rng: np.random.Generator, noise_g: float = 0.01) -> None:
        self.rng, self.noise_g = rng, noise_g

    def accel(self, accel_fwd: float, v: float, w: float, roughness: float, t: float) -> list[float]:
        n = self.rng.normal(0, self.noise_g * (1 + 8 * roughness * min(abs(v), 1.0)), 3)
        return [1.0 + n[0], v * w / G + n[1], -accel_fwd / G + n[2], t]

    def gyro(self, w: float, t: float) -> list[float]:
        n = self.rng.normal(0, 0.3, 3)
        return [math.degrees(w) + n[0], n[1], n[2], t]

    def mag(self, yaw: float, t: float) -> list[float]:
        # world field (east, north, up) = (0, H, -Z); body: forward f, left l
        h, z = _FIELD_H_GAUSS, _FIELD_DOWN_GAUSS
        left = h * math.cos(yaw)  # B · (-sin yaw, cos yaw)
        back = -h * math.sin(yaw)  # -(B · (cos yaw, sin yaw))
        n = self.rng.normal(0, 0.004, 3)
        return [
            (-z + n[0]) * MAG_LSB_PER_GAUSS,
            (left + n[1]) * MAG_LSB_PER_GAUSS,
            (back + n[2]) * MAG_LSB_PER_GAUSS,
            t,
        ]


def wheel_rpms(v: float, w: float, track_m: float, wheel_radius_m: float, t: float) -> list[float]:
    """[fl, fr, rl, rr, t] for a skid-steer base."""
    vl, vr = v - w * track_m / 2, v + w * track_m / 2
    k = 60.0 / (2 * math.pi * wheel_radius_m)
    return [vl * k, vr * k, vl * k, vr * k, t]


class Battery:
    """Percent; drains with time and more while driving."""

    def __init__(self, start_pct: float = 96.0) -> None:
        self.pct = start_pct

    def step(self, dt: float, v: float) -> None:
        self.pct = max(0.0, self.pct - dt * (0.0012 + 0.004 * abs(v)))
