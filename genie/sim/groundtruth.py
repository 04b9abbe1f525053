"""Ground-truth traversability for rendered frames, as the paper labels it, and the ground-truth BEV.

The label marks only ground that is *directly reachable* from the robot: a pixel is positive when its
first hit is drivable ground, that ground is connected to the robot's own footprint over drivable,
obstacle-free ground (4-connected, within ``radius_m``), and the pixel belongs to the image region
connected to the bottom centre of the frame. Ground seen behind a wall, across a grass strip or past a
barrier is therefore negative even where its surface is pavement.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from genie.geometry.camera import CameraModel
from genie.geometry.grid import GridSpec
from genie.geometry.mount import CameraMount
from genie.sim.render import GROUND, Frame
from genie.sim.world import World

DEFAULT_RADIUS_M = 30.0


def _lookup(mask: np.ndarray, iy0: int, ix0: int, world: World, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    ok = np.isfinite(x) & np.isfinite(y)
    out = np.zeros(x.shape, bool)
    iy = np.floor((np.where(ok, y, 0) - world.y0) / world.resolution_m).astype(np.int64) - iy0
    ix = np.floor((np.where(ok, x, 0) - world.x0) / world.resolution_m).astype(np.int64) - ix0
    ok &= (iy >= 0) & (iy < mask.shape[0]) & (ix >= 0) & (ix < mask.shape[1])
    out[ok] = mask[iy[ok], ix[ok]] > 0
    return out


def traversability_mask(world: World, frame: Frame, radius_m: float = DEFAULT_RADIUS_M) -> np.ndarray:
    """(H, W) uint8, 255 on directly reachable drivable ground, 0 elsewhere."""
    x, y, _yaw = frame.pose
    reach, iy0, ix0 = world.reachable_window(x, y, radius_m, frame.t)
    gx, gy = frame.ground_xy[..., 0], frame.ground_xy[..., 1]
    cand = (frame.kind == GROUND) & _lookup(reach, iy0, ix0, world, gx, gy)
    cand_u8 = cand.astype(np.uint8)
    _n, labels = cv2.connectedComponents(cand_u8, connectivity=4)
    h, w = cand.shape
    strip = labels[h - 3 :, int(w * 0.4) : int(w * 0.6) + 1]
    ids = np.unique(strip[strip > 0])
    if len(ids) == 0:
        return np.zeros((h, w), np.uint8)
    return (np.isin(labels, ids) * 255).astype(np.uint8)


def groundtruth_bev(
    world: World,
    x: float,
    y: float,
    yaw: float,
    t: float = 0.0,
    spec: GridSpec | None = None,
    camera: CameraModel | None = None,
    mount: CameraMount | None = None,
    radius_m: float | None = None,
) -> np.ndarray:
    """(rows, cols) float32 BEV in :mod:`genie.geometry.grid`'s convention: 1 reachable drivable, 0 not.

    With a camera and mount, cells outside its field of view are NaN (what a BEV built from that
    camera could observe at best); otherwise every cell is labelled.
    """
    spec = spec or GridSpec()
    rr, cc = np.mgrid[0 : spec.rows, 0 : spec.cols]
    xr, yf = spec.cell_to_xy(rr, cc)
    c, s = math.cos(yaw), math.sin(yaw)
    wx = x + c * yf + s * xr
    wy = y + s * yf - c * xr
    reach_r = radius_m or max(spec.forward_extent_m, spec.cols * spec.resolution_m / 2) * 1.5 + 2
    reach, iy0, ix0 = world.reachable_window(x, y, reach_r, t)
    out = _lookup(reach, iy0, ix0, world, wx, wy).astype(np.float32)
    if camera is not None and mount is not None:
        ground = np.stack([yf.ravel(), -xr.ravel(), np.zeros(xr.size)], axis=1)
        _uv, valid = camera.project(mount.robot_to_camera(ground))
        out[~valid.reshape(out.shape)] = np.nan
    return out
