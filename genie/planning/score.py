"""Scoring the whole bank on one map: rejection, cut points and costs, in one pass over the paths."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from genie.planning import kernels
from genie.planning.bank import PathBank, bearing_rad
from genie.planning.config import PlannerConfig
from genie.planning.cost import CostMaps


@dataclass(frozen=True)
class PathScores:
    costs: np.ndarray  #: (N,) inf where rejected
    free: np.ndarray  #: (N,) number of leading points whose footprint is free
    survivors: np.ndarray  #: bank indices kept
    exit_headings_rad: np.ndarray  #: (N,) where the free part of each path leads


def score_bank(bank: PathBank, maps: CostMaps, cfg: PlannerConfig) -> PathScores:
    """Cost of every bank path in one compiled pass (:func:`kernels.score_paths`).

    Each path is cut at its first blocked point; the cut part costs the maximum (e^alpha a point),
    so a path that runs free to the window's edge always beats one that stops early.
    """
    n_points = bank.cells.shape[1]
    # the robot already stands on its first centimetres: only where a path goes can block it
    free, costs, exits = kernels.score_paths(
        maps.blocked.ravel(),
        bank.cells_beyond(cfg.start_clearance_m),
        maps.footprint_cost.ravel(),
        bank.cells,
        math.ceil(cfg.min_free_fraction * n_points),
        math.exp(cfg.cost_alpha),
        bank.paths_xy_m,
        float(cfg.heading_from_fraction),
    )
    kept = np.flatnonzero(np.isfinite(costs))
    return PathScores(costs=costs, free=free, survivors=kept, exit_headings_rad=bearing_rad(exits[:, 0], exits[:, 1]))
