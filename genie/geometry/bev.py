"""Camera-space traversability → bird's-eye-view raster on the ground plane.

A traversable pixel's ground point is where its ray meets the ground: with the camera ``h`` above a
flat ground, ``p = t + s·d`` with ``s = -h / d_z`` (robot frame, z up); rays at or above the horizon
never hit it. All of that depends only on geometry, so it is done once: the projector holds a sparse
matrix from image pixels to BEV cells and every frame is a single sparse mat-vec.

Combining pixels: a cell hit by several pixels gets their mean (area-weighted in the image, not
last-write-wins). Far cells that no pixel centre lands in, but which the camera does see, are filled
by bilinear sampling of the image at the cell centre's projection, so there are no holes between
pixel footprints. Cells the camera cannot see stay NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from genie.geometry.camera import CameraModel
from genie.geometry.grid import GridSpec
from genie.geometry.mount import CameraMount

_MIN_DOWN = 1e-6  # rays must point at least this much downward (robot z) to meet the ground


@dataclass(frozen=True)
class BevMap:
    """A BEV raster: row 0 far, robot at the bottom-centre cell, NaN = not observed."""

    values: np.ndarray  #: (rows, cols) float32
    grid: GridSpec

    @property
    def resolution_m(self) -> float:
        return self.grid.resolution_m

    @property
    def observed(self) -> np.ndarray:
        return np.isfinite(self.values)


def ground_points(rays_cam: np.ndarray, mount: CameraMount) -> tuple[np.ndarray, np.ndarray]:
    """Ground-plane hits of camera rays in planner coordinates (x_right_m, y_forward_m), and a hit mask."""
    d = rays_cam @ mount.rotation_robot_from_camera().T  # robot frame
    t = mount.translation_m()
    with np.errstate(invalid="ignore", divide="ignore"):
        hit = np.isfinite(d).all(axis=-1) & (d[..., 2] < -_MIN_DOWN)
        s = np.where(hit, -t[2] / np.where(hit, d[..., 2], -1.0), np.nan)
    x_fwd = t[0] + s * d[..., 0]
    y_left = t[1] + s * d[..., 1]
    return np.stack([-y_left, x_fwd], axis=-1), hit


class BevProjector:
    """Projects traversability images of one camera on one mount into one BEV grid."""

    def __init__(self, camera: CameraModel, mount: CameraMount, spec: GridSpec | None = None) -> None:
        self.camera = camera
        self.mount = mount
        self.spec = spec or GridSpec()
        self._matrix, self._observed = self._build()

    @property
    def observed(self) -> np.ndarray:
        """(rows, cols) cells the camera sees (the rest of every BEV map is NaN)."""
        return self._observed

    @property
    def image_shape(self) -> tuple[int, int]:
        return (self.camera.height, self.camera.width)

    def _build(self) -> tuple[sp.csr_matrix, np.ndarray]:
        g = self.spec
        h, w = self.image_shape
        n_cells, n_pix = g.rows * g.cols, h * w
        # pixel → cell: every pixel whose ray lands inside the grid votes for its cell
        xy, hit = ground_points(self.camera.rays(), self.mount)
        rows, cols = g.xy_to_cell(xy[..., 0], xy[..., 1])
        inside = hit & g.contains_xy(xy[..., 0], xy[..., 1])
        pix = np.flatnonzero(inside)
        cell = np.rint(rows.ravel()[pix]).astype(np.int64) * g.cols + np.rint(cols.ravel()[pix]).astype(np.int64)
        hits_per_cell = np.bincount(cell, minlength=n_cells)
        # cell → pixel: cells no pixel centre reached, sampled bilinearly at their projection
        empty = np.flatnonzero(hits_per_cell == 0)
        er, ec = np.divmod(empty, g.cols)
        ex, ey = g.cell_to_xy(er, ec)
        ground = np.stack([ey, -ex, np.zeros_like(ex)], axis=-1)  # robot frame (x fwd, y left, z up)
        uv, valid = self.camera.project(self.mount.robot_to_camera(ground))
        valid &= np.isfinite(uv).all(axis=1)
        uv, sampled_cells = uv[valid], empty[valid]
        u0 = np.clip(np.floor(uv[:, 0]).astype(np.int64), 0, w - 1)
        v0 = np.clip(np.floor(uv[:, 1]).astype(np.int64), 0, h - 1)
        u1, v1 = np.minimum(u0 + 1, w - 1), np.minimum(v0 + 1, h - 1)
        fu = np.clip(uv[:, 0] - u0, 0.0, 1.0)
        fv = np.clip(uv[:, 1] - v0, 0.0, 1.0)
        bi_rows = np.repeat(sampled_cells, 4)
        bi_cols = np.stack([v0 * w + u0, v0 * w + u1, v1 * w + u0, v1 * w + u1], axis=1).ravel()
        bi_vals = np.stack([(1 - fu) * (1 - fv), fu * (1 - fv), (1 - fu) * fv, fu * fv], axis=1).ravel()
        all_rows = np.concatenate([cell, bi_rows])
        all_cols = np.concatenate([pix, bi_cols])
        all_vals = np.concatenate([1.0 / hits_per_cell[cell], bi_vals]).astype(np.float32)
        matrix = sp.csr_matrix((all_vals, (all_rows, all_cols)), shape=(n_cells, n_pix), dtype=np.float32)
        matrix.sum_duplicates()
        observed = np.zeros(n_cells, dtype=bool)
        observed[cell] = True
        observed[sampled_cells] = True
        return matrix, observed.reshape(g.shape)

    def project(self, traversability_image: np.ndarray) -> BevMap:
        """(H, W) traversability in [0, 1] at the camera's image size → BEV map (NaN = unobserved)."""
        img = np.asarray(traversability_image)
        if img.shape != self.image_shape:
            raise ValueError(
                f"traversability_image has shape {img.shape}, the camera model is "
                f"{self.image_shape[0]}x{self.image_shape[1]} (rows x cols); use camera.scaled() "
                "for another image size"
            )
        flat = np.ascontiguousarray(img, dtype=np.float32).ravel()
        finite = np.isfinite(flat)
        if finite.all():
            values = self._matrix @ flat
        else:  # unknown pixels do not vote: mean over the known ones only
            num = self._matrix @ np.where(finite, flat, 0.0).astype(np.float32)
            den = self._matrix @ finite.astype(np.float32)
            with np.errstate(invalid="ignore", divide="ignore"):
                values = np.where(den > 1e-6, num / den, np.nan)
        values = values.reshape(self.spec.shape).astype(np.float32, copy=False)
        np.clip(values, 0.0, 1.0, out=values)  # float32 weights of many pixels can sum to 1 + 1e-4
        values[~self._observed] = np.nan
        return BevMap(values=values, grid=self.spec)

    def image_points(self, path_xy_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """BEV path (x_right_m, y_forward_m) on the ground → image pixels and a visibility mask."""
        p = np.asarray(path_xy_m, dtype=np.float64).reshape(-1, 2)
        ground = np.stack([p[:, 1], -p[:, 0], np.zeros(len(p))], axis=-1)
        return self.camera.project(self.mount.robot_to_camera(ground))

    def image_polylines(self, path_xy_m: np.ndarray) -> list[np.ndarray]:
        """The visible runs of a BEV path as int32 pixel polylines, ready for cv2.polylines."""
        uv, valid = self.image_points(path_xy_m)
        runs, current = [], []
        for point, ok in zip(uv, valid, strict=True):
            if ok:
                current.append(point)
            elif current:
                runs.append(current)
                current = []
        if current:
            runs.append(current)
        return [np.rint(np.asarray(r)).astype(np.int32) for r in runs if len(r) >= 2]
