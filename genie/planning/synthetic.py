"""Synthetic BEV scenes with ground truth, for testing planners and measuring path-selection accuracy.

A real BEV map has no label saying which branch of a junction leads to the GPS goal, so planner accuracy
("did it pick the arm toward the goal?") cannot be measured on logged data alone. These scenes are drawn
from explicit geometry — a trunk from the robot to a split point and arms leaving it — so every drivable
cell knows which arm it belongs to, and the goal is placed far away near the correct arm's bearing.

Conventions follow :mod:`genie.geometry.grid`: row 0 is the far edge, the robot sits at the centre of cell
``(rows - 1, cols // 2)``, metric coordinates are ``(x_right_m, y_forward_m)`` and a bearing is
``atan2(x_right, y_forward)`` (0 = straight ahead, positive = to the right).

Without an ``rng`` the generators draw clean maps (drivable 0.9, background 0.05, crisp edges) for unit
tests; with one they add what a real segmentation + BEV projection looks like: drivable 0.7–1.0 and
non-drivable 0–0.2 with smooth spatial noise, soft edges, and NaN outside the camera's field of view
and in the blind strip just in front of the robot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from genie.geometry.grid import GridSpec

KINDS = ("corridor", "junction", "obstacle", "dead_end")

#: Label of cells that are not drivable (walls, grass, obstacles).
NOT_DRIVABLE = -1
#: Label of the shared part of the road before the split.
TRUNK = 0

#: Arm bearings are measured on the chord over this arc length from the split point, so curved arms
#: get the direction they head in over the planner's horizon rather than their tangent at the split.
ARM_BEARING_CHORD_M = 3.0
#: Every arm and corridor centreline is drawn this far so that it always leaves the 8 m grid.
_LONG_M = 14.0


# ----------------------------------------------------------------------------------------------
# the scene
# ----------------------------------------------------------------------------------------------


@dataclass
class SyntheticScene:
    """A BEV traversability raster with its geometric ground truth."""

    name: str
    traversability: np.ndarray  # (rows, cols) float32 in [0, 1], NaN where unobserved
    resolution_m: float
    goal_xy_m: tuple[float, float]  # (x_right_m, y_forward_m), usually far outside the grid
    kind: str  # one of KINDS
    arm_labels: np.ndarray  # (rows, cols) int16: -1 not drivable, 0 trunk, 1..n arm id
    correct_arm: int | None  # arm toward the goal; None where any drivable route is fine
    arm_bearings_rad: list[float]  # bearing of arm 1..n (index 0 is arm 1)
    split_m: float | None = None  # distance from the robot to the split point along the trunk
    info: dict[str, Any] = field(default_factory=dict)  # generator parameters, for reports and plots

    @property
    def grid(self) -> GridSpec:
        return GridSpec.for_shape(self.traversability.shape, self.resolution_m)

    @property
    def n_arms(self) -> int:
        return len(self.arm_bearings_rad)

    @property
    def goal_bearing_rad(self) -> float:
        return math.atan2(self.goal_xy_m[0], self.goal_xy_m[1])

    @property
    def observed(self) -> np.ndarray:
        return np.isfinite(self.traversability)

    def labels_along(self, path_xy_m: np.ndarray) -> np.ndarray:
        """Ground-truth labels under a path, densified to half a cell so sparse paths are judged fairly.

        Points outside the grid are dropped: nothing is known about them.
        """
        pts = _densify(np.asarray(path_xy_m, dtype=np.float64).reshape(-1, 2), 0.5 * self.resolution_m)
        if len(pts) == 0:
            return np.zeros(0, dtype=np.int16)
        grid = self.grid
        r, c = grid.xy_to_cell(pts[:, 0], pts[:, 1])
        r = np.rint(r).astype(np.int64)
        c = np.rint(c).astype(np.int64)
        inside = (r >= 0) & (r < grid.rows) & (c >= 0) & (c < grid.cols)
        return self.arm_labels[r[inside], c[inside]]

    def path_takes_arm(self, path_xy_m: np.ndarray | None) -> int | None:
        """Which arm a planner path ends up in.

        Trunk points are ignored; among the rest the majority label wins. A path that never leaves the
        trunk, or whose points past the trunk are mostly off-road (ties count as off-road), takes no arm.
        """
        if path_xy_m is None or len(path_xy_m) == 0:
            return None
        labels = self.labels_along(path_xy_m)
        labels = labels[labels != TRUNK]
        if len(labels) == 0:
            return None
        counts = np.bincount(labels.astype(np.int64) + 1)  # index 0 is NOT_DRIVABLE
        winner = int(np.argmax(counts)) - 1
        return None if winner == NOT_DRIVABLE else winner

    def on_road_fraction(self, path_xy_m: np.ndarray | None) -> float:
        """Fraction of a path's in-grid length on drivable ground (0 when nothing is in the grid)."""
        if path_xy_m is None or len(path_xy_m) == 0:
            return 0.0
        labels = self.labels_along(path_xy_m)
        return float(np.mean(labels != NOT_DRIVABLE)) if len(labels) else 0.0

    def path_is_correct(self, path_xy_m: np.ndarray | None, min_on_road: float = 0.95) -> bool:
        """Ground-truth verdict on a planner's output.

        Junctions: the path takes the correct arm. Corridors, obstacles, dead ends: the path stays on
        drivable ground (``min_on_road`` of its in-grid length, which a path through a 0.8 m obstacle
        fails). A dead end has no way through, so "no path" is also correct there — and only there.
        """
        empty = path_xy_m is None or len(path_xy_m) == 0
        if self.correct_arm is not None:
            return not empty and self.path_takes_arm(path_xy_m) == self.correct_arm
        if empty:
            return self.kind == "dead_end"
        return self.on_road_fraction(path_xy_m) >= min_on_road


# ----------------------------------------------------------------------------------------------
# geometry helpers
# ----------------------------------------------------------------------------------------------


def _unit(bearing_rad: float) -> np.ndarray:
    return np.array([math.sin(bearing_rad), math.cos(bearing_rad)])


def _densify(pts: np.ndarray, step: float) -> np.ndarray:
    if len(pts) < 2:
        return pts
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(1, math.ceil(float(np.hypot(*(b - a))) / step))
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + t * (b - a))
    return np.concatenate(out)


def _cell_xy(grid: GridSpec) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = np.mgrid[0 : grid.rows, 0 : grid.cols]
    x, y = grid.cell_to_xy(rows, cols)
    return x.astype(np.float64), y.astype(np.float64)


def _polyline_distance(x: np.ndarray, y: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Euclidean distance from every (x, y) to a polyline (capsule-shaped ends)."""
    best = np.full(x.shape, np.inf)
    for a, b in zip(poly[:-1], poly[1:], strict=True):
        d = b - a
        den = float(d @ d)
        # A zero-length segment is a point: project everything onto its start.
        t = np.clip(((x - a[0]) * d[0] + (y - a[1]) * d[1]) / max(den, 1e-300), 0.0, 1.0)
        np.minimum(best, np.hypot(x - (a[0] + t * d[0]), y - (a[1] + t * d[1])), out=best)
    return best


def _arm_centreline(
    start: np.ndarray, bearing0: float, curvature: float, arc_m: float, length_m: float = _LONG_M
) -> np.ndarray:
    """An arc of constant curvature (rad/m, + turns right) for ``arc_m`` then straight to ``length_m``."""
    pts = [start.astype(np.float64)]
    heading = bearing0
    ds = 0.1
    s = 0.0
    if curvature != 0.0:
        while s < arc_m - 1e-9:
            step = min(ds, arc_m - s)
            mid = heading + 0.5 * curvature * step
            pts.append(pts[-1] + step * _unit(mid))
            heading += curvature * step
            s += step
    pts.append(pts[-1] + (length_m - s) * _unit(heading))
    return np.array(pts)


def _point_at_arclength(poly: np.ndarray, s: float) -> np.ndarray:
    seg = np.hypot(*np.diff(poly, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    i = int(np.clip(np.searchsorted(cum, s) - 1, 0, len(seg) - 1))
    t = (s - cum[i]) / seg[i] if seg[i] > 0 else 0.0
    return poly[i] + t * (poly[i + 1] - poly[i])


def _chord_bearing(poly: np.ndarray, s: float = ARM_BEARING_CHORD_M) -> float:
    p = _point_at_arclength(poly, s) - poly[0]
    return math.atan2(p[0], p[1])


def _angle_gap(a: float, b: float) -> float:
    return abs(math.atan2(math.sin(a - b), math.cos(a - b)))


# ----------------------------------------------------------------------------------------------
# rendering
# ----------------------------------------------------------------------------------------------


@dataclass
class _Strip:
    centreline: np.ndarray  # (M, 2) metres
    width_m: float
    label: int
    # Optional flat end: cells whose projection on ``end_dir`` from ``end_origin`` exceeds ``end_at_m``
    # are outside the strip (a wall across a dead end).
    end_origin: np.ndarray | None = None
    end_dir: np.ndarray | None = None
    end_at_m: float = math.inf


@dataclass
class _Obstacle:
    centre_xy_m: tuple[float, float]
    size_m: float  # diameter (disc) or side length (square)
    square: bool = False
    bearing_rad: float = 0.0


def _strip_signed_distance(x: np.ndarray, y: np.ndarray, strip: _Strip) -> tuple[np.ndarray, np.ndarray]:
    """(distance to centreline, signed distance to the strip's edge: negative inside)."""
    d = _polyline_distance(x, y, strip.centreline)
    sd = d - 0.5 * strip.width_m
    if strip.end_origin is not None and strip.end_dir is not None:
        along = (x - strip.end_origin[0]) * strip.end_dir[0] + (y - strip.end_origin[1]) * strip.end_dir[1]
        sd = np.maximum(sd, along - strip.end_at_m)
    return d, sd


def _obstacle_signed_distance(x: np.ndarray, y: np.ndarray, ob: _Obstacle) -> np.ndarray:
    dx = x - ob.centre_xy_m[0]
    dy = y - ob.centre_xy_m[1]
    if not ob.square:
        return np.hypot(dx, dy) - 0.5 * ob.size_m
    c, s = math.cos(ob.bearing_rad), math.sin(ob.bearing_rad)
    u = np.abs(dx * c - dy * s) - 0.5 * ob.size_m
    v = np.abs(dx * s + dy * c) - 0.5 * ob.size_m
    outside = np.hypot(np.maximum(u, 0.0), np.maximum(v, 0.0))
    return outside + np.minimum(np.maximum(u, v), 0.0)


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], sigma_cells: float) -> np.ndarray:
    """Zero-mean, unit-std spatially correlated noise (blurred white noise)."""
    n = rng.standard_normal(shape).astype(np.float32)
    n = cv2.GaussianBlur(n, (0, 0), sigmaX=sigma_cells, borderType=cv2.BORDER_REFLECT)
    std = float(n.std())
    return n / std if std > 0 else n


def _render(
    grid: GridSpec,
    strips: Sequence[_Strip],
    obstacles: Sequence[_Obstacle],
    rng: np.random.Generator | None,
    fov_deg: float | None,
    blind_m: float,
    max_range_m: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Draw strips and obstacles → (traversability with NaN, labels, signed distance to drivable)."""
    x, y = _cell_xy(grid)
    dists = []
    sds = []
    for strip in strips:
        d, sd = _strip_signed_distance(x, y, strip)
        dists.append(d)
        sds.append(sd)
    dist = np.stack(dists)
    sd_all = np.stack(sds)
    road_sd = sd_all.min(axis=0)
    if obstacles:
        ob_sd = np.min(np.stack([_obstacle_signed_distance(x, y, ob) for ob in obstacles]), axis=0)
        drive_sd = np.maximum(road_sd, -ob_sd)
    else:
        drive_sd = road_sd
    drivable = drive_sd < 0.0

    # Label = nearest centreline among the strips that contain the cell.
    masked = np.where(sd_all < 0.0, dist, np.inf)
    nearest = np.argmin(masked, axis=0)
    strip_labels = np.array([s.label for s in strips], dtype=np.int16)
    labels = np.where(drivable, strip_labels[nearest], NOT_DRIVABLE).astype(np.int16)

    if rng is None:
        fg = np.full(grid.shape, 0.9, dtype=np.float32)
        bg = np.full(grid.shape, 0.05, dtype=np.float32)
        edge_m = 0.25 * grid.resolution_m
    else:
        fg_level = rng.uniform(0.82, 0.93)
        bg_level = rng.uniform(0.03, 0.1)
        fg = fg_level + rng.uniform(0.02, 0.05) * _smooth_noise(rng, grid.shape, rng.uniform(3.0, 8.0))
        bg = bg_level + rng.uniform(0.02, 0.05) * _smooth_noise(rng, grid.shape, rng.uniform(3.0, 8.0))
        fg = np.clip(fg, 0.7, 1.0)
        bg = np.clip(bg, 0.0, 0.2)
        edge_m = rng.uniform(0.04, 0.1)
    # Soft edge: a smoothstep over ±edge_m around the boundary, exact fg/bg values beyond it.
    u = np.clip(0.5 - drive_sd / (2.0 * edge_m), 0.0, 1.0)
    w = u * u * (3.0 - 2.0 * u)
    trav = (fg * w + bg * (1.0 - w)).astype(np.float32)  # exactly fg / bg where w is 1 / 0

    unobserved = np.zeros(grid.shape, dtype=bool)
    if fov_deg is not None:
        bearing = np.arctan2(x, y)
        unobserved |= np.abs(bearing) > math.radians(fov_deg) / 2.0
    unobserved |= y < blind_m
    if max_range_m is not None:
        unobserved |= np.hypot(x, y) > max_range_m
    trav[unobserved] = np.nan
    return trav, labels, drive_sd


def _goal(origin: np.ndarray, bearing: float, distance_m: float) -> tuple[float, float]:
    g = origin + distance_m * _unit(bearing)
    return (float(g[0]), float(g[1]))


def _trunk(split_m: float, width_m: float, bearing_rad: float = 0.0) -> tuple[_Strip, np.ndarray]:
    """The shared road from behind the robot to the split point."""
    split = split_m * _unit(bearing_rad)
    return _Strip(np.array([[0.0, -1.0], [0.0, 0.0], split]), width_m, TRUNK), split


# ----------------------------------------------------------------------------------------------
# deterministic generators (clean unless an rng is given)
# ----------------------------------------------------------------------------------------------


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


# ----------------------------------------------------------------------------------------------
# random junctions for accuracy evaluation
# ----------------------------------------------------------------------------------------------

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

    goal_arm = int(rng.integers(1, n_arms + 1))
    goal_distance = float(rng.uniform(15.0, 80.0))
    jitter = 0.0
    for _ in range(200):
        cand = math.radians(float(rng.uniform(-_MAX_JITTER_DEG, _MAX_JITTER_DEG)))
        goal = split + goal_distance * _unit(bearings[goal_arm - 1] + cand)
        if _goal_margin_ok(goal, [np.zeros(2), split], bearings, goal_arm - 1):
            jitter = cand
            break

    # Small obstacles anywhere on the road except the clear lane of the route to the goal.
    route = [np.array([[0.0, -1.0], [0.0, 0.0], split]), polys[goal_arm - 1]]
    route_widths = [trunk_width, widths[goal_arm - 1]]
    obstacles: list[_Obstacle] = []
    n_obs = int(rng.integers(0, 4))
    for _ in range(60):
        if len(obstacles) >= n_obs:
            break
        arm = int(rng.integers(0, n_arms))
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

    fov = float(rng.uniform(110.0, 130.0))
    blind = float(rng.uniform(0.3, 0.5))
    max_range = float(rng.uniform(6.0, 8.0)) if rng.random() < 0.3 else None
    return _junction(
        grid,
        name=name,
        split_m=split_m,
        arm_bearings_rad=targets,
        arm_widths_m=widths,
        trunk_width_m=trunk_width,
        goal_arm=goal_arm,
        goal_distance_m=goal_distance,
        goal_jitter_rad=jitter,
        trunk_bearing_rad=trunk_bearing,
        curvatures=curvatures,
        obstacles=obstacles,
        rng=rng,
        fov_deg=fov if unobserved else None,
        blind_m=blind if unobserved else 0.0,
        max_range_m=max_range if unobserved else None,
        info={"n_arms": n_arms},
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


#: Splits nearer than this are where heading-merge at point 30 fuses arms (DESIGN.md, defect 1).
NEAR_SPLIT_M = 2.5


def selection_accuracy(scenes: Sequence[SyntheticScene], planner: Any) -> dict[str, float]:
    """Run any planner with ``plan(traversability, goal_xy_m, resolution_m)`` over scenes and score it.

    Returns counts and rates: ``accuracy`` (share of scenes where :meth:`SyntheticScene.path_is_correct`),
    how the misses split into ``wrong_arm`` / ``off_road`` / ``no_path``, accuracy for splits nearer and
    farther than ``NEAR_SPLIT_M``, and the median of the plans' ``timings_ms["total"]`` where reported.
    """
    n = len(scenes)
    correct = wrong = off_road = no_path = 0
    near = [0, 0]
    far = [0, 0]
    times = []
    for scene in scenes:
        plan = planner.plan(scene.traversability, scene.goal_xy_m, scene.resolution_m)
        path = plan.path_xy_m if plan.status == "ok" else None
        ok = scene.path_is_correct(path)
        correct += ok
        if not ok:
            if path is None or len(path) == 0:
                no_path += 1
            elif scene.path_takes_arm(path) is None:
                off_road += 1
            else:
                wrong += 1
        if scene.split_m is not None:
            bucket = near if scene.split_m <= NEAR_SPLIT_M else far
            bucket[0] += ok
            bucket[1] += 1
        total = getattr(plan, "timings_ms", {}).get("total")
        if total is not None:
            times.append(float(total))
    return {
        "n": n,
        "correct": correct,
        "accuracy": correct / n if n else math.nan,
        "wrong_arm": wrong,
        "off_road": off_road,
        "no_path": no_path,
        "n_near_split": near[1],
        "accuracy_near_split": near[0] / near[1] if near[1] else math.nan,
        "accuracy_far_split": far[0] / far[1] if far[1] else math.nan,
        "median_ms": float(np.median(times)) if times else math.nan,
    }


# ----------------------------------------------------------------------------------------------
# pictures
# ----------------------------------------------------------------------------------------------


def save_montage(
    scenes: Sequence[SyntheticScene],
    path: str | Path,
    paths_xy_m: Sequence[np.ndarray | None] | None = None,
    columns: int = 4,
) -> Path:
    """A PNG of scenes: traversability (grey = unobserved) and arm labels, each with the goal direction.

    Optional planner paths are drawn on both panels, so a wrong pick is visible at a glance.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = len(scenes)
    columns = max(1, min(columns, n))
    rows = math.ceil(n / columns)
    fig, axes = plt.subplots(rows, 2 * columns, figsize=(4.2 * columns, 2.3 * rows), squeeze=False)
    label_cmap = ListedColormap(["#202020", "#9a9a9a", "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd"])
    trav_cmap = plt.get_cmap("viridis").with_extremes(bad="#c8c8c8")
    for ax in axes.ravel():
        ax.axis("off")
    for i, scene in enumerate(scenes):
        g = scene.grid
        half = 0.5 * g.resolution_m
        x0, _ = g.cell_to_xy(0, 0)
        x1, y1 = g.cell_to_xy(0, g.cols - 1)
        extent = (float(x0) - half, float(x1) + half, -half, float(y1) + half)
        ax_t = axes[i // columns, 2 * (i % columns)]
        ax_l = axes[i // columns, 2 * (i % columns) + 1]
        ax_t.imshow(scene.traversability, cmap=trav_cmap, vmin=0, vmax=1, extent=extent, interpolation="nearest")
        ax_l.imshow(
            np.clip(scene.arm_labels, -1, 5) + 1,
            cmap=label_cmap,
            vmin=0,
            vmax=6,
            extent=extent,
            interpolation="nearest",
        )
        gb = scene.goal_bearing_rad
        dist = float(np.hypot(*scene.goal_xy_m))
        for ax in (ax_t, ax_l):
            ax.annotate(
                "",
                xy=(2.5 * math.sin(gb), 2.5 * math.cos(gb)),
                xytext=(0.0, 0.0),
                arrowprops={"arrowstyle": "->", "color": "red", "lw": 2},
            )
            if paths_xy_m is not None and paths_xy_m[i] is not None and len(paths_xy_m[i]) > 0:
                p = np.asarray(paths_xy_m[i])
                ax.plot(p[:, 0], p[:, 1], "-", color="white" if ax is ax_l else "magenta", lw=1.5)
            ax.set_xlim(extent[0], extent[1])
            ax.set_ylim(extent[2], extent[3])
        for arm, b in enumerate(scene.arm_bearings_rad, start=1):
            origin = np.array(scene.info.get("split_xy_m", (0.0, scene.split_m or 0.0)))
            tip = origin + 1.6 * _unit(b)
            weight = "bold" if arm == scene.correct_arm else "normal"
            ax_l.text(tip[0], tip[1], str(arm), color="white", fontsize=8, ha="center", va="center", weight=weight)
        split = f" split {scene.split_m:.1f} m" if scene.split_m is not None else ""
        target = f" goal arm {scene.correct_arm}" if scene.correct_arm is not None else ""
        ax_t.set_title(f"{scene.name}{split}", fontsize=7)
        ax_l.set_title(f"{scene.kind}{target}, {dist:.0f} m", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
