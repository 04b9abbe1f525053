"""Random, realistic junctions for measuring path-selection accuracy, and the seeded evaluation set.

The draws happen in one fixed order (layout, goal, obstacles, camera, then the render's noise) from a
single generator, so a (seed, index) pair always gives the same scene; the helpers below keep that
order, and a change to it changes every evaluation set.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from genie.geometry.grid import GridSpec
from genie.planning.scenes.junctions import _junction
from genie.planning.scenes.polylines import (
    ARM_BEARING_CHORD_M,
    _angle_gap,
    _arm_centreline,
    _chord_bearing,
    _point_at_arclength,
    _polyline_distance,
    _unit,
)
from genie.planning.scenes.render import _Obstacle
from genie.planning.scenes.scene import SyntheticScene

_MAX_ARM_DEG = 80.0
_MIN_SEP_DEG = 30.0
_GOAL_MARGIN_DEG = 10.0
_MAX_JITTER_DEG = 20.0


def _sample_bearings(rng: np.random.Generator, n: int) -> list[float]:
    """n bearings in ±80°, pairwise ≥ 30° apart, sorted left to right (by rejection: cheap at n ≤ 4)."""
    for _ in range(10_000):
        b = np.sort(rng.uniform(-_MAX_ARM_DEG, _MAX_ARM_DEG, size=n))
        if np.all(np.diff(b) >= _MIN_SEP_DEG):
            return [math.radians(v) for v in b]
    # Fallback (never needed for n ≤ 4): evenly spread.
    return [math.radians(v) for v in np.linspace(-_MAX_ARM_DEG, _MAX_ARM_DEG, n)]


def _goal_margin_ok(goal_xy: np.ndarray, origins: Sequence[np.ndarray], bearings: Sequence[float], arm: int) -> bool:
    """The goal direction is nearer the correct arm than any other by ≥ the margin, seen from each origin."""
    for o in origins:
        v = goal_xy - o
        g = math.atan2(v[0], v[1])
        gaps = [_angle_gap(g, b) for b in bearings]
        own = gaps[arm]
        others = [gp for i, gp in enumerate(gaps) if i != arm]
        if min(others) - own < math.radians(_GOAL_MARGIN_DEG):
            return False
    return True


def _arms_stay_apart(split: np.ndarray, polys: Sequence[np.ndarray], min_gap_rad: float) -> bool:
    """Neighbouring arms keep their left-to-right order, seen from the split, all along their length."""
    s_values = np.arange(0.5, 8.0, 0.5)
    angles = []
    for p in polys:
        pts = np.array([_point_at_arclength(p, s) for s in s_values]) - split
        angles.append(np.arctan2(pts[:, 0], pts[:, 1]))
    return all(np.all(angles[i + 1] - angles[i] >= min_gap_rad) for i in range(len(polys) - 1))


@dataclass(frozen=True)
class _Layout:
    """The drawn shape of a random junction: the trunk up to the split and the arms leaving it."""

    split_m: float
    split: np.ndarray  # split point (x_right_m, y_forward_m)
    trunk_width: float
    trunk_bearing: float
    targets: list[float]  # requested chord bearing of each arm, left to right
    widths: list[float]
    curvatures: list[float]
    polys: list[np.ndarray]  # arm centrelines from the split
    bearings: list[float]  # chord bearing of each drawn arm

    @property
    def n_arms(self) -> int:
        return len(self.targets)


def _draw_layout(rng: np.random.Generator, width_range_m: tuple[float, float]) -> _Layout:
    """Split distance, arm count, bearings, widths, trunk and arm curvature."""
    # Split distance: half the scenes 1–2.5 m ahead, where heading-merge at point 30 fails.
    split_m = float(rng.uniform(1.0, 2.5) if rng.random() < 0.5 else rng.uniform(2.5, 5.0))
    n_arms = int(rng.choice([2, 3, 4], p=[0.45, 0.35, 0.2]))
    targets = _sample_bearings(rng, n_arms)
    lo, hi = width_range_m
    if not 0 < lo <= hi:
        raise ValueError(f"width_range_m must be 0 < low <= high, got {width_range_m}")
    widths = [float(w) for w in lo + (hi - lo) * rng.random(n_arms)]
    trunk_width = float(max(lo, 0.9) + (max(hi, 0.9) - max(lo, 0.9)) * rng.random())
    trunk_bearing = math.radians(float(rng.uniform(-8.0, 8.0)))
    split = split_m * _unit(trunk_bearing)

    # Curved arms sometimes: the tangent turns up to ±25° over the first 3 m (chord bearing kept).
    curvatures = [
        float(rng.uniform(-1.0, 1.0) * math.radians(25.0) / ARM_BEARING_CHORD_M) if rng.random() < 0.35 else 0.0
        for _ in range(n_arms)
    ]
    polys = [
        _arm_centreline(split, b - 0.5 * k * ARM_BEARING_CHORD_M, k, ARM_BEARING_CHORD_M)
        for b, k in zip(targets, curvatures, strict=True)
    ]
    if not _arms_stay_apart(split, polys, math.radians(15.0)):
        curvatures = [0.0] * n_arms
        polys = [_arm_centreline(split, b, 0.0, ARM_BEARING_CHORD_M) for b in targets]
    bearings = [_chord_bearing(p) for p in polys]
    return _Layout(split_m, split, trunk_width, trunk_bearing, targets, widths, curvatures, polys, bearings)


def _draw_goal(rng: np.random.Generator, layout: _Layout) -> tuple[int, float, float]:
    """(goal arm 1..n, goal distance, bearing jitter): the goal stays clearly nearest its own arm."""
    goal_arm = int(rng.integers(1, layout.n_arms + 1))
    goal_distance = float(rng.uniform(15.0, 80.0))
    jitter = 0.0
    for _ in range(200):
        cand = math.radians(float(rng.uniform(-_MAX_JITTER_DEG, _MAX_JITTER_DEG)))
        goal = layout.split + goal_distance * _unit(layout.bearings[goal_arm - 1] + cand)
        if _goal_margin_ok(goal, [np.zeros(2), layout.split], layout.bearings, goal_arm - 1):
            jitter = cand
            break
    return goal_arm, goal_distance, jitter


def _draw_obstacles(rng: np.random.Generator, layout: _Layout, goal_arm: int) -> list[_Obstacle]:
    """Small obstacles anywhere on the road except the clear lane of the route to the goal."""
    polys, widths = layout.polys, layout.widths
    route = [np.array([[0.0, -1.0], [0.0, 0.0], layout.split]), polys[goal_arm - 1]]
    route_widths = [layout.trunk_width, widths[goal_arm - 1]]
    obstacles: list[_Obstacle] = []
    n_obs = int(rng.integers(0, 4))
    for _ in range(60):
        if len(obstacles) >= n_obs:
            break
        arm = int(rng.integers(0, layout.n_arms))
        if arm == goal_arm - 1:
            continue
        s = float(rng.uniform(0.8, 4.5))
        p = _point_at_arclength(polys[arm], s)
        # Lateral offset up to a third of the arm width, so the wrong arm stays passable.
        tangent = _point_at_arclength(polys[arm], s + 0.05) - p
        normal = np.array([tangent[1], -tangent[0]]) / max(1e-9, float(np.hypot(*tangent)))
        p = p + normal * rng.uniform(-1.0, 1.0) * widths[arm] / 3.0
        size = float(rng.uniform(0.2, 0.45))
        clear = all(
            _polyline_distance(np.array([p[0]]), np.array([p[1]]), poly)[0] > 0.5 * size + max(0.35, 0.3 * w)
            for poly, w in zip(route, route_widths, strict=True)
        )
        if clear:
            obstacles.append(_Obstacle((float(p[0]), float(p[1])), size, square=bool(rng.random() < 0.5)))
    return obstacles


def _draw_camera(rng: np.random.Generator) -> tuple[float, float, float | None]:
    """(field of view in degrees, blind strip in metres, range limit in metres or None)."""
    fov = float(rng.uniform(110.0, 130.0))
    blind = float(rng.uniform(0.3, 0.5))
    max_range = float(rng.uniform(6.0, 8.0)) if rng.random() < 0.3 else None
    return fov, blind, max_range


def random_junction(
    rng: np.random.Generator,
    grid: GridSpec = GridSpec(),  # noqa: B008
    *,
    name: str = "random_junction",
    width_range_m: tuple[float, float] = (0.7, 1.6),
    unobserved: bool = True,
) -> SyntheticScene:
    """One varied, realistic junction (see :func:`evaluation_set` for the distributions).

    ``width_range_m`` and ``unobserved`` exist for sensitivity studies (wider roads, a fully observed
    map); the random draws are the same either way, so the scenes differ only in that respect.
    """
    layout = _draw_layout(rng, width_range_m)
    goal_arm, goal_distance, jitter = _draw_goal(rng, layout)
    obstacles = _draw_obstacles(rng, layout, goal_arm)
    fov, blind, max_range = _draw_camera(rng)
    return _junction(
        grid,
        name=name,
        split_m=layout.split_m,
        arm_bearings_rad=layout.targets,
        arm_widths_m=layout.widths,
        trunk_width_m=layout.trunk_width,
        goal_arm=goal_arm,
        goal_distance_m=goal_distance,
        goal_jitter_rad=jitter,
        trunk_bearing_rad=layout.trunk_bearing,
        curvatures=layout.curvatures,
        obstacles=obstacles,
        rng=rng,
        fov_deg=fov if unobserved else None,
        blind_m=blind if unobserved else 0.0,
        max_range_m=max_range if unobserved else None,
        info={"n_arms": layout.n_arms},
    )


def evaluation_set(
    n: int,
    seed: int = 0,
    grid: GridSpec = GridSpec(),  # noqa: B008
    *,
    width_range_m: tuple[float, float] = (0.7, 1.6),
    unobserved: bool = True,
) -> list[SyntheticScene]:
    """``n`` varied junction scenes, reproducible for a seed.

    Scene i depends only on (seed, i), so a longer set extends a shorter one. Distributions: split 1–2.5 m
    ahead in half the scenes and 2.5–5 m in the rest; 2/3/4 arms with probability .45/.35/.2, bearings in
    ±80° at least 30° apart; arm widths 0.7–1.6 m, trunk 0.9–1.6 m; a third of the arms curved; 0–3
    obstacles off the route to the goal; camera FOV 110–130°, blind strip 0.3–0.5 m, sometimes a
    6–8 m range limit; goal 15–80 m away within ±20° of the correct arm and ≥ 10° nearer it than any other.
    ``width_range_m`` / ``unobserved`` as in :func:`random_junction`.
    """
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    scenes = []
    for i in range(n):
        rng = np.random.default_rng([seed, i])
        scene = random_junction(
            rng, grid, name=f"junction-s{seed}-{i:03d}", width_range_m=width_range_m, unobserved=unobserved
        )
        scenes.append(scene)
    return scenes
