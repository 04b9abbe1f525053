"""OpenCV's Kannala-Brandt fisheye model, for lenses that see beyond 90° off-axis.

It works in angles rather than through ``cv2.fisheye`` (which cannot express rays behind the
image plane), and limits the field of view to where the angle polynomial stays one-to-one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from genie.geometry.camera_fields import FieldReader
from genie.geometry.camera_model import _as_points, _FocalCamera, _inside_image, _smallest_positive_root


class FisheyeCamera(_FocalCamera):
    """OpenCV Kannala-Brandt fisheye: θ_d = θ(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸), r_px = f·θ_d.

    Works in angles, so rays beyond 90° off-axis (which ``cv2.fisheye`` cannot express) are fine.
    ``max_theta_rad`` defaults to where θ_d(θ) stops increasing (capped at π): up to there the
    model is one-to-one, so a point maps inside the image only if it really is seen there; the
    image rectangle itself is enforced by the in-image check.
    """

    model_name = "fisheye"

    def __init__(
        self,
        width: int,
        height: int,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        k: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
        max_theta_rad: float | None = None,
        **meta: Any,
    ) -> None:
        super().__init__(width, height, **meta)
        self._set_intrinsics(fx, fy, cx, cy)
        kk = tuple(float(x) for x in np.asarray(k, dtype=np.float64).ravel())
        if len(kk) != 4 or not all(map(math.isfinite, kk)):
            raise ValueError(f"k must be 4 finite numbers (k1..k4), got {k!r}")
        self.k = kk
        k1, k2, k3, k4 = kk
        monotonic = math.sqrt(_smallest_positive_root([1.0, 3 * k1, 5 * k2, 7 * k3, 9 * k4]))
        limit = min(monotonic, math.pi)
        self._max_theta_explicit = max_theta_rad is not None
        if max_theta_rad is None:
            self.max_theta_rad = limit
        else:
            if not (0 < max_theta_rad <= limit + 1e-12):
                raise ValueError(
                    f"max_theta_rad must be in (0, {limit:.4f}] (where the KB polynomial stays "
                    f"increasing), got {max_theta_rad}"
                )
            self.max_theta_rad = float(max_theta_rad)
        self.max_theta_d = float(self._theta_d(np.array(self.max_theta_rad)))

    def __repr__(self) -> str:
        return (
            f"FisheyeCamera({self.width}x{self.height}, fx={self.fx:.3f}, fy={self.fy:.3f}, "
            f"cx={self.cx:.3f}, cy={self.cy:.3f}, k={self.k}, max_theta_deg={math.degrees(self.max_theta_rad):.1f})"
        )

    def _theta_d(self, theta: np.ndarray) -> np.ndarray:
        k1, k2, k3, k4 = self.k
        t2 = theta * theta
        return theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))

    def _dtheta_d(self, theta: np.ndarray) -> np.ndarray:
        k1, k2, k3, k4 = self.k
        t2 = theta * theta
        return 1.0 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))

    def theta_from_theta_d(self, theta_d: np.ndarray) -> np.ndarray:
        """Invert θ_d(θ) on [0, max_theta]: safeguarded Newton (falls back to bisection); NaN beyond."""
        td = np.asarray(theta_d, dtype=np.float64)
        lo = np.zeros_like(td)
        hi = np.full_like(td, self.max_theta_rad)
        theta = np.clip(td, 0.0, self.max_theta_rad)
        with np.errstate(all="ignore"):
            for _ in range(60):
                f = self._theta_d(theta) - td
                lo = np.where(f < 0, theta, lo)
                hi = np.where(f > 0, theta, hi)
                step = theta - f / self._dtheta_d(theta)
                step = np.where(f == 0, theta, step)
                bad = ~((step >= lo) & (step <= hi))
                new = np.where(bad, 0.5 * (lo + hi), step)
                change = np.nanmax(np.abs(new - theta), initial=0.0)
                theta = new
                if change < 1e-15:
                    break
        return np.where((td >= 0) & (td <= self.max_theta_d), theta, np.nan)

    def unproject(self, pixels: np.ndarray) -> np.ndarray:
        pts, shape = _as_points(pixels, 2, "pixels")
        xd = (pts[:, 0] - self.cx) / self.fx
        yd = (pts[:, 1] - self.cy) / self.fy
        theta_d = np.hypot(xd, yd)
        theta = self.theta_from_theta_d(theta_d)
        with np.errstate(all="ignore"):
            s = np.where(theta_d > 0, np.sin(theta) / theta_d, 0.0)
        rays = np.stack([xd * s, yd * s, np.cos(theta)], axis=-1)
        rays[~np.isfinite(rays).all(axis=1)] = np.nan
        return rays.reshape((*shape, 3))

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts, shape = _as_points(points_cam, 3, "points_cam")
        x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
        rxy = np.hypot(x, y)
        theta = np.arctan2(rxy, z)
        theta_d = self._theta_d(theta)
        with np.errstate(all="ignore"):
            scale = np.where(rxy > 0, theta_d / rxy, 0.0)
            pix = np.stack([self.fx * x * scale + self.cx, self.fy * y * scale + self.cy], axis=-1)
            valid = np.isfinite(pts).all(axis=1) & ((rxy > 0) | (z > 0)) & (theta < self.max_theta_rad)
        valid &= _inside_image(pix, self.width, self.height)
        return pix.reshape((*shape, 2)), valid.reshape(shape)

    def scaled(self, width: int, height: int) -> FisheyeCamera:
        return FisheyeCamera(
            width,
            height,
            *self._scaled_intrinsics(width, height),
            self.k,
            self.max_theta_rad if self._max_theta_explicit else None,
            mount=self.mount,
            notes=self.notes,
        )

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            **self._header(),
            **self._intrinsics_dict(),
            "k": list(self.k),
        }
        if self._max_theta_explicit:
            out["max_theta_deg"] = math.degrees(self.max_theta_rad)
        out.update(self._metadata())
        return out

    @classmethod
    def _from_fields(cls, reader: FieldReader, base_dir: Path, meta: dict[str, Any]) -> FisheyeCamera:
        args = (*cls._read_size_and_intrinsics(reader), reader.numbers("k", 4))
        max_theta = None
        if reader.has("max_theta_deg"):
            max_theta = math.radians(reader.number("max_theta_deg", positive=True))
        try:
            return cls(*args, max_theta_rad=max_theta, **meta)
        except ValueError as exc:
            raise reader.error("max_theta_deg", str(exc)) from exc
