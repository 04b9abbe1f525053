"""Routes: turning clusters of paths into branches that are each one way to go.

A branch is fused from its paths (top-K inverse-cost mean, re-checked on the map); clusters that hold
more than one route are split, and two clusters are one route only when no obstacle lies between them.
"""

from __future__ import annotations

import math

import numpy as np

from genie.geometry.grid import GridSpec
from genie.planning.bank import PathBank, exit_headings
from genie.planning.config import PlannerConfig
from genie.planning.cost import CostMaps
from genie.planning.fusion import batched_kmeans, farthest_first, weighted_mean_path
from genie.planning.plan import Branch
from genie.planning.score import PathScores


def path_cells(path_xy_m: np.ndarray, grid: GridSpec) -> np.ndarray | None:
    r, c = grid.xy_to_cell(path_xy_m[:, 0], path_xy_m[:, 1])
    r, c = np.rint(r).astype(np.int64), np.rint(c).astype(np.int64)
    if (r < 0).any() or (r >= grid.rows).any() or (c < 0).any() or (c >= grid.cols).any():
        return None
    return r * grid.cols + c


def single_branch(bank: PathBank, idx: int, scores: PathScores, cfg: PlannerConfig) -> Branch:
    path = bank.paths_xy_m[idx, : scores.free[idx]]
    return Branch(
        members=np.array([idx]),
        path_xy_m=path,
        best_index=int(idx),
        heading_rad=float(exit_headings(path, cfg.heading_from_fraction)),
        cost=float(scores.costs[idx]),
        fused=False,
    )


def goal_misalignments(bank: PathBank, indices: np.ndarray, goal_bearing: float) -> np.ndarray:
    """(N,) mean angle between travel and the goal bearing along each listed path (equal arc-length
    segments), as a fraction of π; 0 for paths not listed. Computed once a cycle for every survivor,
    since every branch ranks its members by it."""
    out = np.zeros(bank.size)
    # both bearings lie in [-π, π], so the wrapped difference is min(|d|, 2π - |d|): no modulo pass
    d = np.abs(bank.travel_bearings_rad[indices] - goal_bearing)
    out[indices] = np.minimum(d, 2.0 * np.pi - d).mean(axis=1) / np.pi
    return out


def fuse_branch(
    bank: PathBank, members: np.ndarray, scores: PathScores, maps: CostMaps, cfg: PlannerConfig, misalign: np.ndarray
) -> Branch:
    """Top-K inverse-cost mean of a branch; the best single path when the mean is unsafe or worse.

    ``misalign``: :func:`goal_misalignments` of the bank. Among equally cheap paths, the ones that
    turn toward the goal early win (open ground).
    """
    costs = scores.costs
    rank = costs[members] * (1.0 + cfg.branch_goal_weight * misalign[members])
    order = members[np.argsort(rank, kind="stable")]
    best = int(order[0])
    # fuse paths that run (nearly) as far as the best one, and only over their common free part
    reach = scores.free[order] >= scores.free[best] - cfg.path_points // 10
    top = order[reach][: cfg.top_k]
    n = int(scores.free[top].min())
    fused_path = weighted_mean_path(bank.paths_xy_m[top, :n], costs[top])
    cells = path_cells(fused_path, bank.grid)
    ok = False
    fused_cost = math.inf
    if cells is not None and top.size > 1:
        # the fused path is checked again: averaging two safe paths can cut a corner (defect 3)
        safe = not maps.blocked.ravel()[cells].any()
        missing = bank.cells.shape[1] - n
        fused_cost = float(maps.footprint_cost.ravel()[cells].sum(dtype=np.float64))
        fused_cost += missing * math.exp(cfg.cost_alpha)
        ok = bool(safe and fused_cost <= costs[top].max())
    path = fused_path if ok else bank.paths_xy_m[best, : scores.free[best]]
    kept_cells = cells if ok else bank.cells[best, : scores.free[best]]
    return Branch(
        members=np.sort(members),
        path_xy_m=path,
        best_index=best,
        heading_rad=float(exit_headings(path, cfg.heading_from_fraction)),
        cost=fused_cost if ok else float(costs[best]),
        fused=ok,
        observed_fraction=float(maps.observed.ravel()[kept_cells].mean()),
        reach=float(scores.free[members].max() / bank.cells.shape[1]),
        farthest_index=int(members[np.argmax(scores.free[members])]),
    )


def leads_on(path_xy_m: np.ndarray, maps: CostMaps, look_m: float = 1.5, fan_rad: float = 0.5) -> bool:
    """Does the ground continue past the end of this (cut) path? Looks ``look_m`` ahead along a fan of
    directions around its last heading; a wall across the way (a dead end) blocks every direction,
    a path that merely drifted into the side of a narrow arm finds the arm going on."""
    if len(path_xy_m) < 2:
        return False
    rows, cols = maps.cost.shape
    grid = GridSpec(rows=rows, cols=cols, resolution_m=maps.resolution_m)
    end = path_xy_m[-1]
    d = path_xy_m[-1] - path_xy_m[max(0, len(path_xy_m) - 6)]
    heading = float(np.arctan2(d[0], d[1]))
    angles = heading + np.linspace(-fan_rad, fan_rad, 13)
    dist = np.arange(0.3, look_m + 1e-9, 0.5 * maps.resolution_m)
    x = end[0] + dist[None, :] * np.sin(angles)[:, None]
    y = end[1] + dist[None, :] * np.cos(angles)[:, None]
    r, c = grid.xy_to_cell(x, y)
    r, c = np.rint(r).astype(int), np.rint(c).astype(int)
    inside = (r >= 0) & (r < rows) & (c >= 0) & (c < cols)
    blocked = np.zeros_like(inside)
    blocked[inside] = maps.obstacle[r[inside], c[inside]]
    return bool((~blocked.any(axis=1)).any())


def mark_dead_ends(branches: list[Branch], bank: PathBank, scores: PathScores, maps: CostMaps) -> None:
    """Set ``dead_end`` on every branch whose farthest path is cut and whose way on is blocked."""
    for b in branches:
        if b.reach < 1.0:
            k = b.farthest_index
            b.dead_end = not leads_on(bank.paths_xy_m[k, : scores.free[k]], maps)


def separated_pairs(first: list[np.ndarray], second: list[np.ndarray], maps: CostMaps) -> np.ndarray:
    """For each pair (first[i], second[i]) of paths: True when an obstacle lies between them, i.e. they
    are different routes. Samples the segments joining points at the same arc-length fraction of the
    two paths, every pair at once, about one sample per cell.
    """
    if not first:
        return np.zeros(0, dtype=bool)
    rows, cols = maps.cost.shape
    grid = GridSpec(rows=rows, cols=cols, resolution_m=maps.resolution_m)

    def cells(paths: list[np.ndarray]) -> np.ndarray:
        pts = at_fractions(paths, GAP_FRACTIONS)  # (pairs, F, 2) metres
        r, c = grid.xy_to_cell(pts[..., 0], pts[..., 1])
        return np.stack([r, c], axis=-1)

    a, b = cells(first), cells(second)
    a, b = a.reshape(-1, 2), b.reshape(-1, 2)  # one joining segment per (pair, fraction)
    # each segment gets its own number of samples (one per cell it crosses): a wide pair does not
    # make every other pair sample as densely
    n = np.ceil(np.abs(a - b).max(axis=1)).astype(np.int64) + 2
    seg = np.repeat(np.arange(n.size), n)
    starts = np.cumsum(n) - n
    t = ((np.arange(seg.size) - starts[seg]) / (n[seg] - 1))[:, None]
    samples = a[seg] * (1 - t) + b[seg] * t
    sr = np.clip(np.rint(samples[:, 0]).astype(np.int32), 0, rows - 1)
    sc = np.clip(np.rint(samples[:, 1]).astype(np.int32), 0, cols - 1)
    hit = np.logical_or.reduceat(maps.obstacle[sr, sc], starts)
    return hit.reshape(len(first), -1).any(axis=1)


GAP_FRACTIONS = np.linspace(0.0, 1.0, 7)[1:]


def split_incoherent(
    labels: np.ndarray, survivors: np.ndarray, bank: PathBank, scores: PathScores, maps: CostMaps, cfg: PlannerConfig
) -> np.ndarray:
    """Split every cluster that holds more than one route: its members' exit headings span the merge
    angle or more (cut at the widest heading gap), or an obstacle separates its two extreme members
    (2-means on the waypoints).

    k chosen by silhouette often lumps a narrow arm in with its neighbour; after this step every
    cluster is one route, so merging (which joins only clusters that are one route) decides the branches.
    """
    labels = labels.copy()
    headings = scores.exit_headings_rad[survivors]
    verified: set[int] = set()

    def room() -> bool:
        return int(labels.max()) + 1 < cfg.max_branches

    while room():
        # 1. fans wider than the merge angle: cut at the widest heading gap (cheap, no map lookups)
        c = 0
        while c <= labels.max() and room():
            idx = np.flatnonzero(labels == c)
            h = headings[idx]
            if idx.size >= 2 and h.max() - h.min() >= cfg.merge_angle_rad:
                order = np.argsort(h)
                cut = int(np.argmax(np.diff(h[order]))) + 1
                labels[idx[order[cut:]]] = int(labels.max()) + 1
                verified.discard(c)
                continue  # look at the same cluster again
            c += 1
        if not cfg.merge_requires_free_gap:
            break
        # 2. an obstacle between a cluster's extreme members: one batched check for all unverified
        todo = [c for c in range(int(labels.max()) + 1) if c not in verified and (labels == c).sum() >= 2]
        if not todo:
            break
        extremes = []
        for c in todo:
            members = survivors[labels == c]
            h = scores.exit_headings_rad[members]
            extremes.append((members[np.argmin(h)], members[np.argmax(h)]))
        blocked = separated_pairs(
            [bank.paths_xy_m[lo, : scores.free[lo]] for lo, _ in extremes],
            [bank.paths_xy_m[hi, : scores.free[hi]] for _, hi in extremes],
            maps,
        )
        split_any = False
        for c, is_blocked in zip(todo, blocked, strict=True):
            verified.add(c)
            if not is_blocked or not room():
                continue
            idx = np.flatnonzero(labels == c)
            members = survivors[idx]
            feats = bank.features[members]
            seeds = farthest_first(feats, bank.distances[np.ix_(members, members)], 2)
            halves, _ = batched_kmeans(feats, [seeds], cfg.kmeans_iterations)
            second = halves[0] == 1
            if second.all() or not second.any():
                continue
            labels[idx[second]] = int(labels.max()) + 1
            verified.discard(c)
            split_any = True
        if not split_any:
            break
    return labels


def at_fractions(paths: list[np.ndarray], fractions: np.ndarray) -> np.ndarray:
    """(len(paths), F, 2): the points at fractions of each path's point index (paths are sampled at
    equal arc length), every path in one gather."""
    lens = np.fromiter((len(p) for p in paths), dtype=np.int64, count=len(paths))
    flat = np.concatenate(paths)
    starts = np.cumsum(lens) - lens
    u = fractions[None, :] * (lens[:, None] - 1)
    lo = np.floor(u).astype(np.int64)
    hi = np.minimum(lo + 1, lens[:, None] - 1)
    w = (u - lo)[..., None]
    return flat[starts[:, None] + lo] * (1 - w) + flat[starts[:, None] + hi] * w
