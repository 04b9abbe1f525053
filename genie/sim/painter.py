"""Drawing into a world's material raster in metres: paths, strips, discs, ellipses, rectangles and patches.

Coordinates are converted to raster cells with 4 bits of sub-pixel precision (OpenCV's ``shift``), so
shapes keep their sub-cell position whatever the world's resolution.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import ArrayLike

from genie.sim.world import World


class Painter:
    """Draws into a world's material raster in metres."""

    def __init__(self, world: World) -> None:
        self.w = world
        self.k = 1.0 / world.resolution_m

    def px(self, pts: ArrayLike) -> np.ndarray:
        pts = np.asarray(pts, float).reshape(-1, 2)
        return np.rint(np.stack([(pts[:, 0] - self.w.x0) * self.k, (pts[:, 1] - self.w.y0) * self.k], 1) * 16).astype(
            np.int32
        )

    def polyline(self, pts: np.ndarray, width: float, material: int) -> None:
        cv2.polylines(
            self.w.material, [self.px(pts)], False, int(material), max(1, round(width * self.k)), cv2.LINE_8, 4
        )
        for p in (pts[0], pts[-1]):  # round ends so junctions join cleanly
            self.disc(p, width / 2, material)

    def band(self, a: ArrayLike, b: ArrayLike, width: float, material: int) -> None:
        """A straight strip from a to b with square ends (a crosswalk, a painted stripe)."""
        a_, b_ = np.asarray(a, float), np.asarray(b, float)
        d = (b_ - a_) / max(float(np.linalg.norm(b_ - a_)), 1e-9)
        n = np.array([-d[1], d[0]]) * width / 2
        cv2.fillConvexPoly(
            self.w.material, self.px(np.array([a_ + n, b_ + n, b_ - n, a_ - n])), int(material), cv2.LINE_8, 4
        )

    def disc(self, c: ArrayLike, r: float, material: int) -> None:
        cv2.circle(
            self.w.material,
            tuple(int(v) for v in self.px(c)[0]),
            max(1, round(r * self.k * 16)),
            int(material),
            -1,
            cv2.LINE_8,
            4,
        )

    def ellipse(self, c: ArrayLike, axes: tuple[float, float], angle_deg: float, material: int) -> None:
        centre = tuple(int(v) for v in self.px(c)[0])
        ax = (max(1, round(axes[0] * self.k * 16)), max(1, round(axes[1] * self.k * 16)))
        cv2.ellipse(self.w.material, centre, ax, angle_deg, 0, 360, int(material), -1, cv2.LINE_8, 4)

    def rect(self, x0: float, y0: float, x1: float, y1: float, material: int) -> None:
        pts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        cv2.fillConvexPoly(self.w.material, self.px(pts), int(material), cv2.LINE_8, 4)

    def blob(
        self, rng: np.random.Generator, c: ArrayLike, r: float, material: int, where: np.ndarray | None = None
    ) -> None:
        """An irregular patch (noise-thresholded disc); optionally only over given materials."""
        n = 48
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
        rad = r * (1 + 0.35 * np.convolve(rng.normal(size=n + 6), np.ones(7) / 7, "valid")[:n] * 2.5)
        pts = np.stack([c[0] + rad * np.cos(ang), c[1] + rad * np.sin(ang)], 1)
        if where is None:
            cv2.fillPoly(self.w.material, [self.px(pts)], int(material), cv2.LINE_8, 4)
            return
        tmp = np.zeros_like(self.w.material)
        cv2.fillPoly(tmp, [self.px(pts)], 1, cv2.LINE_8, 4)
        sel = (tmp > 0) & np.isin(self.w.material, where)
        self.w.material[sel] = material
