"""Hand-placed junctions (Y, T, n-way): a trunk to a split point, then labelled arms, one toward the goal.

:func:`_junction` is the one builder behind all of them and behind the random evaluation junctions, so
arm labels, bearings and the goal placement follow the same rules everywhere.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from genie.geometry.grid import GridSpec
from genie.planning.scenes.polylines import ARM_BEARING_CHORD_M, _arm_centreline, _chord_bearing
from genie.planning.scenes.render import _goal, _Obstacle, _render, _Strip, _trunk
from genie.planning.scenes.scene import SyntheticScene


def _junction(
    grid: GridSpec,
    *,
    name: str,
    split_m: float,
    arm_bearings_rad: Sequence[float],
    arm_widths_m: Sequence[float],
    trunk_width_m: float,
    goal_arm: int,
    goal_distance_m: float,
    goal_jitter_rad: float = 0.0,
    trunk_bearing_rad: float = 0.0,
    curvatures: Sequence[float] | None = None,
    obstacles: Sequence[_Obstacle] = (),
    rng: np.random.Generator | None = None,
    fov_deg: float | None = 120.0,
    blind_m: float = 0.4,
    max_range_m: float | None = None,
    info: dict[str, Any] | None = None,
) -> SyntheticScene:
    n = len(arm_bearings_rad)
    if n < 2:
        raise ValueError(f"a junction needs at least 2 arms, got {n}")
    if not 1 <= goal_arm <= n:
        raise ValueError(f"goal_arm must be in 1..{n}, got {goal_arm}")
    if len(arm_widths_m) != n:
        raise ValueError("arm_widths_m must have one width per arm")
    if split_m <= 0:
        raise ValueError(f"split_m must be positive, got {split_m}")
    curvatures = [0.0] * n if curvatures is None else list(curvatures)
    trunk, split = _trunk(split_m, trunk_width_m, trunk_bearing_rad)
    strips = [trunk]
    bearings = []
    for i, (b, w, k) in enumerate(zip(arm_bearings_rad, arm_widths_m, curvatures, strict=True)):
        # Aim the arc so that its chord over ARM_BEARING_CHORD_M has the requested bearing.
        poly = _arm_centreline(split, b - 0.5 * k * ARM_BEARING_CHORD_M, k, ARM_BEARING_CHORD_M)
        strips.append(_Strip(poly, w, i + 1))
        bearings.append(_chord_bearing(poly))
    trav, labels, _ = _render(grid, strips, obstacles, rng, fov_deg, blind_m, max_range_m)
    goal_bearing = bearings[goal_arm - 1] + goal_jitter_rad
    meta = {
        "split_m": split_m,
        "split_xy_m": (float(split[0]), float(split[1])),
        "arm_widths_m": [float(w) for w in arm_widths_m],
        "trunk_width_m": trunk_width_m,
        "curvatures": [float(k) for k in curvatures],
        "goal_distance_m": goal_distance_m,
        "goal_jitter_rad": goal_jitter_rad,
        "fov_deg": fov_deg,
        "blind_m": blind_m,
        "max_range_m": max_range_m,
        "n_obstacles": len(obstacles),
    }
    meta.update(info or {})
    return SyntheticScene(
        name=name,
        traversability=trav,
        resolution_m=grid.resolution_m,
        goal_xy_m=_goal(split, goal_bearing, goal_distance_m),
        kind="junction",
        arm_labels=labels,
        correct_arm=goal_arm,
        arm_bearings_rad=bearings,
        split_m=split_m,
        info=meta,
    )


def y_junction(
    grid: GridSpec = GridSpec(),  # noqa: B008
    *,
    split_m: float = 3.0,
    arm_bearings_rad: Sequence[float] = (-0.5, 0.5),
    arm_width_m: float = 1.0,
    trunk_width_m: float | None = None,
    goal_arm: int = 1,
    goal_distance_m: float = 30.0,
    rng: np.random.Generator | None = None,
    fov_deg: float | None = 120.0,
    blind_m: float = 0.4,
    name: str = "y_junction",
) -> SyntheticScene:
    """Trunk straight ahead to ``split_m``, then one arm per bearing (arm ids 1.. in the given order)."""
    return _junction(
        grid,
        name=name,
        split_m=split_m,
        arm_bearings_rad=arm_bearings_rad,
        arm_widths_m=[arm_width_m] * len(arm_bearings_rad),
        trunk_width_m=arm_width_m if trunk_width_m is None else trunk_width_m,
        goal_arm=goal_arm,
        goal_distance_m=goal_distance_m,
        rng=rng,
        fov_deg=fov_deg,
        blind_m=blind_m,
    )


def t_junction(
    grid: GridSpec = GridSpec(),  # noqa: B008
    *,
    split_m: float = 3.0,
    arm_width_m: float = 1.0,
    trunk_width_m: float | None = None,
    goal_arm: int = 1,
    goal_distance_m: float = 30.0,
    rng: np.random.Generator | None = None,
    fov_deg: float | None = 120.0,
    blind_m: float = 0.4,
    name: str = "t_junction",
) -> SyntheticScene:
    """The trunk ends at ``split_m`` in a crossing road: arm 1 goes left (−90°), arm 2 right (+90°)."""
    return y_junction(
        grid,
        split_m=split_m,
        arm_bearings_rad=(-math.pi / 2, math.pi / 2),
        arm_width_m=arm_width_m,
        trunk_width_m=trunk_width_m,
        goal_arm=goal_arm,
        goal_distance_m=goal_distance_m,
        rng=rng,
        fov_deg=fov_deg,
        blind_m=blind_m,
        name=name,
    )


def multi_way(
    grid: GridSpec = GridSpec(),  # noqa: B008
    *,
    n_arms: int = 3,
    split_m: float = 3.0,
    arm_bearings_rad: Sequence[float] | None = None,
    arm_width_m: float = 1.0,
    trunk_width_m: float | None = None,
    goal_arm: int = 1,
    goal_distance_m: float = 30.0,
    rng: np.random.Generator | None = None,
    fov_deg: float | None = 120.0,
    blind_m: float = 0.4,
    name: str = "multi_way",
) -> SyntheticScene:
    """An n-way junction; bearings default to evenly spread over ±70°, left to right."""
    if arm_bearings_rad is None:
        if n_arms < 2:
            raise ValueError(f"n_arms must be >= 2, got {n_arms}")
        arm_bearings_rad = list(np.linspace(-math.radians(70), math.radians(70), n_arms))
    return y_junction(
        grid,
        split_m=split_m,
        arm_bearings_rad=arm_bearings_rad,
        arm_width_m=arm_width_m,
        trunk_width_m=trunk_width_m,
        goal_arm=goal_arm,
        goal_distance_m=goal_distance_m,
        rng=rng,
        fov_deg=fov_deg,
        blind_m=blind_m,
        name=name,
    )
