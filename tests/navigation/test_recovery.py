"""Recovery: stuck detection, escalation, and the local map that remembers dead ends."""

from __future__ import annotations

import math

import numpy as np

from genie.geometry.grid import GridSpec
from genie.navigation import path_length, prefer_full_branch
from genie.navigation.behaviors import Escalation
from genie.navigation.config import RecoveryConfig
from genie.navigation.localization import Pose
from genie.navigation.mapping import LocalMap
from genie.navigation.stuck import StuckDetector
from genie.planning import Planner, PlannerConfig


def pose(x=0.0, y=0.0, yaw=math.pi / 2) -> Pose:
    return Pose(x, y, yaw, 0.0, np.eye(3), 0.0)


def test_stuck_detector_reasons():
    cfg = RecoveryConfig(no_path_cycles=3, no_progress_s=10, guard_trips=2)
    d = StuckDetector(cfg)
    for _ in range(3):
        d.on_plan(False)
    assert d.check(1.0, 50.0) == "no_path"
    d.reset(0.0)
    assert d.check(1.0, 50.0) is None
    assert d.check(5.0, 45.0) is None  # progress
    assert d.check(14.0, 44.5) is None and d.check(16.0, 44.4) == "no_progress"
    d.reset(20.0)
    d.on_guard(20.0)
    d.on_guard(21.0)
    assert d.check(21.0, None) == "collision_guard"


def test_escalation_at_one_place_and_reset_elsewhere():
    r = Escalation(RecoveryConfig(max_attempts=4))
    seq = [r.next_behaviour(0.0, 0.0, "no_path") for _ in range(5)]
    assert seq == ["scan", "backtrack", "branch", "backtrack", "intervention"]
    assert r.next_behaviour(50.0, 0.0, "no_path") == "scan"  # somewhere else: start over


def test_dead_end_memory_makes_the_planner_pick_the_other_branch():
    """A Y junction: both arms free. Once the left arm is remembered as a dead end, the plan goes right."""
    g = GridSpec(120, 120, 8.0 / 120)
    rr, cc = np.mgrid[0 : g.rows, 0 : g.cols]
    x, y = g.cell_to_xy(rr, cc)
    bev = np.zeros(g.shape, np.float32)
    bev[(np.abs(x) < 0.7) & (y < 3.0)] = 1.0  # stem
    bev[(np.abs(x + (y - 3.0)) < 0.7) & (y >= 2.5)] = 1.0  # left arm (x decreasing)
    bev[(np.abs(x - (y - 3.0)) < 0.7) & (y >= 2.5)] = 1.0  # right arm
    planner = Planner(PlannerConfig())
    p = pose()  # at the origin facing north: planner x_right = east
    goal = (-1.0, 20.0)  # slightly left: the left arm is the natural choice
    first = planner.plan(bev, goal, g.resolution_m)
    assert first.ok and first.path_xy_m[-1, 0] < -1.0
    m = LocalMap(size_m=100)
    m.mark_dead_end(-2.0, 5.0, 1.8)  # the left arm, where the robot got stuck in it
    blocked = m.apply_memory(bev, g, p)
    second = planner.plan(blocked, goal, g.resolution_m)
    assert second.ok
    ex, ey = p.to_world(second.path_xy_m[:, 0], second.path_xy_m[:, 1])
    assert not m.is_dead(ex, ey).any()  # the plan no longer enters the remembered dead end
    # ... and the navigator does not commit to the stub that is left of the left arm: it takes the right arm
    follow = prefer_full_branch(second, g.forward_extent_m)
    assert follow[-1, 0] > 1.0 and path_length(follow) > 0.8 * g.forward_extent_m


def test_local_map_fuses_trail_and_forgets_on_request():
    m = LocalMap(size_m=100)
    for k in range(20):
        m.visit(0.0, k * 0.6)
    assert m.trail_point_back(5.0)[1] < 11.4 - 4.5
    g = GridSpec(60, 60, 0.1)
    bev = np.full(g.shape, 0.2, np.float32)
    m.fuse(bev, g, pose())
    v = m.traversability(np.array([0.0]), np.array([3.0]))
    assert abs(float(v[0]) - 0.2) < 1e-5
    assert np.isnan(m.traversability(np.array([30.0]), np.array([30.0]))[0])
    m.mark_dead_end(0.0, 5.0, 2.0)
    assert m.is_dead(np.array([0.0]), np.array([5.5]))[0]
    assert m.clear_dead_ends_near(0.0, 4.0, 3.0) == 1 and not m.is_dead(np.array([0.0]), np.array([5.5]))[0]


def test_local_map_at_night_near_views_outweigh_far_ones():
    """At night a cell that looked blocked at the beam's fading edge and free from 2 m reads free, a later
    far glance barely moves a near view, and the closest range each cell was seen from is kept. By day
    every view counts fully, and the closest range is kept as well."""
    g = GridSpec(120, 120, 8.0 / 120)
    p_far, p_near = pose(0.0, -5.0), pose(0.0, 1.0)  # facing north, the cell at y = 3 is 8 m / 2 m ahead
    cell = (np.array([0.0]), np.array([2.9]))
    zeros, ones = np.zeros(g.shape, np.float32), np.ones(g.shape, np.float32)
    m = LocalMap(size_m=100)
    ix, iy = m.cell(0.0, 2.9)
    m.fuse(zeros, g, p_far, ranged=True)
    assert float(m.traversability(*cell)[0]) < 0.05
    assert 7.0 < float(m.nearest[iy, ix]) < 8.1
    m.fuse(ones, g, p_near, ranged=True)
    assert float(m.traversability(*cell)[0]) > 0.75  # one near view outweighs the far one
    m.fuse(zeros, g, p_far, ranged=True)
    assert float(m.traversability(*cell)[0]) > 0.6  # and a far glance afterwards does not undo it
    assert float(m.nearest[iy, ix]) < 2.2
    day = LocalMap(size_m=100)
    day.fuse(zeros, g, p_far)
    day.fuse(ones, g, p_near)
    assert 0.5 < float(day.traversability(*cell)[0]) < 0.6  # a plain running mean
    day.fuse(zeros, g, p_far)
    assert float(day.traversability(*cell)[0]) < 0.5
    assert float(day.nearest[iy, ix]) < 2.2  # by day too, the closest range is kept
