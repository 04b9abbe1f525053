"""Checkerboard calibration of a pinhole or fisheye camera (library side of ``genie calibrate``).

Corners come from ``cv2.findChessboardCorners`` refined by ``cv2.cornerSubPix``; the model is
fitted by ``cv2.calibrateCamera`` (pinhole, k1 k2 p1 p2 k3) or ``cv2.fisheye.calibrate``
(Kannala-Brandt k1..k4, skew fixed at 0, extrinsics recomputed every iteration).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import cv2
import numpy as np

from genie.geometry.camera import CameraModel, FisheyeCamera, PinholeCamera

#: fewer views leave focal length and distortion poorly constrained (OpenCV itself needs ≥ 3 for
#: a full pinhole fit with a free principal point)
MIN_IMAGES = 3


class CheckerboardCalibrationError(RuntimeError):
    """OpenCV could not fit the model to the detected corners."""


@dataclass
class CalibrationResult:
    """A fitted camera and how well it explains the detected corners."""

    camera: CameraModel
    rms_px: float
    per_image_rms_px: list[float]
    used_images: int
    rejected: list[int] = field(default_factory=list)


def board_points(board: tuple[int, int], square_m: float) -> np.ndarray:
    """(cols·rows, 3) inner-corner positions on the board plane, in the order OpenCV detects them."""
    cols, rows = board
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2)
    pts = np.zeros((cols * rows, 3), np.float64)
    pts[:, :2] = grid * square_m
    return pts


def _gray(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY)
    elif img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    elif img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    elif img.ndim != 2:
        raise ValueError(f"images must be H×W, H×W×1, H×W×3 or H×W×4 arrays, got shape {img.shape}")
    if img.dtype != np.uint8:
        scale = 255.0 if img.dtype.kind == "f" and float(np.nanmax(img, initial=0.0)) <= 1.0 else 1.0
        img = np.clip(np.nan_to_num(img.astype(np.float64) * scale), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(img)


def find_corners(gray: np.ndarray, board: tuple[int, int]) -> np.ndarray | None:
    """Sub-pixel inner corners (N, 1, 2) float32, or None when the whole board is not found."""
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(gray, board, flags=flags)
    if not found or corners is None:
        return None
    # the refinement window must stay inside one square or it locks onto a neighbouring corner
    pts = corners.reshape(board[1], board[0], 2)
    spacing = min(
        float(np.linalg.norm(np.diff(pts, axis=0), axis=-1).min()),
        float(np.linalg.norm(np.diff(pts, axis=1), axis=-1).min()),
    )
    half = int(np.clip(0.4 * spacing, 2, 11))
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-3)
    return cv2.cornerSubPix(gray, corners, (half, half), (-1, -1), criteria)


def calibrate_checkerboard(
    images: Sequence[np.ndarray],
    board: tuple[int, int],
    square_m: float,
    model: Literal["pinhole", "fisheye"] = "pinhole",
) -> CalibrationResult:
    """Fit ``model`` to checkerboard views; ``board`` counts inner corners (cols, rows).

    Images where the full board is not found are skipped and listed in ``rejected`` (indices into
    ``images``). Raises ValueError for bad arguments or too few usable views, and
    :class:`CheckerboardCalibrationError` when OpenCV's solver fails.
    """
    if model not in ("pinhole", "fisheye"):
        raise ValueError(f"model must be 'pinhole' or 'fisheye', got {model!r}")
    cols, rows = (int(x) for x in board)
    if cols < 2 or rows < 2:
        raise ValueError(f"board must have at least 2×2 inner corners, got {cols}×{rows}")
    if not square_m > 0:
        raise ValueError(f"square_m must be > 0, got {square_m}")
    if len(images) == 0:
        raise ValueError("no images given")

    size: tuple[int, int] | None = None
    obj = board_points((cols, rows), square_m)
    object_points: list[np.ndarray] = []
    image_points: list[np.ndarray] = []
    rejected: list[int] = []
    for i, image in enumerate(images):
        gray = _gray(image)
        this_size = (gray.shape[1], gray.shape[0])
        if size is None:
            size = this_size
        elif this_size != size:
            raise ValueError(
                f"all images must have the same size: image {i} is {this_size[0]}×{this_size[1]}, "
                f"the first is {size[0]}×{size[1]}"
            )
        corners = find_corners(gray, (cols, rows))
        if corners is None:
            rejected.append(i)
            continue
        object_points.append(obj)
        image_points.append(corners.reshape(-1, 2).astype(np.float64))
    assert size is not None
    if len(image_points) < MIN_IMAGES:
        raise ValueError(
            f"found the {cols}×{rows} checkerboard in {len(image_points)} of {len(images)} images; "
            f"need at least {MIN_IMAGES}"
        )

    width, height = size
    try:
        if model == "pinhole":
            camera, rvecs, tvecs = _fit_pinhole(object_points, image_points, size)
        else:
            camera, rvecs, tvecs = _fit_fisheye(object_points, image_points, size)
    except cv2.error as exc:
        raise CheckerboardCalibrationError(
            f"OpenCV could not fit a {model} camera to {len(image_points)} views "
            f"({exc.err if hasattr(exc, 'err') else exc}); try more views with the board tilted and "
            "covering the image corners, or the other model"
        ) from exc

    per_image: list[float] = []
    total_sq, total_n = 0.0, 0
    for pts3, pts2, rvec, tvec in zip(object_points, image_points, rvecs, tvecs, strict=True):
        proj = _reproject(camera, pts3, rvec, tvec)
        sq = np.sum((proj - pts2) ** 2, axis=1)
        per_image.append(float(np.sqrt(sq.mean())))
        total_sq += float(sq.sum())
        total_n += len(sq)
    rms = float(np.sqrt(total_sq / total_n))
    if not np.isfinite(rms):
        raise CheckerboardCalibrationError(f"the {model} fit diverged (non-finite reprojection error)")
    camera.reprojection_error_px = rms
    camera.notes = (
        f"checkerboard {cols}x{rows} inner corners, {square_m * 1000:g} mm squares, "
        f"{len(image_points)} views ({width}x{height})"
    )
    return CalibrationResult(camera, rms, per_image, len(image_points), rejected)


def _fit_pinhole(
    object_points: list[np.ndarray], image_points: list[np.ndarray], size: tuple[int, int]
) -> tuple[PinholeCamera, list[np.ndarray], list[np.ndarray]]:
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    _, k, dist, rvecs, tvecs = cv2.calibrateCamera(
        [p.astype(np.float32) for p in object_points],
        [p.astype(np.float32).reshape(-1, 1, 2) for p in image_points],
        size,
        None,
        None,
        flags=0,
        criteria=criteria,
    )
    d = np.asarray(dist, dtype=np.float64).ravel()[:5]
    camera = PinholeCamera(size[0], size[1], k[0, 0], k[1, 1], k[0, 2], k[1, 2], tuple(d))
    return camera, list(rvecs), list(tvecs)


def _fit_fisheye(
    object_points: list[np.ndarray], image_points: list[np.ndarray], size: tuple[int, int]
) -> tuple[FisheyeCamera, list[np.ndarray], list[np.ndarray]]:
    flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    _, k, d, rvecs, tvecs = cv2.fisheye.calibrate(
        [p.reshape(-1, 1, 3) for p in object_points],
        [p.reshape(-1, 1, 2) for p in image_points],
        size,
        np.zeros((3, 3)),
        np.zeros(4),
        flags=flags,
        criteria=criteria,
    )
    kk = tuple(float(x) for x in np.asarray(d).ravel()[:4])
    camera = FisheyeCamera(size[0], size[1], k[0, 0], k[1, 1], k[0, 2], k[1, 2], kk)
    return camera, list(rvecs), list(tvecs)


def _reproject(camera: CameraModel, pts3: np.ndarray, rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    rot, _ = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64))
    cam = pts3 @ rot.T + np.asarray(tvec, dtype=np.float64).reshape(1, 3)
    pix, _ = camera.project(cam)
    return pix
