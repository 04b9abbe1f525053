"""Kinematics, limits, collisions, flips; sensors; the clock; GPS/ENU round trips."""

from __future__ import annotations

import math

import numpy as np
import pytest

from genie.geometry.geo import LocalFrame
from genie.geometry.robots import get_profile
from genie.sim import materials as M
from genie.sim.clock import SimClock
from genie.sim.dynamics import Dynamics, RobotState
from genie.sim.sensors import Gps, GpsConfig, Imu
from genie.sim.world import empty_world, paint_rect

DT = 0.02


def drive(dyn: Dynamics, s: RobotState, linear: float, angular: float, seconds: float) -> None:
    for k in range(round(seconds / DT)):
        dyn.step(s, linear, angular, DT, k * DT)


def test_straight_line_top_speed_and_acceleration_limit():
    w = empty_world((80, 80))
    p = get_profile("earth_rover_zero")
    dyn = Dynamics(w, p)
    s = RobotState(0, 0, 0)
    drive(dyn, s, 1.0, 0.0, 0.5)
    assert s.v == pytest.approx(0.5, abs=1e-9)  # 1 m/s² ramp
    drive(dyn, s, 1.0, 0.0, 9.5)
    assert s.v == pytest.approx(p.max_speed_mps) and p.max_speed_mps == pytest.approx(4 / 3.6)
    ramp = p.max_speed_mps**2 / 2  # distance covered while accelerating
    expected = ramp + p.max_speed_mps * (10 - p.max_speed_mps)
    assert s.x == pytest.approx(expected, abs=0.05) and abs(s.y) < 1e-9


def test_positive_angular_turns_left_ccw():
    dyn = Dynamics(empty_world((40, 40)), get_profile("earth_rover_zero"))
    s = RobotState(0, 0, 0)
    drive(dyn, s, 0.5, 1.0, 1.0)
    assert s.yaw > 0.8 and s.y > 0  # turned counter-clockwise, drifted left
    s2 = RobotState(0, 0, 0)
    drive(dyn, s2, 0.0, -1.0, 2.0)
    assert s2.yaw < -2.0 and math.hypot(s2.x, s2.y) < 1e-9  # turns on the spot


def test_mini_differs_from_zero():
    zero, mini = get_profile("earth_rover_zero"), get_profile("earth_rover_mini")
    a, b = Dynamics(empty_world(), zero), Dynamics(empty_world(), mini)
    assert b.limits.max_yaw_rate > a.limits.max_yaw_rate and b.limits.max_speed_mps < a.limits.max_speed_mps
    assert mini.footprint_length_m < zero.footprint_length_m


def test_collision_stops_and_counts_once():
    w = empty_world((40, 40))
    w.cylinders.add(3.0, 0.0, 0.1, 1.5, (90, 90, 90), "pole")
    w.invalidate()
    dyn = Dynamics(w, get_profile("earth_rover_zero"))
    s = RobotState(0, 0, 0)
    drive(dyn, s, 1.0, 0.0, 6.0)
    assert s.collisions == 1 and s.v == 0.0
    assert s.x + 0.28 <= 3.0 - 0.1 + 0.03  # front edge stopped at the pole
    drive(dyn, s, -1.0, 0.0, 1.0)  # backing off is allowed
    assert s.in_contact is False and s.x < 2.4
    drive(dyn, s, 1.0, 0.0, 4.0)
    assert s.collisions == 2


def test_curb_fast_flips_slow_does_not():
    w = empty_world((40, 40), material=M.SIDEWALK)
    paint_rect(w, 4.0, -10, 4.2, 10, M.CURB)
    paint_rect(w, 4.2, -10, 20, 10, M.ROAD)
    p = get_profile("earth_rover_zero")
    s = RobotState(0, 0, 0)
    drive(Dynamics(w, p), s, 1.0, 0.0, 8.0)
    assert s.flipped and "curb" in s.flip_reason
    s2 = RobotState(0, 0, 0)
    drive(Dynamics(w, p), s2, 0.5, 0.0, 16.0)  # 0.56 m/s < 0.8 m/s
    assert not s2.flipped and s2.x > 6


def test_grass_slows_the_robot():
    w = empty_world((40, 40), material=M.GRASS)
    s = RobotState(0, 0, 0)
    drive(Dynamics(w, get_profile("earth_rover_zero")), s, 1.0, 0.0, 5.0)
    assert s.v == pytest.approx(get_profile("earth_rover_zero").max_speed_mps * 0.6)


def test_gps_noise_statistics_and_zero_steadier_than_mini():
    rng = np.random.default_rng(0)
    zero = Gps(GpsConfig(noise_m=0.8, bias_sigma_m=1.2, jump_prob=0.0), rng)
    mini = Gps(GpsConfig(noise_m=2.0, bias_sigma_m=2.5, jump_prob=0.0), np.random.default_rng(1))
    ez = np.array([zero.fix(0, 0, t) for t in range(600)])
    em = np.array([mini.fix(0, 0, t) for t in range(600)])
    assert 0.3 < np.std(np.diff(ez[:, 0])) / math.sqrt(2) < 1.3
    assert np.std(em) > np.std(ez)
    jumpy = Gps(GpsConfig(noise_m=0.0, bias_sigma_m=0.0, jump_prob=1.0, jump_m=10), np.random.default_rng(2))
    assert math.hypot(*jumpy.fix(0, 0, 0.0)) > 4.0


def test_imu_axes():
    imu = Imu(np.random.default_rng(0), noise_g=0.0)
    a = imu.accel(accel_fwd=1.0, v=1.0, w=0.5, roughness=0.0, t=0.0)
    assert a[0] == pytest.approx(1.0) and a[1] > 0 and a[2] < 0  # up, left (centripetal), backwards
    north = imu.mag(math.pi / 2, 0.0)  # facing north: field along forward → z (south) negative
    assert north[2] < 0 and abs(north[1]) < 50
    assert imu.gyro(0.5, 0.0)[0] == pytest.approx(math.degrees(0.5), abs=1.5)


def test_gps_enu_round_trip():
    f = LocalFrame(30.48243713, 114.3026428)
    e = np.array([0.0, 12.5, -250.0, 1000.0])
    n = np.array([0.0, -7.25, 333.0, -800.0])
    lat, lon = f.to_latlon(e, n)
    e2, n2 = f.to_enu(lat, lon)
    assert np.max(np.abs(e2 - e)) < 1e-4 and np.max(np.abs(n2 - n)) < 1e-4  # tangent plane vs ellipsoid
    s_lat, s_lon = f"{lat[3]:.8f}", f"{lon[3]:.8f}"  # the SDK's string coordinates
    e3, n3 = f.to_enu(float(s_lat), float(s_lon))
    assert math.hypot(e3 - e[3], n3 - n[3]) < 0.005


def test_clock_modes():
    lock = SimClock("lockstep")
    assert lock.now() == 0.0 and lock.epoch() == pytest.approx(1_767_225_600.0)
    lock.advance(2.5)
    assert lock.now() == 2.5 and lock.real_seconds(10) == 0.0
    with pytest.raises(ValueError):
        lock.advance(-1)
    fast = SimClock("fast", speed=50)
    import time

    t0 = fast.now()
    time.sleep(0.05)
    assert fast.now() - t0 > 1.0  # 50× real time
    with pytest.raises(ValueError, match="clock mode"):
        SimClock("warp")
