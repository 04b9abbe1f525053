"""Zebra crossings: paint and asphalt alternate, so neither looks like the seed for long, yet the whole
crossing is the way across. Its stripe texture is found directly and joins the region where it touches it."""

from __future__ import annotations

import cv2
import numpy as np

from genie.perception.classical.config import ClassicalConfig


def zebra_mask(lab: np.ndarray, c: ClassicalConfig) -> np.ndarray:
    """Pixels of zebra-crossing texture: neutral colours alternating bright and dark along the row,
    tested at several window widths, ``zebra_scales`` (stripes near the camera are wider than far ones)."""
    light = cv2.GaussianBlur(lab[..., 0], (0, 0), c.zebra_sigma_px)
    chroma = np.hypot(lab[..., 1] - 128.0, lab[..., 2] - 128.0)
    found = np.zeros(light.shape, np.uint8)
    for scale in c.zebra_scales:
        k = max(c.zebra_min_window_px, round(c.zebra_window * scale * lab.shape[1]) | 1)
        row = np.ones((1, k), np.uint8)
        hi, lo = cv2.dilate(light, row), cv2.erode(light, row)
        share = cv2.blur((light > (hi + lo) / 2).astype(np.float32), (k, 1))
        neutral = cv2.blur((chroma < c.zebra_chroma_max).astype(np.float32), (k, c.zebra_neutral_rows_px))
        neutral = neutral > c.zebra_neutral_share
        alternate = (share > c.zebra_share_min) & (share < c.zebra_share_max)
        m = (hi - lo > c.zebra_contrast) & alternate & neutral & (hi > c.zebra_paint_l) & (lo < c.zebra_asphalt_l)
        # only between stripes: paint within half a window on *both* sides (not the road past the last)
        paint = ((light > (hi + lo) / 2) & (light > c.zebra_paint_l)).astype(np.uint8)
        h = k // 2 + 1
        left = cv2.dilate(paint, np.ones((1, h), np.uint8), anchor=(h - 1, 0))
        right = cv2.dilate(paint, np.ones((1, h), np.uint8), anchor=(0, 0))
        # at the robot's feet a stripe may run out of the image: there the border stands in for it
        near = round(c.zebra_near * light.shape[0])
        if near > 0:
            left[-near:, :h] = 1
            right[-near:, -h:] = 1
        found |= (m & (left > 0) & (right > 0)).astype(np.uint8)
    k = max(c.zebra_min_window_px, round(c.zebra_window * lab.shape[1]) | 1)
    close = cv2.getStructuringElement(cv2.MORPH_RECT, (k, c.zebra_close_rows_px))
    found = cv2.morphologyEx(found, cv2.MORPH_CLOSE, close)
    _n, labels, stats, _ = cv2.connectedComponentsWithStats(found, connectivity=8)
    # a crossing seen from the kerb is a wide band: drop specks and tall narrow things (poles, windows)
    big = stats[:, cv2.CC_STAT_AREA] >= c.zebra_min_area * found.size
    ok = big & (stats[:, cv2.CC_STAT_WIDTH] >= stats[:, cv2.CC_STAT_HEIGHT] * c.zebra_min_aspect)
    ok[0] = False
    return ok[labels]


def bridge_kerb_gaps(zebra: np.ndarray, cand: np.ndarray, c: ClassicalConfig) -> np.ndarray:
    """``zebra`` grown over the asphalt between a kerb and the stripes: a short vertical gap (``zebra_bridge``
    of the height) with crossing on one side and ground (``cand``, or the robot below the image) on the other."""
    g = round(c.zebra_bridge * cand.shape[0])
    if g > 1:
        col, z = np.ones((g, 1), np.uint8), zebra.astype(np.uint8)
        ground = np.vstack([cand, np.ones((g, cand.shape[1]), np.uint8)])  # the robot stands below the image
        ground_below = cv2.dilate(ground, col, anchor=(0, 0))[: cand.shape[0]] > 0
        ground_above = cv2.dilate(cand, col, anchor=(0, g - 1)) > 0
        zebra_above = cv2.dilate(z, col, anchor=(0, g - 1)) > 0
        zebra_below = cv2.dilate(z, col, anchor=(0, 0)) > 0
        zebra = zebra | (zebra_above & ground_below) | (zebra_below & ground_above)
    return zebra
