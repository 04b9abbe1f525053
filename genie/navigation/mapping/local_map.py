"""A coarse ENU map of everything seen during a run: fused traversability, the trail, dead ends, visits.

Why a map: planning every frame afresh walks a robot back into a dead end toward the goal that it has
already failed in (a local minimum). :class:`LocalMap` keeps traversability fused over frames, the trail
driven, and *dead ends*: places where the robot got stuck. The navigator blanks remembered dead ends out
of every BEV before planning, so once a branch has failed the planner picks another one, and the route
planner (:mod:`genie.navigation.mapping.route`) plans over the same map.
"""

from __future__ import annotations

import math

import numpy as np

from genie.geometry.geo import wrap_pi
from genie.geometry.grid import GridSpec
from genie.navigation.localization import Pose


class LocalMap:
    """A coarse ENU map around the mission: fused traversability, the trail, dead ends, visits.

    At night (``fuse(..., ranged=True)``) views weigh by range: a cell seen from 2 m outweighs what the
    fading edge of the lamp's beam said about it, and ``nearest`` keeps the closest range each cell was
    seen from, so the route planner can tell "seen to be blocked" from "looked blocked at the edge of
    the light". By day every view counts fully (the camera sees the whole BEV well), but ``nearest`` is
    kept too: ground seen blocked only from the BEV's far rows is often the far side of a road that a
    crossing leads to (the classical model grows its region from the robot's feet, so the far kerb is
    cut off until the zebra joins it), and a route that treats it as a wall walks the robot along the
    road looking for a way round that is not there.
    """

    #: ranged views weigh 1 up to ``full_weight_m`` and fall linearly to ``far_weight`` at ``far_m``
    full_weight_m: float = 3.0
    far_m: float = 8.0
    far_weight: float = 0.25
    SEEN = 0.2  #: evidence above this counts as seen (one far sample weighs ``far_weight``)

    def __init__(self, size_m: float = 1200.0, resolution_m: float = 0.5, centre_xy: tuple = (0.0, 0.0)) -> None:
        n = int(round(size_m / resolution_m))
        self.n, self.res = n, resolution_m
        self.x0, self.y0 = centre_xy[0] - size_m / 2, centre_xy[1] - size_m / 2
        self.trav_sum = np.zeros((n, n), np.float32)
        self.count = np.zeros((n, n), np.float32)  #: range-weighted evidence (decays as newer views arrive)
        self.nearest = np.full((n, n), np.inf, np.float32)  #: closest range (m) each cell was seen from
        self.dead = np.zeros((n, n), bool)
        self.visits = np.zeros((n, n), np.uint16)
        self.trail: list[tuple[float, float]] = []
        self.dead_ends: list[tuple[float, float, float]] = []
        self.tried: list[tuple[float, float, float]] = []  #: (x, y, world heading) of branches tried

    def cells(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ix, iy, inside) of world points; indices clipped to the map, ``inside`` False where they were."""
        ix = np.floor((np.asarray(x) - self.x0) / self.res).astype(np.int64)
        iy = np.floor((np.asarray(y) - self.y0) / self.res).astype(np.int64)
        ok = (ix >= 0) & (ix < self.n) & (iy >= 0) & (iy < self.n)
        return np.clip(ix, 0, self.n - 1), np.clip(iy, 0, self.n - 1), ok

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """(ix, iy) of a world point, clipped to the map."""
        ix, iy, _ok = self.cells(np.array(x), np.array(y))
        return int(ix), int(iy)

    def visit(self, x: float, y: float) -> None:
        if not self.trail or math.hypot(x - self.trail[-1][0], y - self.trail[-1][1]) > 0.5:
            self.trail.append((x, y))
            ix, iy, ok = self.cells(x, y)
            if ok:
                self.visits[iy, ix] = min(int(self.visits[iy, ix]) + 1, 65535)

    def fuse(self, bev: np.ndarray, grid: GridSpec, pose: Pose, stride: int = 3, ranged: bool = False) -> None:
        """Fold an observed BEV (NaN = unobserved) into the map: a running mean where recent views weigh
        more (old evidence decays by 20 % per frame); ``ranged`` (night): near views weigh more too, a
        far view decays old evidence less, and each cell's closest viewing range is kept."""
        rr, cc = np.mgrid[0 : grid.rows : stride, 0 : grid.cols : stride]
        vals = bev[rr, cc]
        fin = np.isfinite(vals)
        if not fin.any():
            return
        xr, yf = grid.cell_to_xy(rr[fin], cc[fin])
        wx, wy = pose.to_world(xr, yf)
        ix, iy, ok = self.cells(wx, wy)
        ix, iy, v = ix[ok], iy[ok], vals[fin][ok]
        rng = np.hypot(xr, yf)[ok].astype(np.float32)
        np.minimum.at(self.nearest, (iy, ix), rng)
        if not ranged:
            self.trav_sum[iy, ix] *= 0.8  # once per cell (fancy indexing), however many samples land in it
            self.count[iy, ix] *= 0.8
            np.add.at(self.trav_sum, (iy, ix), v)
            np.add.at(self.count, (iy, ix), 1.0)
            return
        w = self.range_weight(rng)
        # each cell's old evidence decays once per frame, by its nearest sample's weight
        uniq, inv = np.unique(iy * self.n + ix, return_inverse=True)
        d_cell = np.ones(len(uniq), np.float32)
        np.minimum.at(d_cell, inv, 1.0 - 0.2 * w)
        uy, ux = np.divmod(uniq, self.n)
        self.trav_sum[uy, ux] *= d_cell
        self.count[uy, ux] *= d_cell
        np.add.at(self.trav_sum, (iy, ix), w * v)
        np.add.at(self.count, (iy, ix), w)

    def range_weight(self, range_m: np.ndarray) -> np.ndarray:
        """How much a view from this range counts (1 near, ``far_weight`` at the BEV's far edge)."""
        f = np.clip((np.asarray(range_m, np.float32) - self.full_weight_m) / (self.far_m - self.full_weight_m), 0, 1)
        return (1.0 - (1.0 - self.far_weight) * f).astype(np.float32)

    def traversability(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Fused traversability at world points (NaN where never observed)."""
        ix, iy, ok = self.cells(x, y)
        c = self.count[iy, ix]
        out = np.where(ok & (c > self.SEEN), self.trav_sum[iy, ix] / np.maximum(c, 1e-6), np.nan)
        return out.astype(np.float32)

    def mark_dead_end(self, x: float, y: float, radius_m: float) -> None:
        self.dead_ends.append((x, y, radius_m))
        r = int(math.ceil(radius_m / self.res))
        ix, iy, ok = self.cells(x, y)
        if not ok:
            return
        yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
        disc = (xx**2 + yy**2) * self.res**2 <= radius_m**2
        ys, xs = np.clip(iy + yy[disc], 0, self.n - 1), np.clip(ix + xx[disc], 0, self.n - 1)
        self.dead[ys, xs] = True

    def clear_dead_ends_near(self, x: float, y: float, within_m: float) -> int:
        """Forget dead ends near a place (after an operator intervention: their judgement wins)."""
        keep = [d for d in self.dead_ends if math.hypot(d[0] - x, d[1] - y) > within_m]
        dropped = len(self.dead_ends) - len(keep)
        if dropped:
            self.dead[:] = False
            self.dead_ends = []
            for d in keep:
                self.mark_dead_end(*d)
        return dropped

    def is_dead(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        ix, iy, ok = self.cells(x, y)
        return ok & self.dead[iy, ix]

    def apply_memory(self, bev: np.ndarray, grid: GridSpec, pose: Pose) -> np.ndarray:
        """The BEV to plan on: remembered dead ends blocked (0), never the robot's own cell."""
        if not self.dead_ends:
            return bev
        rr, cc = np.mgrid[0 : grid.rows, 0 : grid.cols]
        xr, yf = grid.cell_to_xy(rr, cc)
        wx, wy = pose.to_world(xr, yf)
        dead = self.is_dead(wx, wy) & (np.hypot(xr, yf) > 0.8)
        if not dead.any():
            return bev
        out = bev.copy()
        out[dead] = 0.0
        return out

    def trail_point_back(self, distance_m: float) -> tuple[float, float] | None:
        """The trail point about ``distance_m`` back along the driven path."""
        if len(self.trail) < 2:
            return None
        acc = 0.0
        for k in range(len(self.trail) - 1, 0, -1):
            a, b = self.trail[k], self.trail[k - 1]
            acc += math.hypot(a[0] - b[0], a[1] - b[1])
            if acc >= distance_m:
                return b
        return self.trail[0]

    def mark_tried(self, x: float, y: float, heading: float) -> None:
        self.tried.append((x, y, heading))

    def was_tried(self, x: float, y: float, heading: float, near_m: float, tol_rad: float) -> bool:
        return any(
            math.hypot(x - tx, y - ty) < near_m and abs(float(wrap_pi(heading - th))) < tol_rad
            for tx, ty, th in self.tried
        )
