"""Getting unstuck: stuck detection, recovery behaviours in escalating order, and a persistent local map.

Why a map: the paper's one failed mission was a local minimum — a dead end toward the goal that the
robot kept re-entering because every frame was planned afresh. :class:`LocalMap` keeps a coarse ENU
traversability map fused over frames, the trail driven, and *dead ends*: places where the robot got
stuck. The navigator blanks remembered dead ends out of every BEV before planning, so once a branch has
failed the planner picks another one.

Stuck means: no path for several plans, no progress along the route for a while, repeated
collision-guard stops, or a collision the camera missed (the navigator saw the robot stall).

Behaviours, in order (each one is tried once per stuck place before escalating):
1. ``scan``: turn in place in 45° steps, replanning on a fresh frame after each, until a path toward the
   goal appears;
2. ``backtrack``: mark the place a dead end and drive back along the trail a few metres;
3. ``branch``: take a branch of the last plan whose heading has not been tried here (or the one a VLM
   picks, when one is configured), following it for a few metres before resuming the goal;
4. ``intervention``: ask the operator (the navigator emits the event).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from genie.geo import wrap_pi
from genie.grid import GridSpec
from genie.localization import Pose

BEHAVIOURS = ("scan", "backtrack", "branch", "intervention")


@dataclass(frozen=True)
class RecoveryConfig:
    no_path_cycles: int = 8  #: this many plans in a row with no path → stuck
    no_progress_s: float = 30.0  #: no progress toward the goal for this long → stuck
    progress_m: float = 1.5  #: progress means getting this much closer than the best so far
    guard_trips: int = 5  #: collision-guard stops within guard_window_s → stuck
    guard_window_s: float = 12.0
    scan_step_rad: float = math.radians(45.0)
    scan_steps: int = 8
    #: the scan succeeds when a plan's path leads within this of the goal bearing
    scan_accept_rad: float = math.radians(70.0)
    backtrack_m: float = 5.0
    dead_end_radius_m: float = 1.5  #: small: the route planner treats it as a wall, and a junction is near
    dead_end_ahead_m: float = 2.0  #: the dead end is marked this far ahead of where the robot stuck
    branch_follow_m: float = 6.0
    tried_heading_rad: float = math.radians(35.0)
    same_place_m: float = 6.0  #: a stuck event this close to the last one escalates
    #: recoveries at one place before asking for an intervention (an intervention costs points, and a
    #: run without an operator ends there: each further backtrack walls off one more dead end)
    max_attempts: int = 10


class StuckDetector:
    """Watches each cycle; :meth:`check` names the reason when the robot is stuck."""

    def __init__(self, cfg: RecoveryConfig) -> None:
        self.cfg = cfg
        self.reset(0.0)

    def reset(self, now: float) -> None:
        self.no_path = 0
        self.best_dist = math.inf
        self.best_t = now
        self.guard_times: deque[float] = deque()
        self.collided = False

    def rebase(self, goal_dist_m: float) -> None:
        """The way to the goal turned out longer than thought: measure progress from this distance
        (the no-progress clock keeps running)."""
        self.best_dist = goal_dist_m

    def on_plan(self, ok: bool) -> None:
        self.no_path = 0 if ok else self.no_path + 1

    def on_guard(self, now: float) -> None:
        self.guard_times.append(now)

    def on_collision(self) -> None:
        """A collision the camera missed (the navigator saw the robot stall): stuck at once."""
        self.collided = True

    def check(self, now: float, goal_dist_m: float | None) -> str | None:
        c = self.cfg
        if self.collided:
            self.collided = False
            return "collision"
        if self.no_path >= c.no_path_cycles:
            return "no_path"
        while self.guard_times and now - self.guard_times[0] > c.guard_window_s:
            self.guard_times.popleft()
        if len(self.guard_times) >= c.guard_trips:
            return "collision_guard"
        if goal_dist_m is not None:
            if goal_dist_m < self.best_dist - c.progress_m:
                self.best_dist, self.best_t = goal_dist_m, now
            elif now - self.best_t > c.no_progress_s:
                return "no_progress"
        return None


class LocalMap:
    """A coarse ENU map around the mission: fused traversability, the trail, dead ends, visits.

    At night (``fuse(..., ranged=True)``) views weigh by range: a cell seen from 2 m outweighs what the
    fading edge of the lamp's beam said about it, and ``nearest`` keeps the closest range each cell was
    seen from, so the route planner can tell "seen to be blocked" from "looked blocked at the edge of
    the light". By day every view counts fully (the camera sees the whole BEV well), but ``nearest`` is
    kept too: ground seen blocked only from the BEV's far rows is often the far side of a road that a
    crossing leads to (the classical model grows its region from the robot's feet, so the far kerb is
    cut off until the zebra joins it), and a route that treats it as a wall walks the robot along the
    road looking for a way round that is not there (city_junctions: 100 m west along the top row).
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


@dataclass
class StuckPlace:
    x: float
    y: float
    attempts: int = 0
    history: list[str] = field(default_factory=list)


class RecoveryPlanner:
    """Chooses the next behaviour for a stuck event, escalating at the same place."""

    def __init__(self, cfg: RecoveryConfig) -> None:
        self.cfg = cfg
        self.place: StuckPlace | None = None
        self.events: list[dict] = []

    def next_behaviour(self, x: float, y: float, reason: str) -> str:
        c = self.cfg
        if self.place is None or math.hypot(x - self.place.x, y - self.place.y) > c.same_place_m:
            self.place = StuckPlace(x, y)
        p = self.place
        p.attempts += 1
        if p.attempts > c.max_attempts:
            behaviour = "intervention"
        else:
            # scan first; then alternate backtrack / branch (each backtrack marks one more dead end), and
            # scan again every fifth time
            order = ["scan", "backtrack", "branch", "backtrack", "branch"]
            behaviour = order[(p.attempts - 1) % len(order)]
        p.history.append(behaviour)
        self.events.append({"reason": reason, "behaviour": behaviour, "x": x, "y": y, "attempt": p.attempts})
        return behaviour

    def resolved(self) -> None:
        """Progress was made far from the stuck place: start afresh next time."""
        self.place = None
