"""The route to the checkpoint over everything seen so far: a least-cost path on the persistent map.

Why: the BEV planner sees 8 m. A checkpoint 100 m away across a lawn, behind a building or past the
end of a path is a local minimum for any planner that only aims at the goal's bearing (the paper lost
its one failed mission that way). Planning on the :class:`~genie.navigation.mapping.local_map.LocalMap` —
traversability fused over every frame, the trail driven, dead ends marked by recovery — gives a route that follows the
paths already seen, goes around what is known to be blocked, and crosses never-seen ground only at a
price (optimism under uncertainty, as in D* Lite exploration: unknown ground is assumed passable until
the camera says otherwise). The navigator hands a point a few metres along this route to the BEV planner
as its goal; the BEV planner still chooses the branch and keeps the robot clear of what it sees now.

The least-cost search is scikit-image's ``MCP_Geometric`` (Dijkstra on the 8-connected grid, compiled)
over a window around the robot and the goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from genie.navigation.mapping.local_map import LocalMap


@dataclass(frozen=True)
class RouteConfig:
    enabled: bool = True
    replan_s: float = 1.0  #: plan at most this often (map changes slowly)
    margin_m: float = 25.0  #: search window: the robot-goal box grown by this much
    free_above: float = 0.6  #: fused traversability at or above this costs 1 per metre
    blocked_below: float = 0.3  #: ... below this is impassable (between: up to ``marginal_cost``)
    marginal_cost: float = 8.0
    unknown_cost: float = 2.5  #: never-seen ground: passable, at this price per metre
    #: blocked ground is impassable only once seen from this close; seen blocked only from farther (at
    #: night the lamp's fading beam, by day the far side of a road before the crossing joins it) it is
    #: passable at ``far_blocked_cost`` per metre, so a way that looked closed is still worth a look, and
    #: a closer view settles it
    confident_range_m: float = 5.0
    far_blocked_cost: float = 5.0
    lookahead_m: float = 5.0  #: the BEV planner's goal is this far along the route
    #: keep the previous route while it is still passable and costs at most this much more than the new
    #: best one: optimistic planning otherwise flip-flops between ways round whenever a frame reveals a
    #: little more, and the robot turns back and forth instead of driving
    keep_ratio: float = 1.3
    trail_radius_m: float = 0.5  #: the trail driven is free whatever the camera said there
    #: when the known map walls the goal off, ground seen blocked costs this per metre instead (dead ends
    #: stay closed): the route then follows the known paths and crosses the thinnest wall — often a strip
    #: misread at a path's end — instead of leaving the robot to aim straight at the checkpoint across
    #: everything. Off (None = no route then) by default: it keeps a robot on a narrow path whose verges
    #: read blocked, but when glare makes the paved way ahead read blocked it sends the robot a long way
    #: round on a known path instead
    walled_cost: float | None = None


@dataclass
class Route:
    path_xy: np.ndarray  #: (N, 2) ENU metres from the robot to the goal
    length_m: float
    unknown_fraction: float  #: share of the route over never-seen ground
    cost: float = math.nan  #: total cost when planned (metres weighted by the cells' costs)

    def __post_init__(self) -> None:
        seg = np.linalg.norm(np.diff(self.path_xy, axis=0), axis=1)
        self._cum = np.concatenate([[0.0], np.cumsum(seg)])

    def progress_of(self, xy: tuple[float, float]) -> float:
        """Distance along the route of its point nearest to ``xy`` (the robot has moved since planning)."""
        d = np.hypot(self.path_xy[:, 0] - xy[0], self.path_xy[:, 1] - xy[1])
        return float(self._cum[int(np.argmin(d))])

    def remaining_m(self, xy: tuple[float, float]) -> float:
        """Route distance still to go from the route point nearest to ``xy``."""
        return self.length_m - self.progress_of(xy)

    def point_at(self, distance_m: float) -> tuple[float, float]:
        """The route point ``distance_m`` along it (the goal itself when the route is shorter)."""
        i = int(np.searchsorted(self._cum, distance_m))
        if i >= len(self.path_xy):
            return float(self.path_xy[-1, 0]), float(self.path_xy[-1, 1])
        return float(self.path_xy[i, 0]), float(self.path_xy[i, 1])

    def ahead_of(self, xy: tuple[float, float], lookahead_m: float) -> tuple[float, float]:
        """The first route point at least ``lookahead_m`` further along the route than where ``xy`` is
        *and* at least that far from ``xy`` in a straight line (the goal itself when none is).

        Why both: the route was planned from where the robot was a second ago, and GPS noise moves the
        robot a metre or two off it; a point only "5 m along" can then lie 2 m away, beside or behind the
        robot, and its bearing swings by 90° with every fix (the robot spins in place chasing it)."""
        d = np.hypot(self.path_xy[:, 0] - xy[0], self.path_xy[:, 1] - xy[1])
        far = np.flatnonzero((self._cum >= self.progress_of(xy) + lookahead_m) & (d >= lookahead_m))
        i = int(far[0]) if far.size else len(self.path_xy) - 1
        return float(self.path_xy[i, 0]), float(self.path_xy[i, 1])


class RoutePlanner:
    """``plan(map, start, goal)`` → :class:`Route` or None when the known map walls the goal off."""

    def __init__(self, config: RouteConfig | None = None) -> None:
        self.config = config or RouteConfig()

    def cost_grid(
        self, m: LocalMap, window: tuple[int, int, int, int], soft_walls: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """(per-cell cost per cell step, negative = impassable as skimage wants it; seen cells) in the window;
        ``soft_walls``: ground seen blocked costs ``walled_cost`` instead of closing."""
        c = self.config
        iy0, iy1, ix0, ix1 = window
        count = m.count[iy0:iy1, ix0:ix1]
        seen = count > m.SEEN
        t = np.where(seen, m.trav_sum[iy0:iy1, ix0:ix1] / np.maximum(count, 1e-6), 1.0)
        cost = np.full(count.shape, c.unknown_cost, np.float64)
        ramp = np.clip((c.free_above - t) / (c.free_above - c.blocked_below), 0.0, 1.0)
        cost[seen] = 1.0 + (c.marginal_cost - 1.0) * ramp[seen]
        blocked = seen & (t < c.blocked_below)
        close = m.nearest[iy0:iy1, ix0:ix1] <= c.confident_range_m
        far = seen & ~close  # seen only from afar: never dearer than far_blocked_cost
        cost[far] = np.minimum(cost[far], c.far_blocked_cost)
        cost[blocked & far] = c.far_blocked_cost
        cost[blocked & close] = c.walled_cost if soft_walls and c.walled_cost is not None else -1.0
        cost[m.dead[iy0:iy1, ix0:ix1]] = -1.0
        cost[m.visits[iy0:iy1, ix0:ix1] > 0] = 1.0  # driven: free, whatever a frame said
        return cost, seen

    def plan(
        self,
        m: LocalMap,
        start_xy: tuple[float, float],
        goal_xy: tuple[float, float],
        previous: Route | None = None,
    ) -> Route | None:
        """The least-cost route, or ``previous`` (from where the robot is now) while that is still passable
        and not much dearer (``keep_ratio``)."""
        from skimage.graph import MCP_Geometric

        c = self.config
        sx, sy = start_xy
        gx, gy = goal_xy
        lo_x, hi_x = min(sx, gx) - c.margin_m, max(sx, gx) + c.margin_m
        lo_y, hi_y = min(sy, gy) - c.margin_m, max(sy, gy) + c.margin_m
        ix0, iy0 = m.cell(lo_x, lo_y)
        ix1, iy1 = m.cell(hi_x, hi_y)
        ix1, iy1 = ix1 + 1, iy1 + 1
        if ix1 - ix0 < 3 or iy1 - iy0 < 3:
            return None
        window = (iy0, iy1, ix0, ix1)
        six, siy = m.cell(sx, sy)
        gix, giy = m.cell(gx, gy)
        s, g = (siy - iy0, six - ix0), (giy - iy0, gix - ix0)
        r = max(1, int(round(c.trail_radius_m / m.res)))
        sl = (slice(max(0, s[0] - r), s[0] + r + 1), slice(max(0, s[1] - r), s[1] + r + 1))
        for soft in (False,) if c.walled_cost is None else (False, True):
            cost, seen = self.cost_grid(m, window, soft_walls=soft)
            cost[sl] = np.where(cost[sl] < 0, 1.0, cost[sl])  # the robot stands somewhere passable
            if cost[g] < 0:
                cost[g] = c.unknown_cost  # the checkpoint is a place to reach, whatever was seen near it
            mcp = MCP_Geometric(cost, fully_connected=True)
            costs, _ = mcp.find_costs([s], [g], find_all_ends=False)
            if math.isfinite(float(costs[g])):
                break
        else:
            return None
        cells = np.asarray(mcp.traceback(g), float)
        xy = np.stack([m.x0 + (cells[:, 1] + ix0 + 0.5) * m.res, m.y0 + (cells[:, 0] + iy0 + 0.5) * m.res], axis=1)
        xy[0] = (sx, sy)
        xy[-1] = (gx, gy)
        length = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
        unknown = float(np.mean(~seen[cells[:, 0].astype(int), cells[:, 1].astype(int)]))
        best = Route(xy, length, unknown, float(costs[g]))
        if previous is not None:
            kept = self._still_good(m, cost, seen, (iy0, ix0), previous, start_xy, goal_xy)
            if kept is not None and kept.cost <= c.keep_ratio * best.cost:
                return kept
        return best

    def _still_good(
        self,
        m: LocalMap,
        cost: np.ndarray,
        seen: np.ndarray,
        origin: tuple[int, int],
        route: Route,
        start_xy: tuple[float, float],
        goal_xy: tuple[float, float],
    ) -> Route | None:
        """The rest of ``route`` from the robot, re-costed on today's map; None when blocked or elsewhere."""
        end = route.path_xy[-1]
        if math.hypot(end[0] - goal_xy[0], end[1] - goal_xy[1]) > 1.0:
            return None  # a route to another checkpoint
        k = int(np.argmin(np.hypot(route.path_xy[:, 0] - start_xy[0], route.path_xy[:, 1] - start_xy[1])))
        if math.hypot(route.path_xy[k, 0] - start_xy[0], route.path_xy[k, 1] - start_xy[1]) > 3.0:
            return None  # the robot has left it
        xy = np.vstack([np.asarray(start_xy, float)[None], route.path_xy[k + 1 :]])
        if len(xy) < 2:
            return None
        ix, iy, on_map = m.cells(xy[:, 0], xy[:, 1])
        ix, iy = ix - origin[1], iy - origin[0]
        inside = on_map & (iy >= 0) & (iy < cost.shape[0]) & (ix >= 0) & (ix < cost.shape[1])
        if not inside.all():
            return None
        on = cost[iy, ix]
        if (on[1:-1] < 0).any():
            return None  # something now known to be in the way (the endpoints are the robot and the goal)
        steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
        total = float(np.sum(steps * np.maximum(on[1:], 1.0)))
        unknown = float(np.mean(~seen[iy, ix]))
        return Route(xy, float(steps.sum()), unknown, total)
