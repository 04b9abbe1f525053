"""The EKF against the simulator's ground truth: noisy GPS with bias and jumps, biased compass, odometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from genie.geometry.geo import LocalFrame, wrap_pi
from genie.navigation.localization import Localizer, OdometryConfig
from genie.rover.base import Telemetry
from genie.sim.scenarios import parse_scenario
from genie.sim.simulator import Simulator
from tests.sim_helpers import flat_world


def telemetry(d: dict) -> Telemetry:
    g = d.get
    return Telemetry(
        g("battery"), g("signal_level"), g("orientation"), g("lamp"), g("speed"), g("gps_signal"),
        g("latitude"), g("longitude"), g("vibration"), g("timestamp"),
        g("accels", []), g("gyros", []), g("mags", []), g("rpms", []), d,
    )  # fmt: skip


def drive(sim: Simulator, seconds: float, teleport_at: float | None = None, distrust_m: float | None = None):
    """Drive a wavy course; return (EKF errors, raw GPS errors, yaw errors in degrees, localizer)."""
    p = sim.profile
    origin = LocalFrame(*sim.world.frame.to_latlon(0.0, 0.0))
    loc = Localizer(origin, odometry=OdometryConfig.for_profile(p.name, p.footprint_width_m))
    err, gps_err, yaw_err = [], [], []
    for k in range(int(seconds * 10)):
        t = k * 0.1
        lin = 0.8 if (t % 30) < 25 else 0.0
        ang = 0.4 * math.sin(t / 8)
        sim.control({"command": {"linear": lin, "angular": ang}})
        loc.command_hint(lin, ang)
        sim.step(0.1)
        if teleport_at is not None and abs(t - teleport_at) < 0.05:
            s = sim.state
            sim.teleport(s.x + 15.0, s.y, s.yaw)  # a push the odometry never saw
            if distrust_m is not None:
                loc.distrust_odometry(distrust_m)  # ... but the navigator saw the robot stall
        d = sim.data()
        if not d:
            continue
        loc.update(telemetry(d))
        pose = loc.pose_at(sim.epoch())
        if pose is None or t < 10:
            continue
        s = sim.state
        err.append(math.hypot(pose.east_m - s.x, pose.north_m - s.y))
        gx, gy = sim.gps_xy
        gps_err.append(math.hypot(gx - s.x, gy - s.y))
        yaw_err.append(abs(math.degrees(wrap_pi(pose.yaw_rad - s.yaw))))
    return np.array(err), np.array(gps_err), np.array(yaw_err), loc


def _sim(**sensors) -> Simulator:
    sc = parse_scenario(
        {"name": "loc", "mission": None, "clock": {"mode": "lockstep"}, "link": {"effects": False}, "sensors": sensors}
    )
    return Simulator(sc, world=flat_world(200))


def rmse(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a**2)))


def test_ekf_beats_raw_gps_and_rejects_jumps():
    sim = _sim(gps_jump_prob=0.03)
    err, gps_err, yaw_err, loc = drive(sim, 120)
    # measured: EKF 1.5 m vs raw fixes 2.8 m RMSE; heading 1.9° mean (compass 2° noise + 0.3° bias)
    assert rmse(err) < 0.7 * rmse(gps_err), (rmse(err), rmse(gps_err))
    assert rmse(err) < 2.0
    assert np.percentile(err, 95) < np.percentile(gps_err, 95)
    assert yaw_err.mean() < 3.0 and yaw_err.max() < 10.0
    assert loc.stats.gps_rejected >= 1  # jumps of 4–12 m are gated out
    pose = loc.pose
    assert 0.3 < pose.position_sigma_m < 3.0  # covariance reported, and honest about the GPS bias
    assert pose.covariance.shape == (3, 3) and np.allclose(pose.covariance, pose.covariance.T)


def test_compass_bias_is_estimated():
    sim = _sim(compass_noise_deg=1.0, gps_jump_prob=0.0)
    sim.compass.bias = true_bias = 8.0  # degrees, as a badly placed magnetometer would read
    _, _, yaw_err, loc = drive(sim, 150)
    est = -math.degrees(loc.pose.compass_offset_rad)
    assert abs(est - true_bias) < 0.5 * abs(true_bias), (est, true_bias)
    assert yaw_err[-300:].mean() < 0.5 * abs(true_bias)  # better than trusting the compass


def test_reanchors_after_an_unseen_displacement():
    sim = _sim(gps_jump_prob=0.0)
    err, _, _, loc = drive(sim, 60, teleport_at=30.0)
    assert loc.stats.gps_reanchored >= 1
    assert err[-50:].mean() < 3.0  # back on track within seconds of re-anchoring


def test_distrusting_odometry_after_a_stall_lets_gps_through_at_once():
    """After a stall the navigator tells the filter its odometry is off: the next fixes are fused at once
    instead of being rejected as jumps until enough of them agree."""
    err_plain, _, _, plain = drive(_sim(gps_jump_prob=0.0), 40, teleport_at=30.0)
    err, _, _, told = drive(_sim(gps_jump_prob=0.0), 40, teleport_at=30.0, distrust_m=16.0)
    assert told.stats.gps_reanchored == 0 and plain.stats.gps_reanchored >= 1
    k = len(err) - 95  # samples from ~0.5 s after the push on (t >= 10 s kept, 10 per second)
    assert err[k : k + 50].mean() < 0.5 * err_plain[k : k + 50].mean()


def test_not_ready_until_fix_and_heading():
    loc = Localizer()
    tel = Telemetry(90, 4, None, 0, 0.0, 30, None, None, 0, 1000.0)
    assert loc.update(tel) is None and not loc.ready
    tel = Telemetry(90, 4, 90.0, 0, 0.0, 30, 51.5, -0.17, 0, 1000.2)
    pose = loc.update(tel)
    assert pose is not None and pose.yaw_rad == pytest.approx(0.0, abs=1e-9)  # compass 90° = east = yaw 0
    assert loc.frame is not None and abs(pose.east_m) < 1e-6
    assert pose.to_robot(pose.east_m + 5, pose.north_m) == pytest.approx((0.0, 5.0))  # east is ahead
