"""What the live view shows of one perception cycle: compact plan polylines and JPEG camera / BEV frames.

Paths go to the browser as robot-frame polylines ``[x_right_m, y_forward_m]`` rounded to centimetres and
thinned to every few points, so a plan message with every candidate stays a few kilobytes.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from genie.geometry.bev import BevMap, BevProjector
from genie.viz.overlay import draw_bev, draw_image_overlay, mask_overlay

FRAME_CAMERA = 1
FRAME_BEV = 2


def polyline(xy: np.ndarray | None, step: int = 4) -> list[list[float]] | None:
    if xy is None or len(xy) == 0:
        return None
    pts = np.asarray(xy, float)
    keep = pts[::step]
    if len(pts) > 1 and not np.array_equal(keep[-1], pts[-1]):
        keep = np.vstack([keep, pts[-1]])
    return np.round(keep, 2).tolist()


def plan_message(
    t: float,
    plan: Any,
    goal_xy_m: tuple[float, float] | None,
    max_candidates: int = 60,
    route_enu: np.ndarray | None = None,
) -> dict:
    """``route_enu``: the route to the checkpoint in the mission's ENU frame (the map draws it)."""
    msg: dict[str, Any] = {
        "type": "plan",
        "t": round(t, 2),
        "status": None,
        "candidates": [],
        "branches": [],
        "chosen": None,
        "goal_xy_m": None if goal_xy_m is None else [round(v, 2) for v in goal_xy_m],
        "route": polyline(route_enu, step=2),
    }
    if plan is None:
        return msg
    msg["status"] = plan.status
    msg["candidates"] = [polyline(c, step=8) for c in plan.free_candidates(max_candidates)]
    msg["branches"] = [polyline(b.path_xy_m) for b in getattr(plan, "branches", [])]
    if plan.ok:
        msg["chosen"] = polyline(plan.path_xy_m)
    return msg


def camera_jpeg(
    rgb: np.ndarray, traversability: np.ndarray, projector: BevProjector, plan: Any, quality: int = 70
) -> bytes:
    w, h = projector.camera.width, projector.camera.height
    scale = 2 if w < 400 else 1
    small_rgb = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA)
    small_t = cv2.resize(np.asarray(traversability, np.float32), (w, h), interpolation=cv2.INTER_AREA)
    img = (
        draw_image_overlay(small_rgb, small_t, projector, plan)
        if plan is not None
        else mask_overlay(small_rgb, small_t)
    )
    if scale != 1:
        img = cv2.resize(img, (w * scale, h * scale), interpolation=cv2.INTER_LINEAR)
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(img, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    return buf.tobytes() if ok else b""


def bev_jpeg(bev: np.ndarray, projector: BevProjector, plan: Any, quality: int = 80) -> bytes:
    img = draw_bev(BevMap(bev, projector.spec), plan if plan is not None and plan.ok else None)
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(img, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    return buf.tobytes() if ok else b""
