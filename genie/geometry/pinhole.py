"""OpenCV's radial-tangential pinhole model, for ordinary lenses up to about 120° across.

Projection goes through ``cv2.projectPoints`` so results match OpenCV-calibrated files exactly;
unprojection polishes OpenCV's undistortion with Newton steps, and the field of view is cut where
the distortion polynomial folds back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from genie.geometry.camera_fields import FieldReader
from genie.geometry.camera_model import _as_points, _FocalCamera, _inside_image, _normalize, _smallest_positive_root


class PinholeCamera(_FocalCamera):
    """OpenCV radial-tangential pinhole camera, ``dist = (k1, k2, p1, p2, k3)``.

    The valid field of view stops where the radial polynomial stops growing (beyond it the model
    folds back and far-off points would land inside the image), and at 90° off-axis.
    """

    model_name = "pinhole"

    def __init__(
        self,
        width: int,
        height: int,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        dist: Sequence[float] = (0.0, 0.0, 0.0, 0.0, 0.0),
        **meta: Any,
    ) -> None:
        super().__init__(width, height, **meta)
        self._set_intrinsics(fx, fy, cx, cy)
        d = tuple(float(x) for x in np.asarray(dist, dtype=np.float64).ravel())
        if len(d) != 5 or not all(map(math.isfinite, d)):
            raise ValueError(f"dist must be 5 finite numbers (k1, k2, p1, p2, k3), got {dist!r}")
        self.dist = d
        k1, _, _, _, k3 = d
        # d(r·radial(r))/dr = 1 + 3k1 r² + 5k2 r⁴ + 7k3 r⁶ ; first zero in r² bounds the valid region
        self.max_r2 = _smallest_positive_root([1.0, 3.0 * k1, 5.0 * d[1], 7.0 * k3])

    def __repr__(self) -> str:
        return (
            f"PinholeCamera({self.width}x{self.height}, fx={self.fx:.3f}, fy={self.fy:.3f}, "
            f"cx={self.cx:.3f}, cy={self.cy:.3f}, dist={self.dist})"
        )

    def _distort(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """Normalized → distorted normalized coordinates and the 2×2 Jacobian (OpenCV's formula)."""
        k1, k2, p1, p2, k3 = self.dist
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        d_radial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r2
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        j11 = radial + 2.0 * x * x * d_radial + 2.0 * p1 * y + 6.0 * p2 * x
        j12 = 2.0 * x * y * d_radial + 2.0 * p1 * x + 2.0 * p2 * y
        j22 = radial + 2.0 * y * y * d_radial + 6.0 * p1 * y + 2.0 * p2 * x
        return xd, yd, j11, j12, j12, j22

    def unproject(self, pixels: np.ndarray) -> np.ndarray:
        pts, shape = _as_points(pixels, 2, "pixels")
        finite = np.isfinite(pts).all(axis=1)
        xd = (pts[:, 0] - self.cx) / self.fx
        yd = (pts[:, 1] - self.cy) / self.fy
        ok = finite.copy()
        if any(self.dist):
            x, y = np.where(finite, xd, 0.0), np.where(finite, yd, 0.0)
            if finite.any():
                src = pts[finite].reshape(-1, 1, 2)
                crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 10, 1e-10)
                und = cv2.undistortPointsIter(src, self.K, np.array(self.dist), None, None, crit).reshape(-1, 2)
                x[finite], y[finite] = und[:, 0], und[:, 1]
            # OpenCV's fixed-point iteration converges slowly (and short of 1e-6 px) under strong
            # distortion: polish its estimate with Newton on the exact forward model.
            with np.errstate(all="ignore"):
                for _ in range(8):
                    fx_, fy_, a, b, c, e = self._distort(x, y)
                    rx, ry = fx_ - xd, fy_ - yd
                    det = a * e - b * c
                    dx = (e * rx - b * ry) / det
                    dy = (a * ry - c * rx) / det
                    x, y = x - dx, y - dy
                    if np.nanmax(np.abs(dx) + np.abs(dy), initial=0.0) < 1e-13:
                        break
                fx_, fy_, *_ = self._distort(x, y)
                resid_px = np.hypot((fx_ - xd) * self.fx, (fy_ - yd) * self.fy)
                ok &= np.isfinite(x) & np.isfinite(y) & (resid_px < 1e-3) & (x * x + y * y < self.max_r2)
        else:
            x, y = xd, yd
        rays = _normalize(np.stack([x, y, np.ones_like(x)], axis=-1))
        rays[~ok] = np.nan
        return rays.reshape((*shape, 3))

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts, shape = _as_points(points_cam, 3, "points_cam")
        with np.errstate(all="ignore"):
            z = pts[:, 2]
            front = np.isfinite(pts).all(axis=1) & (z > 0)
            r2 = (pts[:, 0] ** 2 + pts[:, 1] ** 2) / np.where(front, z * z, 1.0)
            front &= r2 < self.max_r2
        safe = np.where(front[:, None], pts, np.array([0.0, 0.0, 1.0]))
        if len(safe):
            zero = np.zeros(3)
            pix, _ = cv2.projectPoints(safe.reshape(-1, 1, 3), zero, zero, self.K, np.array(self.dist))
            pix = pix.reshape(-1, 2).astype(np.float64)
        else:
            pix = np.zeros((0, 2))
        valid = front & _inside_image(pix, self.width, self.height)
        return pix.reshape((*shape, 2)), valid.reshape(shape)

    def scaled(self, width: int, height: int) -> PinholeCamera:
        return PinholeCamera(
            width,
            height,
            *self._scaled_intrinsics(width, height),
            self.dist,
            mount=self.mount,
            notes=self.notes,
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            **self._header(),
            **self._intrinsics_dict(),
            "dist": list(self.dist),
            **self._metadata(),
        }

    @classmethod
    def _from_fields(cls, reader: FieldReader, base_dir: Path, meta: dict[str, Any]) -> PinholeCamera:
        return cls(*cls._read_size_and_intrinsics(reader), reader.numbers("dist", 5), **meta)
