"""The region: only ground connected to the seed counts (the label is "ground directly reachable from the
robot"), closed and with its small holes filled, so texture speckle does not read as obstacles."""

from __future__ import annotations

import cv2
import numpy as np

from genie.perception.classical.config import ClassicalConfig


def grow_region(cand: np.ndarray, seed: np.ndarray, c: ClassicalConfig) -> np.ndarray:
    """uint8 mask of the candidate pixels 4-connected to the seed, closed and with small holes filled."""
    _, labels = cv2.connectedComponents(cand, connectivity=4)
    keep = np.unique(labels[seed & (cand > 0)])
    region = np.isin(labels, keep[keep > 0]).astype(np.uint8)
    if c.close_px > 1:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (c.close_px, c.close_px))
        region = cv2.morphologyEx(region, cv2.MORPH_CLOSE, k)
    if c.hole_frac > 0:
        region = fill_small_holes(region, c.hole_frac)
    return region


def holes(region: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Components of the non-region (4-connected): (labels, stats, is_hole per label). A hole is one
    the region encloses: it touches no image border. Label 0 is the region itself, never a hole."""
    _n, labels, stats, _ = cv2.connectedComponentsWithStats((region == 0).astype(np.uint8), connectivity=4)
    h, w = region.shape
    x, y, bw, bh = (stats[:, i] for i in range(4))
    hole = ~((x == 0) | (y == 0) | (x + bw == w) | (y + bh == h))
    hole[0] = False
    return labels, stats, hole


def fill_small_holes(region: np.ndarray, hole_frac: float) -> np.ndarray:
    labels, stats, hole = holes(region)
    fill = hole & (stats[:, cv2.CC_STAT_AREA] < hole_frac * region.size)
    return np.where(fill[labels], 1, region).astype(np.uint8) if fill.any() else region
