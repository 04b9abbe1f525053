"""The paper's generic camera model: a table of one unit ray per pixel, stored next to the calibration file.

It describes any lens a parametric model cannot (mirrors, housings, odd distortion) at the cost of a
``.npy`` file; projection has no closed form, so it searches a KD-tree and refines with Newton steps.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from genie.geometry.camera_fields import FieldReader
from genie.geometry.camera_model import CameraModel, _as_points, _inside_image, _normalize


class RayTableCamera(CameraModel):
    """The paper's generic camera model: one unit ray per pixel, bilinear between pixel centres.

    ``project`` inverts that bilinear surface: a KD-tree on the ray directions gives the nearest
    pixel, then Newton steps on the interpolated ray solve for the sub-pixel (u, v). Pixels whose
    table entry is NaN or zero have no ray.
    """

    model_name = "ray_table"
    #: a projected point counts as seen only if Newton's last correction was below this (pixels)
    CONVERGED_PX = 0.05

    def __init__(self, rays: np.ndarray, *, rays_file: str | None = None, **meta: Any) -> None:
        table = np.asarray(rays, dtype=np.float64)
        if table.ndim != 3 or table.shape[2] != 3 or table.shape[0] < 2 or table.shape[1] < 2:
            raise ValueError(f"rays must have shape (H, W, 3) with H, W ≥ 2, got {table.shape}")
        super().__init__(table.shape[1], table.shape[0], **meta)
        table = _normalize(table.copy())
        table.flags.writeable = False
        self._table = table
        self.rays_file = rays_file
        self._tree: Any = None
        self._tree_index: np.ndarray | None = None
        self._search_radius = math.inf

    def __repr__(self) -> str:
        return f"RayTableCamera({self.width}x{self.height}, rays_file={self.rays_file!r})"

    def rays(self) -> np.ndarray:
        return self._table

    def _bilinear(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Interpolated (unnormalized) ray and its derivatives in u and v; linear beyond the border."""
        t = self._table
        j0 = np.clip(np.floor(u), 0, self.width - 2).astype(np.intp)
        i0 = np.clip(np.floor(v), 0, self.height - 2).astype(np.intp)
        a = (u - j0)[:, None]
        b = (v - i0)[:, None]
        r00, r01, r10, r11 = t[i0, j0], t[i0, j0 + 1], t[i0 + 1, j0], t[i0 + 1, j0 + 1]
        ray = (1 - b) * ((1 - a) * r00 + a * r01) + b * ((1 - a) * r10 + a * r11)
        du = (1 - b) * (r01 - r00) + b * (r11 - r10)
        dv = (1 - a) * (r10 - r00) + a * (r11 - r01)
        return ray, du, dv

    def unproject(self, pixels: np.ndarray) -> np.ndarray:
        pts, shape = _as_points(pixels, 2, "pixels")
        inside = np.isfinite(pts).all(axis=1) & _inside_image(pts, self.width, self.height)
        u = np.where(inside, pts[:, 0], 0.0)
        v = np.where(inside, pts[:, 1], 0.0)
        ray, _, _ = self._bilinear(u, v)
        out = _normalize(ray)
        out[~inside] = np.nan
        return out.reshape((*shape, 3))

    def _kdtree(self) -> tuple[Any, np.ndarray]:
        if self._tree is None:
            from scipy.spatial import cKDTree

            flat = self._table.reshape(-1, 3)
            index = np.flatnonzero(np.isfinite(flat).all(axis=1))
            self._tree = cKDTree(flat[index])
            self._tree_index = index
            # directions farther than a few pixel steps from every ray are outside the table's view;
            # bounding the search makes those queries cheap (an unbounded one explores most of the tree)
            steps = [np.linalg.norm(np.diff(self._table, axis=ax), axis=-1) for ax in (0, 1)]
            self._search_radius = 4.0 * float(max(np.nanmax(s) for s in steps))
        assert self._tree_index is not None
        return self._tree, self._tree_index

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts, shape = _as_points(points_cam, 3, "points_cam")
        n = len(pts)
        pix = np.full((n, 2), np.nan)
        valid = np.zeros(n, dtype=bool)
        d = _normalize(pts)
        ok = np.isfinite(d).all(axis=1)
        if ok.any():
            pix[ok], valid[ok] = self._project_dirs(d[ok])
        return pix.reshape((*shape, 2)), valid.reshape(shape)

    def _project_dirs(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tree, index = self._kdtree()
        dist, nearest = tree.query(d, distance_upper_bound=self._search_radius, workers=-1)
        near = np.isfinite(dist)
        flat = index[np.where(near, nearest, 0)]
        u = (flat % self.width).astype(np.float64)
        v = (flat // self.width).astype(np.float64)
        # tangent basis (e1, e2) of each direction: the ray is parallel to d when r·e1 = r·e2 = 0
        helper = np.where((np.abs(d[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        e1 = _normalize(np.cross(helper, d))
        e2 = np.cross(d, e1)
        step_norm = np.full(len(d), np.inf)
        with np.errstate(all="ignore"):
            for _ in range(10):
                ray, du, dv = self._bilinear(u, v)
                f1, f2 = (ray * e1).sum(1), (ray * e2).sum(1)
                a, b = (du * e1).sum(1), (dv * e1).sum(1)
                c, e = (du * e2).sum(1), (dv * e2).sum(1)
                det = a * e - b * c
                su = -(e * f1 - b * f2) / det
                sv = -(a * f2 - c * f1) / det
                step_norm = np.hypot(su, sv)
                # limit steps so a point far outside the table cannot fly off to a spurious solution
                scale = np.minimum(1.0, 3.0 / np.where(step_norm > 0, step_norm, 1.0))
                u = u + su * scale
                v = v + sv * scale
                if np.nanmax(np.where(np.isfinite(step_norm), step_norm, 0.0), initial=0.0) < 1e-9:
                    break
            ray, _, _ = self._bilinear(u, v)
            facing = (ray * d).sum(1) > 0
        pix = np.stack([u, v], axis=-1)
        valid = (
            np.isfinite(pix).all(axis=1)
            & near
            & (step_norm < self.CONVERGED_PX)
            & facing
            & _inside_image(pix, self.width, self.height)
        )
        return pix, valid

    def scaled(self, width: int, height: int) -> RayTableCamera:
        """Resample the table at the new pixel centres (bilinear in the old table)."""
        sx, sy = self.width / width, self.height / height
        u, v = np.meshgrid((np.arange(width) + 0.5) * sx - 0.5, (np.arange(height) + 0.5) * sy - 0.5)
        rays = self.unproject(np.stack([u, v], axis=-1))
        return RayTableCamera(rays, mount=self.mount, notes=self.notes)

    def to_dict(self) -> dict[str, Any]:
        return {**self._header(), "rays_file": self.rays_file or "rays.npy", **self._metadata()}

    def _dict_for_save(self, path: Path) -> dict[str, Any]:
        """Write the table next to the calibration file (float32, ~1e-7 rad) and point to it."""
        rays_name = f"{path.stem}_rays.npy"
        np.save(path.parent / rays_name, self._table.astype(np.float32))
        self.rays_file = rays_name
        return self.to_dict()

    @classmethod
    def _from_fields(cls, reader: FieldReader, base_dir: Path, meta: dict[str, Any]) -> RayTableCamera:
        width, height = reader.integer("width"), reader.integer("height")
        name = reader.string("rays_file")
        rays_path = Path(name) if Path(name).is_absolute() else base_dir / name
        try:
            table = np.load(rays_path, allow_pickle=False)
        except FileNotFoundError as exc:
            raise reader.error("rays_file", f"points to '{rays_path}', which does not exist") from exc
        except (OSError, ValueError) as exc:
            raise reader.error("rays_file", f"points to '{rays_path}', which is not a .npy array: {exc}") from exc
        if table.shape != (height, width, 3):
            raise reader.error("rays_file", f"holds an array of shape {table.shape}, expected ({height}, {width}, 3)")
        if not np.issubdtype(table.dtype, np.floating):
            raise reader.error("rays_file", f"must hold floating-point rays, got dtype {table.dtype}")
        return cls(table, rays_file=name, **meta)
