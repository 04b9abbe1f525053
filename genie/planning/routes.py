"""Routes: turning clusters of paths into branches that are each one way to go.

A branch is fused from its paths (top-K inverse-cost mean, re-checked on the map); clusters that hold
more than one route are split, and two clusters are one route only when no obstacle lies between them.
"""

from __future__ import annotations

import math

import numpy as np

from genie.geometry.grid import GridSpec
from genie.planning import kernels
from genie.planning.bank import PathBank, exit_headings
from genie.planning.config import PlannerConfig
from genie.planning.cost import CostMaps
from genie.planning.plan import Branch
from genie.planning.score import PathScores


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
    return kernels.goal_misalignments(bank.travel_bearings_rad, indices.astype(np.int64), float(goal_bearing))


def fuse_branch(
    bank: PathBank, members: np.ndarray, scores: PathScores, maps: CostMaps, cfg: PlannerConfig, misalign: np.ndarray
) -> Branch:
    """Top-K inverse-cost mean of a branch; the best single path when the mean is unsafe or worse.

    ``misalign``: :func:`goal_misalignments` of the bank. Among equally cheap paths, the ones that
    turn toward the goal early win (open ground).
    """
    grid = bank.grid
    path, ok, cost, best, seen = kernels.fuse_members(
        members.astype(np.int64),
        scores.costs,
        scores.free,
        misalign,
        bank.paths_xy_m,
        bank.cells,
        maps.blocked.ravel(),
        maps.footprint_cost.ravel(),
        maps.observed.ravel(),
        grid.rows,
        grid.cols,
        float(grid.resolution_m),
        float(cfg.branch_goal_weight),
        cfg.path_points // 10,
        cfg.top_k,
        math.exp(cfg.cost_alpha),
    )
    reach = scores.free[members]
    return Branch(
        members=np.sort(members),
        path_xy_m=path,
        best_index=int(best),
        heading_rad=float(exit_headings(path, cfg.heading_from_fraction)),
        cost=float(cost),
        fused=bool(ok),
        observed_fraction=float(seen),
        reach=float(reach.max() / bank.cells.shape[1]),
        farthest_index=int(members[np.argmax(reach)]),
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
    two paths, about one sample per cell."""
    obstacle, res = maps.obstacle, float(maps.resolution_m)
    return np.array(
        [kernels.paths_separated(a, b, GAP_FRACTIONS, obstacle, res) for a, b in zip(first, second, strict=True)],
        dtype=bool,
    )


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
    return kernels.split_incoherent(
        labels.astype(np.int64),
        survivors.astype(np.int64),
        scores.exit_headings_rad,
        scores.free,
        bank.paths_xy_m,
        bank.features,
        bank.distances,
        maps.obstacle,
        float(maps.resolution_m),
        GAP_FRACTIONS,
        float(cfg.merge_angle_rad),
        int(cfg.max_branches),
        int(cfg.kmeans_iterations),
        bool(cfg.merge_requires_free_gap),
    )
