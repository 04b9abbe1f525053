"""Turning road strips and obstacles into a BEV raster: labels, soft edges, sensor-like noise and NaN.

Every generator draws through :func:`_render`, so clean unit-test maps and noisy evaluation maps differ
only in whether an ``rng`` is passed: with one, the drivable / background levels, their smooth noise and
the edge softness are drawn, and the camera's field of view, blind strip and range limit become NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from genie.geometry.grid import GridSpec
from genie.planning.scenes.polylines import _cell_xy, _polyline_distance, _unit
from genie.planning.scenes.scene import NOT_DRIVABLE, TRUNK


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
