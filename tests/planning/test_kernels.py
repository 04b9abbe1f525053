"""The compiled planner loops against plain numpy statements of the same definitions, on random inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from genie.planning import kernels


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_score_paths_matches_the_gather_definition(seed):
    rng = np.random.default_rng(seed)
    rows, cols, n, p = 40, 30, 200, 25
    blocked = rng.random(rows * cols) < 0.03
    cells = rng.integers(0, rows * cols, (n, p))
    beyond = np.where(rng.random((n, p)) < 0.1, rows * cols, cells)  # points the robot stands on
    cost = rng.random(rows * cols).astype(np.float32)
    paths = rng.normal(size=(n, p, 2))
    free, costs, exits = kernels.score_paths(blocked, beyond, cost, cells, 14, math.e, paths, 0.5)

    hit = np.append(blocked, False)[beyond]
    first = hit.argmax(axis=1)
    want_free = np.where(hit[np.arange(n), first], first, p)
    assert np.array_equal(free, want_free)
    kept = want_free >= 14
    assert np.array_equal(np.isfinite(costs), kept)
    cum = np.cumsum(cost[cells].astype(np.float64), axis=1)
    want = cum[np.arange(n), np.maximum(want_free - 1, 0)] + (p - want_free) * math.e
    assert np.allclose(costs[kept], want[kept], rtol=1e-12)
    end = np.maximum(want_free - 1, 1)
    start = np.minimum(np.rint(0.5 * end).astype(int), end - 1)
    assert np.allclose(exits, paths[np.arange(n), end] - paths[np.arange(n), start])


def test_segments_hit_finds_a_wall_between_two_points_and_not_beside_it():
    obstacle = np.zeros((20, 20), bool)
    obstacle[:, 10] = True  # a wall down column 10
    a = np.array([[5.0, 2.0], [5.0, 2.0], [5.0, 12.0]])
    b = np.array([[5.0, 18.0], [15.0, 8.0], [15.0, 19.0]])
    assert kernels.segments_hit(a, b, obstacle).tolist() == [True, False, False]


@pytest.mark.parametrize("seed", [0, 1])
def test_nearest_centres_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    sample = rng.normal(size=(60, 6))
    labels = rng.integers(0, 4, 60)
    points = rng.normal(size=(300, 6))
    centres = np.stack([sample[labels == c].mean(axis=0) for c in range(4)])
    want = ((points[:, None, :] - centres[None]) ** 2).sum(axis=2).argmin(axis=1)
    assert np.array_equal(kernels.nearest_centres(points, sample, labels), want)


def test_goal_misalignments_wraps_across_pi():
    bearings = np.array([[math.pi - 0.1, -math.pi + 0.1], [0.0, 0.0], [1.0, 1.0]])
    out = kernels.goal_misalignments(bearings, np.array([0, 2]), math.pi)
    assert out[0] == pytest.approx(0.1 / math.pi)
    assert out[1] == 0.0  # not listed
    assert out[2] == pytest.approx((math.pi - 1.0) / math.pi)


def test_clean_bev_marks_unobserved_clips_and_reports_range():
    trav = np.array([[-1.0, -0.01, 0.5], [1.0004, np.nan, 0.2]])
    out, has_inf, top = kernels.clean_bev(trav)
    assert np.isnan(out[0, 0]) and np.isnan(out[1, 1])
    assert out[0, 1] == 0.0 and out[1, 0] == 1.0 and out.dtype == np.float32
    assert not has_inf and top == pytest.approx(1.0004)
    assert kernels.clean_bev(np.array([[np.inf, 0.0]]))[1]
