"""Plane geometry the scenes are drawn from: bearings, centreline polylines, distances to them.

Metric coordinates are ``(x_right_m, y_forward_m)`` and a bearing is ``atan2(x_right, y_forward)``,
as in :mod:`genie.geometry.grid`.
"""

from __future__ import annotations

import math

import numpy as np

from genie.geometry.grid import GridSpec

#: Arm bearings are measured on the chord over this arc length from the split point, so curved arms
#: get the direction they head in over the planner's horizon rather than their tangent at the split.
ARM_BEARING_CHORD_M = 3.0
#: Every arm and corridor centreline is drawn this far so that it always leaves the 8 m grid.
_LONG_M = 14.0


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
