"""The rover's telemetry: its sensors sampled each step and the ``/data`` message that crosses the link.

The IMU reports in 2 s batches and the GPS at its own rate, as the real rover does; each telemetry
message is produced on the rover at ``telemetry_hz`` and reaches the SDK one link latency later (or
is lost), so ``/data`` always shows the newest message that has *arrived*.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from genie.geometry.geo import LocalFrame, wrap_360
from genie.geometry.robots import RobotProfile
from genie.sim import materials as M
from genie.sim.dynamics import RobotState
from genie.sim.link import SimulatedLink
from genie.sim.scenarios import Scenario
from genie.sim.sensors import Battery, Compass, CompassConfig, Gps, GpsConfig, Imu, wheel_rpms

IMU_BATCH_S = 2.0  #: the rover reports its IMU every 2 s


def sensor_configs(sc: Scenario) -> tuple[GpsConfig, CompassConfig]:
    """Profile defaults (the Zero's GPS is steadier than the Mini's), overridden by the scenario."""
    mini = "mini" in sc.robot.profile
    s = sc.sensors
    gps = GpsConfig(
        noise_m=s.gps_noise_m if s.gps_noise_m is not None else (2.0 if mini else 0.8),
        bias_sigma_m=s.gps_bias_m if s.gps_bias_m is not None else (2.5 if mini else 1.2),
        jump_prob=s.gps_jump_prob if s.gps_jump_prob is not None else (0.03 if mini else 0.008),
        jump_m=s.gps_jump_m,
    )
    compass = CompassConfig(
        noise_deg=s.compass_noise_deg if s.compass_noise_deg is not None else (4.0 if mini else 2.0),
        bias_deg=s.compass_bias_deg if s.compass_bias_deg is not None else (6.0 if mini else 3.0),
    )
    return gps, compass


def _empty_imu_batch() -> dict[str, list]:
    return {"accels": [], "gyros": [], "mags": []}


class TelemetryFeed:
    """The rover's sensors, the telemetry messages in flight and the newest one the SDK has."""

    def __init__(
        self,
        scenario: Scenario,
        profile: RobotProfile,
        frame: LocalFrame,
        link: SimulatedLink,
        epoch: Callable[[float], float],
    ) -> None:
        self.scenario = scenario
        self.profile = profile
        self.frame = frame
        self.link = link
        self.epoch = epoch
        seed = scenario.world.seed
        gps_cfg, compass_cfg = sensor_configs(scenario)
        self.gps = Gps(gps_cfg, np.random.default_rng(seed + 1001))
        self.compass = Compass(compass_cfg, np.random.default_rng(seed + 1002))
        self.imu = Imu(np.random.default_rng(seed + 1003))
        self.battery = Battery(scenario.robot.battery_pct)
        self.telemetry: dict[str, Any] = {}
        self.telemetry_t: float | None = None
        self.queue: deque = deque()
        self.gps_xy: tuple[float, float] | None = None
        self.gps_signal = 0.0
        self.imu_batch: dict[str, list] = _empty_imu_batch()
        self._imu_cur: dict[str, list] = _empty_imu_batch()
        self._rpms: deque = deque(maxlen=10)
        self.next_tel = 0.0
        self.next_gps = 0.0
        self.next_imu_batch = IMU_BATCH_S

    def sample(self, t: float, dt: float, s: RobotState) -> None:
        """Battery, IMU and GPS after the step of ``dt`` seconds that ended at ``t``."""
        self.battery.step(dt, s.v)
        rough = float(M.ROUGHNESS[s.material])
        self._imu_cur["accels"].append(self.imu.accel(s.accel_fwd, s.v, s.w, rough, self.epoch(t)))
        if t >= self.next_imu_batch:
            self._imu_cur["gyros"].append(self.imu.gyro(s.w, self.epoch(t)))
            self._imu_cur["mags"].append(self.imu.mag(s.yaw, self.epoch(t)))
            self.imu_batch = self._imu_cur
            self._imu_cur = _empty_imu_batch()
            self.next_imu_batch += IMU_BATCH_S
        if t >= self.next_gps:
            self.next_gps += 1.0 / self.gps.cfg.rate_hz
            if self.link.faults.active("gps_loss", t):
                self.gps_signal = 0.0
            else:
                self.gps_xy = self.gps.fix(s.x, s.y, t)
                self.gps_signal = float(np.clip(31.25 + self.link.rng.normal(0, 1.5), 20, 40))

    def send(self, t: float, now: float, down: bool, s: RobotState) -> None:
        """At the telemetry rate, a message leaves the rover at ``t`` (``now``: the step's start, when the
        link judges latency spikes)."""
        if t < self.next_tel:
            return
        lk = self.scenario.link
        self.next_tel += 1.0 / lk.telemetry_hz
        track = self.profile.footprint_width_m * 0.85
        radius = 0.05 if "mini" in self.profile.name else 0.075
        self._rpms.append(wheel_rpms(s.v, s.w, track, radius, self.epoch(t)))
        counters = self.link.counters
        if down or self.link.rng.random() < lk.loss:
            counters.telemetry_lost += 1
        else:
            # the latency is drawn before the message: both take from the link's generator
            self.queue.append((t + self.link.latency(now), self.message(t, s)))
            counters.telemetry_sent += 1

    def receive(self, t: float) -> None:
        """The messages that reach the SDK by ``t``, stamped with their arrival time."""
        while self.queue and self.queue[0][0] <= t:
            arrival, msg = self.queue.popleft()
            msg["timestamp"] = self.epoch(arrival)
            self.telemetry, self.telemetry_t = msg, arrival

    def message(self, t: float, s: RobotState) -> dict[str, Any]:
        lat = lon = None
        if self.gps_xy is not None:
            lat, lon = self.frame.to_latlon(*self.gps_xy)
        signal = self.scenario.link.signal_level
        if self.link.faults.active("latency_spike", t):
            signal = max(0, signal - 2)
        return {
            "battery": round(self.battery.pct, 1),
            "signal_level": signal,
            "orientation": int(round(float(wrap_360(self.compass.heading_deg(s.yaw))))) % 360,
            "lamp": int(self.link.cmd.lamp),
            "speed": round(abs(s.v), 3),
            "gps_signal": round(self.gps_signal, 2),
            "latitude": None if lat is None else float(lat),
            "longitude": None if lon is None else float(lon),
            "vibration": round(
                float(M.ROUGHNESS[s.material]) * min(abs(s.v), 1.2) * 0.8 + abs(self.link.rng.normal(0, 0.01)), 3
            ),
            "timestamp": None,
            "accels": [list(r) for r in self.imu_batch["accels"]],
            "gyros": [list(r) for r in self.imu_batch["gyros"]],
            "mags": [list(r) for r in self.imu_batch["mags"]],
            "rpms": [list(r) for r in self._rpms],
        }

    def latlon(self) -> tuple[float | None, float | None]:
        """Where the newest telemetry the SDK has puts the rover (what checkpoint and intervention calls use)."""
        return self.telemetry.get("latitude"), self.telemetry.get("longitude")
