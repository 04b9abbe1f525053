"""The GeNIE planner (the paper's Algorithm 1) and its Table II ablations.

bank → reject paths whose footprint meets obstacles → cost Σ mean exp(α·cost) → cluster (k-means,
k by silhouette) → merge clusters that are one route → fuse each branch (top-K weighted mean) →
choose the branch that leads toward the goal. ``PlannerConfig.strategy`` swaps the last stages for
the paper's baselines; each keeps its own behaviour (see :mod:`genie.planning.selection`).

The stages live in their own modules: ``bank`` (candidate paths), ``cost`` (maps), ``score``
(rejection + cost of every path), ``fusion`` (k-means, silhouette, merging), ``routes`` (fusing,
splitting and separating branches), ``selection`` (which branch), ``plan`` (the result).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from genie.geometry.grid import GridSpec
from genie.planning import kernels
from genie.planning.bank import PathBank, bearing_rad, build_bank, default_cache_dir
from genie.planning.config import PlannerConfig
from genie.planning.cost import CostMaps, build_cost_maps
from genie.planning.fusion import angle_diff, assign_to_centres, cluster_paths, compact_labels, merge_clusters
from genie.planning.plan import Branch, Plan
from genie.planning.routes import (
    fuse_branch,
    goal_misalignments,
    mark_dead_ends,
    separated_pairs,
    single_branch,
    split_incoherent,
)
from genie.planning.score import PathScores, score_bank
from genie.planning.selection import select_angular, select_euclidean, select_kmeans_only, select_no_fusion


class Planner:
    """Plans on BEV traversability rasters; the bank is built once per grid and reused."""

    def __init__(
        self, config: PlannerConfig | None = None, cache_dir: str | Path | None = None, *, cache: bool = True
    ) -> None:
        """``cache_dir``: where built banks are kept between runs (default ``$GENIE_CACHE_DIR`` or
        ``~/.cache/genie``); ``cache=False`` builds in memory only."""
        self.config = config or PlannerConfig()
        self.cache_dir = (Path(cache_dir) if cache_dir is not None else default_cache_dir()) if cache else None
        self._banks: dict[tuple[int, int, float], PathBank] = {}

    def use_bank(self, bank: PathBank) -> None:
        """Plan with this bank on its grid (e.g. a smaller bank for a benchmark at the authors' size)."""
        g = bank.grid
        self._banks[(g.rows, g.cols, round(g.resolution_m, 12))] = bank

    def bank_for(self, grid: GridSpec) -> PathBank:
        key = (grid.rows, grid.cols, round(grid.resolution_m, 12))
        if key not in self._banks:
            self._banks[key] = build_bank(grid, self.config, self.cache_dir)
        return self._banks[key]

    # ------------------------------------------------------------------------------------------
    def plan(self, traversability_bev: np.ndarray, goal_xy_m, resolution_m: float) -> Plan:
        """One planning cycle on a BEV traversability raster; every stage's output is kept in the Plan."""
        t0 = time.perf_counter()
        trav, goal, res = _validate(traversability_bev, goal_xy_m, resolution_m)
        cfg = self.config
        grid = GridSpec.for_shape(trav.shape, res)
        bank = self.bank_for(grid)
        timings: dict[str, float] = {}
        t = _lap(timings, "bank", t0)
        goal_bearing, base = _goal_fields(cfg, bank, goal, res)

        maps = build_cost_maps(trav, res, cfg)
        t = _lap(timings, "cost_map", t)
        maps, scores, narrow = self._score(bank, trav, res, maps)
        t = _lap(timings, "score", t)
        if not maps.observed.any():
            return _no_path_plan("nothing in the map is observed", scores, base, timings, t0)
        if scores.survivors.size == 0:
            return _no_path_plan("every candidate path meets an obstacle", scores, base, timings, t0)

        goal_inside = bool(grid.contains_xy(goal[0], goal[1]))
        if cfg.strategy == "no_fusion":
            return self._no_fusion_plan(bank, scores, goal, narrow, base, timings, t0, t)

        survivors = scores.survivors
        labels, n_clusters = self._cluster(bank, scores, maps)
        t = _lap(timings, "cluster", t)
        misalign = goal_misalignments(bank, survivors, goal_bearing)
        clusters = [
            fuse_branch(bank, survivors[labels == c], scores, maps, cfg, misalign) for c in range(int(labels.max()) + 1)
        ]
        if cfg.strategy == "kmeans_only":
            branches = clusters
            t = _lap(timings, "fuse", t)
            chosen = select_kmeans_only(branches, scores.costs, survivors, goal, cfg.beta)
        else:
            branches, t = self._merge_and_fuse(bank, clusters, scores, maps, misalign, timings, t)
            chosen = self._select(branches, bank, scores, maps, goal, goal_inside)
        timings["select"] = (time.perf_counter() - t) * 1e3
        timings["total"] = (time.perf_counter() - t0) * 1e3
        status, reason = "ok", f"{len(branches)} branch(es) from {n_clusters} cluster(s)"
        if cfg.dead_end_is_no_path and not goal_inside and branches and all(b.dead_end for b in branches):
            far = max(float(np.hypot(*b.path_xy_m[-1])) for b in branches)
            status, reason = "no_path", f"dead end: every branch is closed, the farthest {far:.1f} m ahead"
        return Plan(
            status=status,
            reason=reason + (" (narrow footprint)" if narrow else ""),
            path_xy_m=branches[chosen].path_xy_m.copy() if status == "ok" else None,
            path_costs=scores.costs,
            free_points=scores.free,
            survivors=survivors,
            cluster_labels=labels,
            clusters=clusters,
            branches=branches,
            chosen_branch=chosen if status == "ok" else None,
            timings_ms=timings,
            **base,
        )

    def _score(self, bank: PathBank, trav: np.ndarray, res: float, maps: CostMaps) -> tuple[CostMaps, PathScores, bool]:
        """Reject and cost every bank path; returns (maps, scores, narrow).

        When nothing passes the rejection footprint, the bank is scored again with ``narrow_footprint_m`` (the
        robot's width, nearly no margin) to ask whether the robot itself would fit through; those maps and
        scores are used only if some path survives them, and ``narrow`` says so.
        """
        cfg = self.config
        scores = score_bank(bank, maps, cfg)
        if scores.survivors.size == 0 and 0 < cfg.narrow_footprint_m < cfg.rejection_footprint_m:
            narrow_cfg = dataclasses.replace(cfg, footprint_m=cfg.narrow_footprint_m, reject_footprint_m=0.0)
            narrow_maps = build_cost_maps(trav, res, narrow_cfg)
            narrow_scores = score_bank(bank, narrow_maps, narrow_cfg)
            if narrow_scores.survivors.size:
                return narrow_maps, narrow_scores, True
        return maps, scores, False

    def _no_fusion_plan(
        self,
        bank: PathBank,
        scores: PathScores,
        goal: np.ndarray,
        narrow: bool,
        base: dict[str, Any],
        timings: dict[str, float],
        t0: float,
        t: float,
    ) -> Plan:
        """The paper's no-fusion baseline: one bank path, no clustering, so a Plan of its own shape."""
        cfg = self.config
        idx = select_no_fusion(bank, scores.costs, scores.survivors, scores.free, goal, cfg.beta)
        branch = single_branch(bank, idx, scores, cfg)
        timings["select"] = (time.perf_counter() - t) * 1e3
        timings["total"] = (time.perf_counter() - t0) * 1e3
        return Plan(
            status="ok",
            reason="lowest cost + beta·goal distance" + (" (narrow footprint)" if narrow else ""),
            path_xy_m=branch.path_xy_m.copy(),
            path_costs=scores.costs,
            free_points=scores.free,
            survivors=scores.survivors,
            cluster_labels=np.zeros(scores.survivors.size, dtype=np.int64),
            clusters=[],
            branches=[branch],
            chosen_branch=0,
            timings_ms=timings,
            **base,
        )

    def _cluster(self, bank: PathBank, scores: PathScores, maps: CostMaps) -> tuple[np.ndarray, int]:
        """k-means labels for every survivor and the k that was chosen.

        k-means runs on at most ``max_cluster_paths`` of the cheapest survivors, since open ground can
        leave the whole bank free; every other survivor then joins its nearest cluster centre. All
        strategies but kmeans_only then split clusters whose paths are not one coherent route.
        """
        cfg = self.config
        costs, survivors = scores.costs, scores.survivors
        sample = survivors
        if survivors.size > cfg.max_cluster_paths:
            sample = np.sort(survivors[np.argsort(costs[survivors], kind="stable")[: cfg.max_cluster_paths]])
        clustering = cluster_paths(
            bank.features[sample],
            bank.distances,
            cfg.max_clusters,
            cfg.kmeans_iterations,
            cfg.k1_inertia_weight,
            n_init=cfg.kmeans_inits,
            index=sample,
        )
        labels = clustering.labels
        if sample is not survivors:
            labels = compact_labels(assign_to_centres(bank.features[survivors], bank.features[sample], labels))
        if cfg.strategy != "kmeans_only":
            labels = split_incoherent(labels, survivors, bank, scores, maps, cfg)
        return labels, clustering.k

    def _merge_and_fuse(
        self,
        bank: PathBank,
        clusters: list[Branch],
        scores: PathScores,
        maps: CostMaps,
        misalign: np.ndarray,
        timings: dict[str, float],
        t: float,
    ) -> tuple[list[Branch], float]:
        """Merge clusters that are one route and fuse each merged group into a branch.

        A group of one cluster is that cluster's branch (fusing the same members again gives the same
        path). Laps "merge" and "fuse" into ``timings``; returns the branches and the time of the last lap.
        """
        cfg = self.config
        headings = np.array([b.heading_rad for b in clusters])
        separated = np.zeros((len(clusters),) * 2, bool)
        if cfg.merge_requires_free_gap:
            # only pairs close enough in heading to merge need the (costlier) obstacle test
            i, j = np.triu_indices(len(clusters), 1)
            near = angle_diff(headings[i], headings[j]) < cfg.merge_angle_rad
            i, j = i[near], j[near]
            blocked = separated_pairs([clusters[k].path_xy_m for k in i], [clusters[k].path_xy_m for k in j], maps)
            separated[i, j] = separated[j, i] = blocked
        groups = merge_clusters(headings, cfg.merge_angle_rad, separated)
        t = _lap(timings, "merge", t)
        branches = [
            copy.copy(clusters[g[0]])
            if len(g) == 1
            else fuse_branch(bank, np.concatenate([clusters[i].members for i in g]), scores, maps, cfg, misalign)
            for g in groups
        ]
        t = _lap(timings, "fuse", t)
        return branches, t

    def _select(
        self,
        branches: list[Branch],
        bank: PathBank,
        scores: PathScores,
        maps: CostMaps,
        goal: np.ndarray,
        goal_inside: bool,
    ) -> int:
        """Index of the branch to drive: nearest end to the goal (euclidean) or best heading (fusion)."""
        cfg = self.config
        if cfg.strategy == "euclidean":
            return select_euclidean(branches, goal)
        if cfg.avoid_dead_ends:
            mark_dead_ends(branches, bank, scores, maps)
        return select_angular(branches, goal, goal_inside, cfg.min_observed_fraction, cfg.avoid_dead_ends)


def _goal_fields(cfg: PlannerConfig, bank: PathBank, goal: np.ndarray, res: float) -> tuple[float, dict[str, Any]]:
    """The goal's bearing and the Plan fields every outcome shares, ``no_path`` included."""
    goal_bearing = float(bearing_rad(goal[0], goal[1]))
    goal_dist = float(math.hypot(goal[0], goal[1]))
    turn = 0
    if abs(goal_bearing) > cfg.turn_in_place_bearing_rad:
        turn = -1 if goal_bearing > 0 else 1  # bearing + is right; angular + is left
    base = dict(
        strategy=cfg.strategy,
        goal_xy_m=(float(goal[0]), float(goal[1])),
        goal_bearing_rad=goal_bearing,
        goal_distance_m=goal_dist,
        turn_in_place=turn,
        candidates_xy_m=bank.paths_xy_m,
        resolution_m=res,
    )
    return goal_bearing, base


def _no_path_plan(reason: str, scores: PathScores, base: dict[str, Any], timings: dict[str, float], t0: float) -> Plan:
    """A Plan with no path that still carries the scores, so callers can show why nothing passed."""
    timings["total"] = (time.perf_counter() - t0) * 1e3
    return Plan(
        status="no_path",
        reason=reason,
        path_xy_m=None,
        path_costs=scores.costs,
        free_points=scores.free,
        survivors=scores.survivors,
        cluster_labels=np.zeros(0, dtype=np.int64),
        clusters=[],
        branches=[],
        chosen_branch=None,
        timings_ms=timings,
        **base,
    )


def _lap(timings: dict[str, float], name: str, since: float) -> float:
    now = time.perf_counter()
    timings[name] = (now - since) * 1e3
    return now


def _validate(trav, goal_xy_m, resolution_m) -> tuple[np.ndarray, np.ndarray, float]:
    if not isinstance(trav, np.ndarray):
        raise ValueError(f"traversability_bev must be a numpy array, got {type(trav).__name__}")
    if trav.ndim != 2:
        raise ValueError(f"traversability_bev must be 2-D (rows, cols), got shape {trav.shape}")
    if not np.issubdtype(trav.dtype, np.floating):
        raise ValueError(f"traversability_bev must be float in [0, 1] with NaN = unobserved, got dtype {trav.dtype}")
    if min(trav.shape) < 8:
        raise ValueError(f"traversability_bev is too small to plan on: shape {trav.shape}")
    # one pass: unobserved marks to NaN, clipping, and the inf / range checks (float16 widened first)
    src = trav if trav.dtype in (np.float32, np.float64) else trav.astype(np.float64)
    trav, has_inf, top = kernels.clean_bev(np.ascontiguousarray(src))
    if has_inf:
        raise ValueError("traversability_bev must not hold inf (NaN marks unobserved cells)")
    if top > 1.0 + 1e-3:
        raise ValueError(f"traversability_bev values must lie in [0, 1] (NaN = unobserved), got a maximum of {top:g}")
    try:
        goal = np.asarray(goal_xy_m, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"goal_xy_m must be two finite numbers (x_right_m, y_forward_m), got {goal_xy_m!r}") from None
    if goal.shape != (2,) or not np.isfinite(goal).all():
        raise ValueError(f"goal_xy_m must be two finite numbers (x_right_m, y_forward_m), got {goal_xy_m!r}")
    try:
        res = float(resolution_m)
    except (TypeError, ValueError):
        raise ValueError(f"resolution_m must be a positive number, got {resolution_m!r}") from None
    if not (math.isfinite(res) and res > 0):
        raise ValueError(f"resolution_m must be a positive number, got {resolution_m!r}")
    return trav, goal, res
