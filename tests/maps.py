"""Small hand-drawn BEV maps with known geometry for planner tests (metres, planner frame)."""

from __future__ import annotations

import math

import numpy as np

from genie.geometry.grid import GridSpec

GRID = GridSpec()
ROAD = 0.95
OFF = 0.05


def blank(grid: GridSpec = GRID, value: float = OFF) -> np.ndarray:
    return np.full(grid.shape, value, np.float32)


def draw(m: np.ndarray, pts_m, width_m: float, value: float = ROAD, grid: GridSpec = GRID) -> np.ndarray:
    """Paint every cell whose centre lies within width_m / 2 of the polyline (exact widths)."""
    pts = np.asarray(pts_m, dtype=np.float64)
    rows, cols = np.mgrid[0 : grid.rows, 0 : grid.cols]
    x, y = grid.cell_to_xy(rows, cols)
    dist = np.full(grid.shape, np.inf)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        d = b - a
        t = np.clip(((x - a[0]) * d[0] + (y - a[1]) * d[1]) / float(d @ d), 0.0, 1.0)
        dist = np.minimum(dist, np.hypot(x - a[0] - t * d[0], y - a[1] - t * d[1]))
    m[dist <= width_m / 2] = value
    return m


def box(m: np.ndarray, x0: float, x1: float, y0: float, y1: float, value: float, grid: GridSpec = GRID):
    r0, c0 = grid.xy_to_cell(x0, y1)
    r1, c1 = grid.xy_to_cell(x1, y0)
    m[int(round(r0)) : int(round(r1)) + 1, int(round(c0)) : int(round(c1)) + 1] = value
    return m


def corridor(width_m: float = 1.2, grid: GridSpec = GRID) -> np.ndarray:
    return draw(blank(grid), [(0, -1.0), (0, 20.0)], width_m, grid=grid)


def y_junction(split_m: float, bearings_deg=(-35.0, 35.0), width_m: float = 1.2) -> np.ndarray:
    m = draw(blank(), [(0, -1.0), (0, split_m)], width_m)
    for b in bearings_deg:
        a = math.radians(b)
        draw(m, [(0, split_m), (15 * math.sin(a), split_m + 15 * math.cos(a))], width_m)
    return m


def far_goal(bearing_deg: float, distance_m: float = 40.0) -> tuple[float, float]:
    a = math.radians(bearing_deg)
    return (distance_m * math.sin(a), distance_m * math.cos(a))
