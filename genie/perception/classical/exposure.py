"""Pixels the camera left nothing to judge by: too dark, clipped by over-exposure, or washed out by a low
sun's bloom. Outside the region they are unknown (NaN), not obstacles: the map leaves them unobserved
instead of seeing a wall where the light failed."""

from __future__ import annotations

import cv2
import numpy as np

from genie.perception.classical.config import ClassicalConfig


def blurred_light(lab: np.ndarray, c: ClassicalConfig) -> np.ndarray:
    """Blurred lightness: what the dark, clipped and sun-washed tests judge (one blur per frame)."""
    return cv2.GaussianBlur(lab[..., 0], (0, 0), c.light_sigma_px)


def blank_unexposed(sim: np.ndarray, light: np.ndarray, seed: np.ndarray, c: ClassicalConfig) -> None:
    """Set ``sim`` to NaN, in place, off the seed where the pixel is too dark, clipped or sun-washed."""
    if c.dark_l > 0:
        sim[(light < c.dark_l) & ~seed] = np.nan
    if c.glare_l > 0:
        # clipped by the sun (a path toward a low sun, glare): no colour left to judge
        clipped = light >= c.glare_l
        sim[clipped & ~seed] = np.nan
        if c.sun_radius > 0:
            sim[sun_washed(light, clipped, seed, c) & ~seed] = np.nan


def sun_washed(light: np.ndarray, clipped: np.ndarray, seed: np.ndarray, c: ClassicalConfig) -> np.ndarray:
    """Pixels washed out by the sun's bloom: near a clipped sun in the upper image and much brighter
    than the ground under the robot. The bloom adds a bright yellow haze, so the path toward a low
    sun no longer looks like the path under the robot; that is unknown ground, not an obstacle."""
    h, w = light.shape
    upper = clipped.copy()
    upper[int(c.sun_sky * h) :] = False  # the sun is in the sky: the upper part of the frame
    n, _labels, stats, cents = cv2.connectedComponentsWithStats(upper.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros_like(clipped)
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    if stats[k, cv2.CC_STAT_AREA] < c.sun_min_area * h * w:
        return np.zeros_like(clipped)  # a few white pixels, no sun
    sx, sy = cents[k]
    yy, xx = np.mgrid[0:h, 0:w]
    near = (xx - sx) ** 2 + (yy - sy) ** 2 < (c.sun_radius * w) ** 2
    return near & (light > float(np.median(light[seed])) + c.sun_dl)


def join_clipped(region: np.ndarray, clipped: np.ndarray, c: ClassicalConfig) -> np.ndarray:
    """Over-exposed blobs mostly surrounded by the region join it: the robot's own lamp clipping a pale
    sidewalk is still sidewalk. Clipped ground that runs into clipped sky (a path toward a low sun)
    borders mostly non-region pixels and stays out (and unknown)."""
    # grown first: the blob's fringe (blurred features, texture) is neither clipped nor like the seed
    k = max(3, round(c.clip_grow * clipped.shape[1]) | 1)
    clipped = cv2.dilate(clipped.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))) > 0
    n, labels = cv2.connectedComponents((clipped & (region == 0)).astype(np.uint8), connectivity=4)
    if n <= 1:
        return region
    grown = cv2.dilate(labels.astype(np.float32), np.ones((3, 3), np.uint8)).astype(np.int64)
    ring = (labels == 0) & (grown > 0)
    inside = np.bincount(grown[ring], weights=region[ring].astype(np.float64), minlength=n)
    total = np.bincount(grown[ring], minlength=n)
    join = inside / np.maximum(total, 1) > c.clip_join_share
    join[0] = False
    return np.where(join[labels], 1, region).astype(np.uint8)
