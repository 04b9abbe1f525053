"""From a BEV traversability raster to the per-cell maps the path scorer gathers from.

Everything here is whole-map array work (distance transform, Gaussian blur, box filters), so
scoring every path of the bank is one gather per map instead of a loop per path and point.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from genie.planning import kernels
from genie.planning.config import PlannerConfig


@dataclass(frozen=True)
class CostMaps:
    cost: np.ndarray  #: (H, W) float32 cost in [0, 1] after unknown filling and smoothing
    observed: np.ndarray  #: (H, W) bool, cells with a traversability value
    footprint_cost: np.ndarray  #: (H, W) float32 mean of exp(alpha·cost) over the footprint at each cell
    blocked_fraction: np.ndarray  #: (H, W) float32 share of obstacle cells in the rejection footprint
    obstacle: np.ndarray  #: (H, W) bool, cells with (smoothed) cost >= obstacle_cost
    blocked: np.ndarray  #: (H, W) bool, a rejection footprint centred here has too many obstacle cells
    footprint_cells: int  #: side of the square cost footprint in cells (odd)
    resolution_m: float


def footprint_cells(footprint_m: float, resolution_m: float) -> int:
    """Footprint side in cells for this resolution: metres are the truth (defect 5), odd to centre it."""
    n = max(1, round(footprint_m / resolution_m))
    return n if n % 2 == 1 else n + 1


def fill_unknown(cost: np.ndarray, observed: np.ndarray, prior: float, decay_cells: float) -> np.ndarray:
    """Unobserved cells: the nearest observed cost, fading to ``prior`` with distance.

    A corridor that runs on past the camera's view stays cheap and the space behind a wall stays
    expensive for a little while, instead of every unseen cell costing the same (defect 6).
    """
    unknown = ~observed
    if not unknown.any():
        return cost.copy()
    if decay_cells <= 0 or not observed.any():
        out = cost.copy()
        out[unknown] = prior
        return out
    # OpenCV's labelled transform is the 5×5-mask approximation (within ~0.1 cell), plenty here
    dist, labels = cv2.distanceTransformWithLabels(
        unknown.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5, labelType=cv2.DIST_LABEL_PIXEL
    )
    return kernels.fill_from_nearest(cost, observed, dist, labels, np.float32(prior), np.float32(-1.0 / decay_cells))


def build_cost_maps(traversability: np.ndarray, resolution_m: float, config: PlannerConfig) -> CostMaps:
    cost, observed = kernels.cost_from_bev(np.ascontiguousarray(traversability, dtype=np.float32))
    cost = fill_unknown(cost, observed, config.unknown_cost, config.unknown_decay_m / resolution_m)
    k = config.smoothing_kernel
    if k and k > 1:
        k = k if k % 2 == 1 else k + 1
        cost = cv2.GaussianBlur(cost, (k, k), 0, borderType=cv2.BORDER_REPLICATE)
    # the test reads the smoothed cost: on the raw cost (even keeping only blobs of 2 × 2 cells or more)
    # the isolated wrong pixels and the thin curb lines of a real segmentation closed most real maps
    obstacle = cost >= config.obstacle_cost
    f = footprint_cells(config.footprint_m, resolution_m)
    fr = footprint_cells(config.rejection_footprint_m, resolution_m)
    pad = max(f, fr) // 2
    # outside the window (e.g. behind the robot) nothing is known: pad with the prior
    padded = cv2.copyMakeBorder(cost, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=config.unknown_cost)
    exp_cost = cv2.exp(padded * np.float32(config.cost_alpha))
    blocked = (padded >= config.obstacle_cost).astype(np.float32)
    fp_cost = cv2.boxFilter(exp_cost, -1, (f, f), normalize=True, borderType=cv2.BORDER_REPLICATE)
    fp_blocked = cv2.boxFilter(blocked, -1, (fr, fr), normalize=True, borderType=cv2.BORDER_REPLICATE)
    crop = (slice(pad, pad + cost.shape[0]), slice(pad, pad + cost.shape[1]))
    blocked_fraction = np.ascontiguousarray(fp_blocked[crop])
    return CostMaps(
        cost=cost,
        observed=observed,
        footprint_cost=np.ascontiguousarray(fp_cost[crop]),
        blocked_fraction=blocked_fraction,
        blocked=blocked_fraction >= config.max_blocked_fraction,
        obstacle=obstacle,
        footprint_cells=f,
        resolution_m=float(resolution_m),
    )
