"""Pictures of one planning cycle: the camera image with the mask and paths, and the BEV map.

Used by ``genie demo`` and by anything that streams overlays; pure drawing (OpenCV), no I/O.
Colours are BGR tuples as OpenCV wants them; images in and out are RGB uint8.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from genie.geometry.bev import BevMap, BevProjector
from genie.planning import Plan

CANDIDATE = (150, 150, 150)
SURVIVOR = (80, 200, 230)
BRANCH = (230, 120, 40)
CHOSEN = (40, 40, 235)
GOAL = (60, 200, 60)
MASK = np.array([60, 220, 60], np.float32)  # RGB tint of traversable pixels
UNOBSERVED = (70, 70, 70)


def mask_overlay(rgb: np.ndarray, traversability: np.ndarray, alpha: float = 0.45) -> np.ndarray:
    """Tint the image green in proportion to traversability."""
    t = np.nan_to_num(traversability, nan=0.0)[..., None].astype(np.float32) * alpha
    return (rgb.astype(np.float32) * (1 - t) + MASK * t).clip(0, 255).astype(np.uint8)


def draw_image_overlay(rgb: np.ndarray, traversability: np.ndarray, projector: BevProjector, plan: Plan) -> np.ndarray:
    """The camera view: mask, surviving candidates, fused branches and the chosen path."""
    bgr = cv2.cvtColor(mask_overlay(rgb, traversability), cv2.COLOR_RGB2BGR)
    thick = max(1, round(min(bgr.shape[:2]) / 256))
    for i in plan.survivors:
        for line in projector.image_polylines(plan.candidates_xy_m[i, : plan.free_points[i]]):
            cv2.polylines(bgr, [line], False, SURVIVOR, 1, cv2.LINE_AA)
    for k, branch in enumerate(plan.branches):
        colour, width = (CHOSEN, 3 * thick) if k == plan.chosen_branch else (BRANCH, 2 * thick)
        for line in projector.image_polylines(branch.path_xy_m):
            cv2.polylines(bgr, [line], False, colour, width, cv2.LINE_AA)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def _to_px(xy: np.ndarray, bev: BevMap, scale: int) -> np.ndarray:
    r, c = bev.grid.xy_to_cell(xy[..., 0], xy[..., 1])
    return np.rint(np.stack([(c + 0.5) * scale, (r + 0.5) * scale], axis=-1)).astype(np.int32)


def draw_bev(bev: BevMap, plan: Plan | None, scale: int = 2) -> np.ndarray:
    """The BEV raster (traversability colour map, grey = unobserved) with the planning stages drawn in."""
    t = np.nan_to_num(bev.values, nan=0.0)
    colour = cv2.applyColorMap((t * 255).astype(np.uint8), cv2.COLORMAP_VIRIDIS)
    colour[~np.isfinite(bev.values)] = UNOBSERVED
    img = cv2.resize(colour, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    if plan is not None:
        for i in plan.survivors:
            pts = _to_px(plan.candidates_xy_m[i, : plan.free_points[i]], bev, scale)
            cv2.polylines(img, [pts], False, SURVIVOR, 1, cv2.LINE_AA)
        for k, branch in enumerate(plan.branches):
            colour_k, width = (CHOSEN, 3) if k == plan.chosen_branch else (BRANCH, 2)
            cv2.polylines(img, [_to_px(branch.path_xy_m, bev, scale)], False, colour_k, width, cv2.LINE_AA)
        origin = _to_px(np.zeros(2), bev, scale)
        reach = 0.25 * bev.grid.forward_extent_m
        b = plan.goal_bearing_rad
        tip = _to_px(np.array([reach * math.sin(b), reach * math.cos(b)]), bev, scale)
        cv2.arrowedLine(img, tuple(int(v) for v in origin), tuple(int(v) for v in tip), GOAL, 2, cv2.LINE_AA, 0, 0.15)
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def caption(img: np.ndarray, lines: list[str]) -> np.ndarray:
    """Write a few lines of text on a dark band above an RGB image."""
    band = np.full((22 * len(lines) + 8, img.shape[1], 3), 25, np.uint8)
    for i, text in enumerate(lines):
        cv2.putText(band, text, (8, 20 + 22 * i), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (235, 235, 235), 1, cv2.LINE_AA)
    return np.concatenate([band, img], axis=0)


def side_by_side(left: np.ndarray, right: np.ndarray, gap: int = 8) -> np.ndarray:
    """Two RGB panels next to each other, top-aligned, on a dark background."""
    h = max(left.shape[0], right.shape[0])
    out = np.full((h, left.shape[1] + gap + right.shape[1], 3), 25, np.uint8)
    out[: left.shape[0], : left.shape[1]] = left
    out[: right.shape[0], left.shape[1] + gap :] = right
    return out
