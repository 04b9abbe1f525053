"""The authors' GeNIE path-fusion planner as described in DESIGN.md, defects included — a baseline only.

Benchmarks and accuracy evaluations need the original method in the same run, on the same machine and
the same maps, to state "N× faster / more accurate than the authors' planner" honestly. This module
re-implements it from the description in DESIGN.md ("The authors' planner as coded"), deliberately
keeping what the project's own planner fixes:

1. clusters are merged on their start → point-30 heading with single-linkage chaining (< 40°), so
   arms that split 1–2.5 m ahead are fused;
2. the top-K fusion weights grow with cost (w ∝ cost);
3. the rejection filter looks at the first 60 of 101 points only;
4. the goal is converted to pixels and clipped per axis to the window before its heading is taken;
5. the footprint is 19×19 pixels whatever the resolution;
6. unobserved cells get a flat cost of 0.2;
7. the path bank is rebuilt on every call unless one is passed in;

and it loops over paths and points in Python, as the original does, so its timings are comparable.
Do not use it to drive a robot; use :mod:`genie.planning`'s planner.
"""

from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass, field

import cv2
import numpy as np
from sklearn.cluster import KMeans
from sklearn.metrics import silhouette_score
from threadpoolctl import threadpool_limits  # installed with scikit-learn (one of its requirements)

from genie.geometry.grid import GridSpec

# The authors' constants.
N_POINTS = 101
TOP_EDGE_GOALS = 12
SIDE_EDGE_GOALS = 9
SIDE_EDGE_FRACTION = 0.75  # side-edge goals sit on the upper 3/4 of each side
MIDPOINTS_PER_GOAL = 20
UNKNOWN_COST = 0.2
BLUR_SIGMA_PX = 1.5
FOOTPRINT_PX = 19
CHECK_POINTS = 60
OBSTACLE_COST = 0.5
REJECT_FRACTION = 0.05
ALPHA = 1.0
K_MAX = 4
HEADING_POINT = 30
MERGE_DEG = 40.0
TOP_K = 12


# ----------------------------------------------------------------------------------------------
# path bank
# ----------------------------------------------------------------------------------------------


def _quadratic_through(start: np.ndarray, mid: np.ndarray, goal: np.ndarray, samples: int = 1001) -> np.ndarray:
    """Quadratic Bézier from start to goal that passes through ``mid`` at t = 0.5."""
    control = 2.0 * mid - 0.5 * (start + goal)
    t = np.linspace(0.0, 1.0, samples)[:, None]
    return (1 - t) ** 2 * start + 2 * t * (1 - t) * control + t**2 * goal


def _resample_arclength(curve: np.ndarray, n: int = N_POINTS) -> np.ndarray:
    seg = np.hypot(*np.diff(curve, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.linspace(0.0, cum[-1], n)
    return np.column_stack([np.interp(s, cum, curve[:, 0]), np.interp(s, cum, curve[:, 1])])


def build_reference_bank(rows: int = 240, cols: int = 240, seed: int = 42) -> list[np.ndarray]:
    """The authors' fixed path bank: (101, 2) float [row, col] pixel paths from the robot to the edges.

    30 edge goals (12 spread over the top edge, 9 on each side edge's upper 3/4) × 20 random midpoints
    from ``random.Random(seed)`` (row between goal and robot, column anywhere); each curve is the
    quadratic through its midpoint at t = 0.5, resampled to 101 points by arc length, and kept only when
    it stays inside the grid and its rows strictly decrease (always moving forward).
    """
    rnd = random.Random(seed)
    start = np.array([rows - 1.0, cols / 2.0])
    goals = [(0.0, float(c)) for c in np.linspace(0.0, cols - 1.0, TOP_EDGE_GOALS)]
    side_rows = np.linspace(0.0, SIDE_EDGE_FRACTION * (rows - 1.0), SIDE_EDGE_GOALS + 1)[1:]
    goals += [(float(r), 0.0) for r in side_rows]
    goals += [(float(r), cols - 1.0) for r in side_rows]
    bank = []
    for goal_rc in goals:
        goal = np.array(goal_rc)
        for _ in range(MIDPOINTS_PER_GOAL):
            mid = np.array([rnd.uniform(goal[0], start[0]), rnd.uniform(0.0, cols - 1.0)])
            path = _resample_arclength(_quadratic_through(start, mid, goal))
            inside = np.all((path[:, 0] >= 0) & (path[:, 0] <= rows - 1) & (path[:, 1] >= 0) & (path[:, 1] <= cols - 1))
            if inside and np.all(np.diff(path[:, 0]) < 0):
                bank.append(path)
    return bank


# ----------------------------------------------------------------------------------------------
# planner
# ----------------------------------------------------------------------------------------------


@dataclass
class ReferencePlan:
    """Output of :class:`ReferencePlanner`; metric paths are (N, 2) [x_right_m, y_forward_m]."""

    status: str  # "ok" | "no_path"
    path_xy_m: np.ndarray | None
    branch_paths_xy_m: list[np.ndarray]  # best path of each merged branch
    timings_ms: dict[str, float]
    chosen_branch: int | None = None
    n_survivors: int = 0
    n_clusters: int = 0
    fused: bool = False  # False when the weighted mean scored worse and the single best was used
    info: dict[str, float] = field(default_factory=dict)


def _heading_deg(path_rc: np.ndarray) -> float:
    """Heading start → point 30 in degrees (0 = forward, + right), in pixel space."""
    d = path_rc[HEADING_POINT] - path_rc[0]
    return math.degrees(math.atan2(d[1], -d[0]))


def _angle_diff_deg(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


class ReferencePlanner:
    """Loop-based re-implementation of the authors' planner (see the module docstring)."""

    def __init__(
        self,
        bank: list[np.ndarray] | None = None,
        rows: int = 240,
        cols: int = 240,
        kmeans_n_init: int = 1,
        random_state: int = 0,
        single_thread_kmeans: bool = True,
    ) -> None:
        """``bank=None`` rebuilds the bank on every call (their defect 7); pass one to time the cycle.

        ``single_thread_kmeans``: k-means on ~300 × 202 values gains nothing from OpenMP threads, and on
        a loaded 2-core machine their spin-waiting took clustering from ~11 ms to ~560 ms in our runs;
        one thread keeps the baseline's timings stable and comparable between runs.
        """
        self.bank = bank
        self.rows = rows
        self.cols = cols
        self.kmeans_n_init = kmeans_n_init
        self.random_state = random_state
        self.single_thread_kmeans = single_thread_kmeans

    # -- the steps, each a plain loop as in the original -----------------------------------------

    def cost_map(self, traversability_bev: np.ndarray) -> np.ndarray:
        """cost = 1 − clip(t, 0, 1), unknown (NaN or negative) 0.2, resized to the planner grid if needed,
        quantised to uint8 and Gaussian-blurred (σ = 1.5 px)."""
        t = np.asarray(traversability_bev, dtype=np.float32)
        if t.ndim != 2:
            raise ValueError(f"traversability_bev must be 2-D, got shape {t.shape}")
        unknown = ~np.isfinite(t) | (t < 0)
        cost = 1.0 - np.clip(np.nan_to_num(t, nan=0.0), 0.0, 1.0)
        cost[unknown] = UNKNOWN_COST
        if cost.shape != (self.rows, self.cols):
            cost = cv2.resize(cost, (self.cols, self.rows), interpolation=cv2.INTER_LINEAR)
        q = np.clip(np.rint(cost * 255.0), 0, 255).astype(np.uint8)
        q = cv2.GaussianBlur(q, (0, 0), sigmaX=BLUR_SIGMA_PX)
        return q.astype(np.float32) / 255.0

    def _window(self, cost: np.ndarray, r: float, c: float) -> np.ndarray:
        half = FOOTPRINT_PX // 2
        ri, ci = int(round(r)), int(round(c))
        return cost[max(0, ri - half) : ri + half + 1, max(0, ci - half) : ci + half + 1]

    def passes_filter(self, cost: np.ndarray, path: np.ndarray) -> bool:
        """Their defect 3: only the first 60 points are checked."""
        for r, c in path[:CHECK_POINTS].tolist():
            win = self._window(cost, r, c)
            if np.count_nonzero(win >= OBSTACLE_COST) >= REJECT_FRACTION * win.size:
                return False
        return True

    @staticmethod
    def footprint_mean_map(values: np.ndarray) -> np.ndarray:
        """Mean of ``values`` over the (grid-clipped) 19×19 footprint centred on every cell.

        Computed once per map from an integral image; looking it up per point gives exactly the
        per-point footprint mean of the original, at the per-point loop cost its timings imply.
        """
        half = FOOTPRINT_PX // 2
        rows, cols = values.shape
        integral = np.zeros((rows + 1, cols + 1), dtype=np.float64)
        integral[1:, 1:] = np.cumsum(np.cumsum(values, axis=0, dtype=np.float64), axis=1)
        r = np.arange(rows)
        c = np.arange(cols)
        r0, r1 = np.maximum(r - half, 0), np.minimum(r + half, rows - 1) + 1
        c0, c1 = np.maximum(c - half, 0), np.minimum(c + half, cols - 1) + 1
        total = integral[r1][:, c1] - integral[r0][:, c1] - integral[r1][:, c0] + integral[r0][:, c0]
        count = np.outer(r1 - r0, c1 - c0)
        return total / count

    def path_cost(self, mean_exp_cost: np.ndarray, path: np.ndarray) -> float:
        """Σ over all 101 points of the footprint mean of exp(α·cost) (pass :meth:`footprint_mean_map`)."""
        total = 0.0
        for r, c in path.tolist():
            total += float(mean_exp_cost[int(round(r)), int(round(c))])
        return total

    def _cluster(self, survivors: list[np.ndarray]) -> np.ndarray:
        """Adaptive k-means, k = 1..4: k = 1 scored −inertia·1e-4, k ≥ 2 by silhouette."""
        x = np.stack([p.ravel() for p in survivors])
        best_score, best_labels = -math.inf, np.zeros(len(survivors), dtype=np.int64)
        for k in range(1, K_MAX + 1):
            if k > 1 and k >= len(survivors):
                break
            km = KMeans(n_clusters=k, n_init=self.kmeans_n_init, random_state=self.random_state).fit(x)
            if k == 1:
                score = -km.inertia_ * 1e-4
            else:
                if len(np.unique(km.labels_)) < 2:
                    continue
                score = float(silhouette_score(x, km.labels_))
            if score > best_score:
                best_score, best_labels = score, km.labels_.astype(np.int64)
        return best_labels

    @staticmethod
    def _merge(centroid_headings: list[float]) -> list[int]:
        """Single-linkage chaining: clusters closer than 40° in heading end up in one branch."""
        parent = list(range(len(centroid_headings)))

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for i in range(len(centroid_headings)):
            for j in range(i + 1, len(centroid_headings)):
                if _angle_diff_deg(centroid_headings[i], centroid_headings[j]) < MERGE_DEG:
                    parent[find(j)] = find(i)
        roots = [find(i) for i in range(len(centroid_headings))]
        ids = {r: n for n, r in enumerate(dict.fromkeys(roots))}
        return [ids[r] for r in roots]

    def _goal_heading_deg(self, goal_xy_m: tuple[float, float], grid: GridSpec) -> float:
        """Goal → pixels, clipped per axis to the window (their defect 4), then its heading."""
        gr, gc = grid.xy_to_cell(float(goal_xy_m[0]), float(goal_xy_m[1]))
        gr = float(np.clip(gr, 0, self.rows - 1))
        gc = float(np.clip(gc, 0, self.cols - 1))
        r0, c0 = self.rows - 1.0, self.cols / 2.0
        if gr == r0 and gc == c0:
            return 0.0
        return math.degrees(math.atan2(gc - c0, r0 - gr))

    # -- the whole cycle -----------------------------------------------------------------------

    def plan(
        self, traversability_bev: np.ndarray, goal_xy_m: tuple[float, float], resolution_m: float
    ) -> ReferencePlan:
        """One planning cycle on a BEV traversability map (row 0 far, robot bottom centre)."""
        if not (resolution_m > 0 and math.isfinite(resolution_m)):
            raise ValueError(f"resolution_m must be a positive number, got {resolution_m}")
        timings: dict[str, float] = {}
        t_start = time.perf_counter()

        bank = self.bank
        if bank is None:  # their defect 7: rebuilt on every call
            t = time.perf_counter()
            bank = build_reference_bank(self.rows, self.cols)
            timings["bank"] = (time.perf_counter() - t) * 1e3

        t = time.perf_counter()
        cost, grid = self._cost_and_grid(traversability_bev, resolution_m)
        timings["cost"] = (time.perf_counter() - t) * 1e3

        t = time.perf_counter()
        survivors = [p for p in bank if self.passes_filter(cost, p)]
        timings["filter"] = (time.perf_counter() - t) * 1e3

        if not survivors:
            timings["total"] = (time.perf_counter() - t_start) * 1e3
            return ReferencePlan("no_path", None, [], timings)

        t = time.perf_counter()
        mean_exp = self.footprint_mean_map(np.exp(ALPHA * cost.astype(np.float64)))
        costs = np.array([self.path_cost(mean_exp, p) for p in survivors])
        timings["score"] = (time.perf_counter() - t) * 1e3

        t = time.perf_counter()
        labels = self._cluster_with_thread_limit(survivors)
        n_clusters = int(labels.max()) + 1
        timings["cluster"] = (time.perf_counter() - t) * 1e3

        t = time.perf_counter()
        branches, best_in_branch, chosen, goal_heading = self._merge_and_select(
            survivors, labels, n_clusters, costs, goal_xy_m, grid
        )
        timings["merge_select"] = (time.perf_counter() - t) * 1e3

        t = time.perf_counter()
        final, fused = self._fuse(branches[chosen], survivors, costs, mean_exp)
        timings["fuse"] = (time.perf_counter() - t) * 1e3
        timings["total"] = (time.perf_counter() - t_start) * 1e3

        return ReferencePlan(
            status="ok",
            path_xy_m=_to_xy(grid, final),
            branch_paths_xy_m=[_to_xy(grid, survivors[i]) for i in best_in_branch],
            timings_ms=timings,
            chosen_branch=chosen,
            n_survivors=len(survivors),
            n_clusters=n_clusters,
            fused=fused,
            info={"n_branches": float(len(branches)), "goal_heading_deg": goal_heading},
        )

    def _cost_and_grid(self, traversability_bev: np.ndarray, resolution_m: float) -> tuple[np.ndarray, GridSpec]:
        """The cost map on the planner grid and the metric grid it lies on.

        A map of another size is resized to the planner grid (what the authors do with their 134×134
        Stretch BEV); the metric size is kept, so the cell size scales with the row count.
        """
        in_rows = np.asarray(traversability_bev).shape[0]
        cost = self.cost_map(traversability_bev)
        grid = GridSpec(self.rows, self.cols, resolution_m * in_rows / self.rows)
        return cost, grid

    def _cluster_with_thread_limit(self, survivors: list[np.ndarray]) -> np.ndarray:
        """:meth:`_cluster`, on one OpenMP thread when ``single_thread_kmeans`` (see ``__init__``)."""
        if self.single_thread_kmeans:
            with threadpool_limits(limits=1):
                return self._cluster(survivors)
        return self._cluster(survivors)

    def _merge_and_select(
        self,
        survivors: list[np.ndarray],
        labels: np.ndarray,
        n_clusters: int,
        costs: np.ndarray,
        goal_xy_m: tuple[float, float],
        grid: GridSpec,
    ) -> tuple[list[list[int]], list[int], int, float]:
        """Merge clusters into branches by centroid heading and choose the branch toward the goal.

        Returns (survivor indices per branch, cheapest survivor per branch, chosen branch, goal heading
        in degrees); the choice compares the goal heading with each branch's cheapest path, as theirs does.
        """
        centroid_headings = []
        for k in range(n_clusters):
            members = [survivors[i] for i in range(len(survivors)) if labels[i] == k]
            centroid_headings.append(_heading_deg(np.mean(members, axis=0)))
        branch_of_cluster = self._merge(centroid_headings)
        n_branches = max(branch_of_cluster) + 1
        branches: list[list[int]] = [[] for _ in range(n_branches)]
        for i in range(len(survivors)):
            branches[branch_of_cluster[labels[i]]].append(i)
        best_in_branch = [min(members, key=lambda i: costs[i]) for members in branches]
        goal_heading = self._goal_heading_deg(goal_xy_m, grid)
        chosen = min(
            range(n_branches),
            key=lambda b: _angle_diff_deg(_heading_deg(survivors[best_in_branch[b]]), goal_heading),
        )
        return branches, best_in_branch, chosen, goal_heading

    def _fuse(
        self, members: list[int], survivors: list[np.ndarray], costs: np.ndarray, mean_exp: np.ndarray
    ) -> tuple[np.ndarray, bool]:
        """Top-K weighted mean of the branch's paths, or its cheapest path when the mean scores worse.

        Returns (the pixel path to drive, whether it is the fused one).
        """
        top = sorted(members, key=lambda i: costs[i])[:TOP_K]
        weights = np.array([costs[i] for i in top])  # their defect 2: weights grow with cost
        weights = weights / weights.sum()
        fused_path = np.zeros_like(survivors[top[0]])
        for w, i in zip(weights, top, strict=True):
            fused_path += w * survivors[i]
        fused = self.path_cost(mean_exp, fused_path) <= max(costs[i] for i in top)
        final = fused_path if fused else survivors[top[0]]
        return final, fused


def _to_xy(grid: GridSpec, path_rc: np.ndarray) -> np.ndarray:
    """(N, 2) [row, col] pixel path → (N, 2) [x_right_m, y_forward_m] on ``grid``."""
    x, y = grid.cell_to_xy(path_rc[:, 0], path_rc[:, 1])
    return np.column_stack([x, y])
