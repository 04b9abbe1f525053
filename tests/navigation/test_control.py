"""Control: pure pursuit turns the right way and slows down; stop-and-go aligns, advances 1 m, stops."""

from __future__ import annotations

import math

import numpy as np
import pytest

from genie.navigation.control import (
    ContinuousController,
    ControlConfig,
    StopAndGoController,
    odom_to_robot,
    robot_to_odom,
    twist_to_command,
)


def arc(right: float) -> np.ndarray:
    """A path curving to the right (right > 0) or left, planner frame."""
    y = np.linspace(0, 6, 61)
    return np.stack([right * (y / 6) ** 2 * 3, y], axis=1)


def test_pursuit_turns_toward_the_path_and_limits_speed():
    c = ContinuousController(ControlConfig())
    right = c.command(arc(1.0), free_m=8.0, frame_age_s=0.1)
    left = c.command(arc(-1.0), free_m=8.0, frame_age_s=0.1)
    straight = c.command(arc(0.0), free_m=8.0, frame_age_s=0.1)
    assert right.angular < 0 < left.angular and straight.angular == pytest.approx(0.0, abs=1e-9)
    assert straight.linear > right.linear > 0  # curvature slows it down
    cfg = ControlConfig()  # never faster than the cruise cap, the speed a kerb can be taken at
    assert straight.linear * cfg.nominal_speed_mps == pytest.approx(cfg.cruise_speed_mps / (1 + 0.1 / 0.8), rel=1e-6)
    near = c.command(arc(0.0), free_m=1.0, frame_age_s=0.1)
    stale = c.command(arc(0.0), free_m=8.0, frame_age_s=1.5)
    assert near.linear < straight.linear and stale.linear < straight.linear
    assert c.command(arc(0.0), free_m=0.2, frame_age_s=0.1).linear == 0.0  # blocked: stop
    behind = np.array([[0.0, 0.0], [-3.0, -0.1], [-4.0, -1.0]])
    assert c.command(behind, 8.0, 0.1).linear == 0.0  # path leaves sideways: turn in place first


def test_frames_round_trip_and_command_limits():
    pose = np.array([3.0, -2.0, 0.7])
    p = arc(1.0)
    assert np.allclose(odom_to_robot(robot_to_odom(p, pose), pose), p)
    # facing north (yaw π/2), a point 1 m ahead is 1 m north
    assert np.allclose(robot_to_odom(np.array([[0.0, 1.0]]), np.array([0, 0, math.pi / 2])), [[0, 1]], atol=1e-12)
    cmd = twist_to_command(10.0, -10.0, ControlConfig())
    assert cmd.linear == ControlConfig().max_linear and cmd.angular == -ControlConfig().max_angular


def test_stop_and_go_align_advance_one_metre_stop_then_wait_for_fresh_frame():
    cfg = ControlConfig(mode="stop-and-go")
    c = StopAndGoController(cfg)
    odom = np.array([0.0, 0.0, 0.0])  # facing +x
    path = robot_to_odom(np.stack([np.full(30, 1.5), np.linspace(0, 4, 30)], 1), odom)  # off to the right
    assert c.new_plan(path, frame_t=0.0)
    first = c.command(odom, 0.0, 0.0)
    assert first.linear == 0.0 and first.angular < 0  # align: turn right in place
    odom = np.array([0.0, 0.0, math.atan2(-(1.5 - 0.0), 1.0) * 0 - 0.98])  # now facing the 1 m waypoint
    target = odom_to_robot(path, odom)
    odom[2] += math.atan2(
        -target[np.argmax(np.hypot(*target.T) >= 1.0), 0], target[np.argmax(np.hypot(*target.T) >= 1.0), 1]
    )
    adv = c.command(odom, 0.5, 0.0)
    assert adv.linear > 0 and c.state == "advance"
    step = odom.copy()
    step[:2] += 1.05 * np.array([math.cos(odom[2]), math.sin(odom[2])])
    stop = c.command(step, 2.0, 0.5)
    assert (stop.linear, stop.angular) == (0.0, 0.0) and c.state == "wait_plan"
    assert not c.new_plan(path, frame_t=2.1)  # captured before the robot had settled: ignored
    assert c.new_plan(path, frame_t=2.0 + cfg.settle_s + 0.01)


def test_invalid_mode():
    with pytest.raises(ValueError, match="mode"):
        ControlConfig(mode="zigzag")
