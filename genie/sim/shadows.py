"""Obstacle shadows on the ground for a sun direction, as one raster the renderer darkens the ground with.

Each obstacle is swept from its base to its top along the sun's direction and filled, then the raster
is blurred over about 0.12 m so that shadow edges are soft whatever the world's resolution.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from genie.sim.world import World, box_corners


def cast_shadows(world: World, sun_azimuth_rad: float, sun_elevation_rad: float, strength: float = 1.0) -> np.ndarray:
    """Shadow raster (uint8 0..255) for a sun direction (azimuth as ENU yaw, elevation above the horizon)."""
    out = np.zeros(world.shape, np.uint8)
    if sun_elevation_rad <= math.radians(2) or strength <= 0:
        return out
    k = 1.0 / world.resolution_m
    away = np.array([-math.cos(sun_azimuth_rad), -math.sin(sun_azimuth_rad)])
    per_m = min(1.0 / math.tan(sun_elevation_rad), 8.0)
    val = int(255 * min(1.0, strength))

    def px(pts: np.ndarray) -> np.ndarray:
        return np.rint(np.stack([(pts[:, 0] - world.x0) * k, (pts[:, 1] - world.y0) * k], 1)).astype(np.int32)

    for x, y, r, z0, h in world.cylinders.data:
        a = np.array([x, y]) + away * per_m * z0
        b = np.array([x, y]) + away * per_m * (z0 + h)
        p = px(np.vstack([a, b]))
        cv2.line(out, tuple(p[0]), tuple(p[1]), val, max(1, round(2 * r * k)))
    for x, y, hl, hw, yaw, z0, h in world.boxes.data:
        base = box_corners(x, y, hl, hw, yaw)
        pts = np.vstack([base + away * per_m * z0, base + away * per_m * (z0 + h)])
        cv2.fillConvexPoly(out, cv2.convexHull(px(pts).reshape(-1, 1, 2)), val)
    for x, y, z, r in world.spheres.data:
        c = np.array([x, y]) + away * per_m * z
        p = px(c[None])[0]
        ax = (max(1, round(r * k * (1 + 0.5 * min(per_m, 3)))), max(1, round(r * k)))
        cv2.ellipse(out, tuple(p), ax, math.degrees(math.atan2(away[1], away[0])), 0, 360, int(val * 0.85), -1)
    return cv2.GaussianBlur(out, (0, 0), 0.12 * k)
