"""Which path of a plan the robot follows: the plan's own, a full branch instead of a stub, or a creep
along the free start of the best candidate when no whole path is free."""

from __future__ import annotations

import math

import numpy as np

from genie.navigation.config import PathChoiceConfig
from genie.planning import Plan


def path_length(path: np.ndarray | None) -> float:
    if path is None or len(path) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def _end_bearing_error(path: np.ndarray, goal_bearing_rad: float) -> float:
    end = path[-1]
    return abs(math.atan2(float(end[0]), float(end[1])) - goal_bearing_rad)


def prefer_full_branch(plan: Plan, horizon_m: float, cfg: PathChoiceConfig | None = None) -> np.ndarray:
    """The path to follow: the plan's, unless it is a stub cut short by an obstacle or a remembered dead
    end while another branch runs the whole window roughly toward the goal (the planner's angular
    selection alone happily picks a 3 m stub that points at the goal: a local minimum in the making)."""
    cfg = cfg or PathChoiceConfig()
    chosen = plan.path_xy_m
    if chosen is None or path_length(chosen) >= cfg.stub_fraction * horizon_m:
        return chosen
    best, best_err = None, math.inf
    for b in plan.branches:
        if path_length(b.path_xy_m) < cfg.full_fraction * horizon_m:
            continue
        err = _end_bearing_error(b.path_xy_m, plan.goal_bearing_rad)
        if err < cfg.max_goal_angle_rad and err < best_err:
            best, best_err = b.path_xy_m, err
    return chosen if best is None else best


def fallback_path(plan: Plan, cfg: PathChoiceConfig | None = None) -> np.ndarray | None:
    """When no whole path is free (myopic perception sees a metre or two), the free beginning of the
    candidate that gets furthest toward the goal, or None. Followed slowly: the speed limit is the free
    distance, and the collision guard still watches every frame."""
    cfg = cfg or PathChoiceConfig()
    cands, free = plan.candidates_xy_m, plan.free_points
    if cands is None or free is None or len(cands) == 0:
        return None
    best, best_score = None, -math.inf
    for i in np.flatnonzero(free >= 2):
        part = cands[i, : int(free[i])]
        length = path_length(part)
        if length < cfg.creep_min_free_m:
            continue
        err = _end_bearing_error(part, plan.goal_bearing_rad)
        score = min(length, cfg.creep_max_length_m) - cfg.creep_goal_weight_m * err
        if score > best_score:
            best, best_score = part, score
    return None if best is None else best.copy()


def path_to_follow(plan: Plan, horizon_m: float, cfg: PathChoiceConfig) -> tuple[np.ndarray | None, bool]:
    """(the robot-frame path to follow or None, whether it is a creep along a partly free candidate)."""
    follow = prefer_full_branch(plan, horizon_m, cfg) if plan.ok else None
    if follow is None and cfg.creep_when_no_path:
        follow = fallback_path(plan, cfg)
        return follow, follow is not None
    return follow, False
