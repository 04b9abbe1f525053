"""Single-road scenes: a straight corridor, a corridor with an obstacle to pass, and a dead end.

None has a "correct arm": the planner is right if it stays on drivable ground, and at a dead end
also if it reports no path.
"""

from __future__ import annotations

import math

import numpy as np

from genie.geometry.grid import GridSpec
from genie.planning.scenes.polylines import _LONG_M, _cell_xy, _unit
from genie.planning.scenes.render import _goal, _Obstacle, _render, _Strip
from genie.planning.scenes.scene import TRUNK, SyntheticScene


def corridor(
    grid: GridSpec = GridSpec(),  # noqa: B008 - frozen dataclass, safe as a default
    *,
    width_m: float = 1.2,
    bearing_rad: float = 0.0,
    goal_distance_m: float = 30.0,
    rng: np.random.Generator | None = None,
    fov_deg: float | None = 120.0,
    blind_m: float = 0.4,
    name: str = "corridor",
) -> SyntheticScene:
    """A straight corridor from the robot along ``bearing_rad``; the goal lies far along it."""
    line = np.array([[0.0, -1.0], [0.0, 0.0], _LONG_M * _unit(bearing_rad)])
    strips = [_Strip(line, width_m, TRUNK)]
    trav, labels, _ = _render(grid, strips, [], rng, fov_deg, blind_m)
    return SyntheticScene(
        name=name,
        traversability=trav,
        resolution_m=grid.resolution_m,
        goal_xy_m=_goal(np.zeros(2), bearing_rad, goal_distance_m),
        kind="corridor",
        arm_labels=labels,
        correct_arm=None,
        arm_bearings_rad=[],
        info={"width_m": width_m, "bearing_rad": bearing_rad, "fov_deg": fov_deg, "blind_m": blind_m},
    )


def obstacle_ahead(
    grid: GridSpec = GridSpec(),  # noqa: B008
    *,
    obstacle_m: float = 2.0,
    size_m: float = 0.8,
    corridor_width_m: float = 2.5,
    goal_distance_m: float = 30.0,
    rng: np.random.Generator | None = None,
    fov_deg: float | None = 120.0,
    blind_m: float = 0.4,
    name: str = "obstacle_ahead",
) -> SyntheticScene:
    """A wide straight corridor with a square obstacle on its centreline ``obstacle_m`` ahead.

    The passes beside the obstacle are labelled arm 1 (left) and arm 2 (right); the rest of the
    corridor is trunk. Either pass is fine (``correct_arm`` is None); crossing the obstacle is not.
    """
    if size_m >= corridor_width_m:
        raise ValueError("size_m must be smaller than corridor_width_m, or there is no way past")
    line = np.array([[0.0, -1.0], [0.0, 0.0], [0.0, _LONG_M]])
    ob = _Obstacle((0.0, obstacle_m), size_m, square=True)
    trav, labels, _ = _render(grid, [_Strip(line, corridor_width_m, TRUNK)], [ob], rng, fov_deg, blind_m)
    x, y = _cell_xy(grid)
    beside = (labels == TRUNK) & (np.abs(y - obstacle_m) <= 0.5 * size_m)
    labels[beside & (x < 0)] = 1
    labels[beside & (x > 0)] = 2
    pass_x = 0.25 * (corridor_width_m + size_m)  # centre of each pass
    return SyntheticScene(
        name=name,
        traversability=trav,
        resolution_m=grid.resolution_m,
        goal_xy_m=(0.0, float(goal_distance_m)),
        kind="obstacle",
        arm_labels=labels,
        correct_arm=None,
        arm_bearings_rad=[math.atan2(-pass_x, obstacle_m), math.atan2(pass_x, obstacle_m)],
        split_m=obstacle_m - 0.5 * size_m,
        info={"obstacle_m": obstacle_m, "size_m": size_m, "corridor_width_m": corridor_width_m},
    )


def dead_end(
    grid: GridSpec = GridSpec(),  # noqa: B008
    *,
    length_m: float = 3.0,
    width_m: float = 1.2,
    goal_distance_m: float = 30.0,
    rng: np.random.Generator | None = None,
    fov_deg: float | None = 120.0,
    blind_m: float = 0.4,
    name: str = "dead_end",
) -> SyntheticScene:
    """A straight corridor closed by a flat wall ``length_m`` ahead; the goal lies behind the wall."""
    line = np.array([[0.0, -1.0], [0.0, 0.0], [0.0, _LONG_M]])
    strip = _Strip(line, width_m, TRUNK, end_origin=np.zeros(2), end_dir=np.array([0.0, 1.0]), end_at_m=length_m)
    trav, labels, _ = _render(grid, [strip], [], rng, fov_deg, blind_m)
    return SyntheticScene(
        name=name,
        traversability=trav,
        resolution_m=grid.resolution_m,
        goal_xy_m=(0.0, float(goal_distance_m)),
        kind="dead_end",
        arm_labels=labels,
        correct_arm=None,
        arm_bearings_rad=[],
        info={"length_m": length_m, "width_m": width_m},
    )
