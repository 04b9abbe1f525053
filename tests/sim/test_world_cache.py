"""What the collision test asks every 20 ms step is cached, and the cache follows the world: an obstacle added
later counts at once, and a point query answers as the array query does."""

from __future__ import annotations

import numpy as np

from genie.sim import materials as M
from genie.sim.world import empty_world, paint_rect


def test_blocking_obstacles_follow_added_ones_and_invalidate():
    w = empty_world((20.0, 20.0), 0.05, M.PAVED)
    w.cylinders.add(2.0, 0.0, 0.3, 1.0, (90, 90, 90), "pole")
    w.cylinders.add(4.0, 0.0, 0.3, 1.0, (90, 90, 90), "canopy", z0=3.0)  # above the robot
    assert len(w.blocking_cylinders()) == 1
    assert not w.collides(0.0, 0.0, 0.0, 0.6, 0.4, 0.0)
    w.cylinders.add(0.0, 0.0, 0.3, 1.0, (90, 90, 90), "pole")  # right where the robot stands
    assert len(w.blocking_cylinders()) == 2
    assert w.collides(0.0, 0.0, 0.0, 0.6, 0.4, 0.0)
    w.cylinders.data[2, 3] = 5.0  # edited by hand, lifted off the ground: invalidate() says so
    w.invalidate()
    assert len(w.blocking_cylinders()) == 1 and not w.collides(0.0, 0.0, 0.0, 0.6, 0.4, 0.0)


def test_pedestrian_walks_follow_added_ones():
    w = empty_world((20.0, 20.0), 0.05, M.PAVED)
    w.pedestrians.add((0.0, 0.0), (4.0, 0.0), 1.0, 0.0, (200, 100, 100))
    first = w.pedestrians.positions(1.0)
    w.pedestrians.add((0.0, 1.0), (0.0, 9.0), 2.0, 0.5, (100, 200, 100))
    both = w.pedestrians.positions(1.0)
    assert both.shape == (2, 2) and np.array_equal(both[0], first[0])
    np.testing.assert_allclose(both[1], (0.0, 4.0))  # 1.5 s at 2 m/s: 3 m along the 8 m walk from a


def test_point_material_query_matches_the_array_query():
    w = empty_world((20.0, 20.0), 0.05, M.GRASS)
    paint_rect(w, -1.0, -1.0, 1.0, 1.0, M.PAVED)
    rng = np.random.default_rng(3)
    xs = np.concatenate([rng.uniform(-15, 15, 500), [-10.0, 9.999, 10.0, 0.05, -0.05, 1e9, -1e9]])
    ys = np.concatenate([rng.uniform(-15, 15, 500), [-10.0, 9.999, 10.0, -0.05, 0.05, -1e9, 1e9]])
    for x, y in zip(xs.tolist(), ys.tolist(), strict=True):
        assert w.material_at(x, y) == w.material_at(np.array(x), np.array(y))
    assert w.material_at(0.0, 0.0) == M.PAVED and w.material_at(5.0, 5.0) == M.GRASS
