"""Named families of planner scenes, each drawn from seeds of a split (dev for tuning, test for the report).

A family is one kind of map a robot meets: junctions with narrow or wide arms, T-junctions, near and far
dead ends, the speckle and holes of a real segmentation, a small observed patch with the rest unknown, a
coarser or a non-square grid. Scene i of a family depends only on (family, split, i), so a figure on the
dev seeds can be tuned against while the test seeds stay unseen until the report.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from genie.geometry.grid import GridSpec
from genie.planning.scenes.corridors import corridor, dead_end, obstacle_ahead
from genie.planning.scenes.junctions import t_junction
from genie.planning.scenes.random_junctions import random_junction
from genie.planning.scenes.scene import SyntheticScene

#: the first seed of each split; a family's seeds are (SPLIT_SEEDS[split], family index, scene index)
SPLIT_SEEDS = {"dev": 0, "test": 1_000_003}
AUTHORS_GRID = GridSpec()  # 240 × 240 at 3.3 cm, the authors' planning window
NAVIGATOR_GRID = GridSpec(120, 120, 8.0 / 120)  # the navigator's (8 m at 6.7 cm)


def _junction(
    width: tuple[float, float], grid: GridSpec = AUTHORS_GRID
) -> Callable[[np.random.Generator], SyntheticScene]:
    return lambda rng: random_junction(rng, grid, width_range_m=width)


def _t(rng: np.random.Generator) -> SyntheticScene:
    return t_junction(
        AUTHORS_GRID,
        split_m=float(rng.uniform(1.5, 4.5)),
        arm_width_m=float(rng.uniform(0.8, 1.6)),
        goal_arm=int(rng.integers(1, 3)),
        goal_distance_m=float(rng.uniform(15, 60)),
        rng=rng,
    )


def _dead_end(lo: float, hi: float) -> Callable[[np.random.Generator], SyntheticScene]:
    def make(rng: np.random.Generator) -> SyntheticScene:
        return dead_end(
            AUTHORS_GRID, length_m=float(rng.uniform(lo, hi)), width_m=float(rng.uniform(0.9, 1.6)), rng=rng
        )

    return make


def _corridor(rng: np.random.Generator) -> SyntheticScene:
    return corridor(
        AUTHORS_GRID, width_m=float(rng.uniform(0.8, 2.0)), bearing_rad=float(rng.uniform(-0.5, 0.5)), rng=rng
    )


def _obstacle(rng: np.random.Generator) -> SyntheticScene:
    return obstacle_ahead(AUTHORS_GRID, obstacle_m=float(rng.uniform(1.5, 4.0)), rng=rng)


def speckle(scene: SyntheticScene, rng: np.random.Generator) -> SyntheticScene:
    """What a real segmentation adds: isolated wrong pixels both ways, blotchy holes, ragged edges."""
    t = scene.traversability.copy()
    obs = np.isfinite(t)
    flip = rng.random(t.shape) < rng.uniform(0.02, 0.06)
    t[flip & obs] = np.where(t[flip & obs] > 0.5, rng.uniform(0.0, 0.3, int((flip & obs).sum())), 0.9)
    # holes: a few discs of unknown where the model said nothing (glare, motion blur)
    rows, cols = t.shape
    rr, cc = np.mgrid[0:rows, 0:cols]
    for _ in range(int(rng.integers(2, 7))):
        r0, c0 = rng.uniform(0, rows), rng.uniform(0, cols)
        rad = rng.uniform(0.04, 0.10) * rows
        t[(rr - r0) ** 2 + (cc - c0) ** 2 < rad**2] = np.nan
    return replace(scene, traversability=t.astype(np.float32), info={**scene.info, "speckle": True})


def half_observed(scene: SyntheticScene, rng: np.random.Generator) -> SyntheticScene:
    """Only a patch near the robot observed (1.5–3.5 m), the rest unknown: a robot's first look."""
    g = scene.grid
    r, c = np.mgrid[0 : g.rows, 0 : g.cols]
    x, y = g.cell_to_xy(r, c)
    reach = float(rng.uniform(1.5, 3.5))
    t = scene.traversability.copy()
    t[np.hypot(x, y) > reach] = np.nan
    return replace(scene, traversability=t, info={**scene.info, "observed_reach_m": reach})


def _with(
    make: Callable[[np.random.Generator], SyntheticScene],
    post: Callable[[SyntheticScene, np.random.Generator], SyntheticScene],
) -> Callable[[np.random.Generator], SyntheticScene]:
    return lambda rng: post(make(rng), rng)


FAMILIES: dict[str, Callable[[np.random.Generator], SyntheticScene]] = {
    "junctions": _junction((0.7, 1.6)),
    "narrow_arms": _junction((0.7, 1.0)),
    "wide_arms": _junction((1.2, 2.5)),
    "t_junctions": _t,
    "corridors": _corridor,
    "obstacles": _obstacle,
    "dead_ends_near": _dead_end(1.0, 4.0),
    "dead_ends_far": _dead_end(4.5, 7.0),
    "speckle": _with(_junction((0.7, 1.6)), speckle),
    "half_observed": _with(_junction((0.9, 1.6)), half_observed),
    "coarse_grid": _junction((0.7, 1.6), NAVIGATOR_GRID),
    "non_square": _junction((0.7, 1.6), GridSpec(180, 240, 6.0 / 180)),
}


def family_scenes(family: str, n: int, split: str = "dev") -> list[SyntheticScene]:
    """``n`` scenes of one family from the split's seeds (``dev`` or ``test``)."""
    if family not in FAMILIES:
        raise KeyError(f"unknown scene family {family!r}; families: {', '.join(FAMILIES)}")
    if split not in SPLIT_SEEDS:
        raise ValueError(f"split must be one of {sorted(SPLIT_SEEDS)}, got {split!r}")
    index = list(FAMILIES).index(family)
    out = []
    for i in range(n):
        rng = np.random.default_rng([SPLIT_SEEDS[split], index, i])
        scene = FAMILIES[family](rng)
        out.append(replace(scene, name=f"{family}-{split}-{i:03d}", info={**scene.info, "family": family}))
    return out
