"""Ground cannot rise above the horizon: a geometric check on any traversability image.

Why: an appearance model (the classical one most of all) can take a pale facade for pavement. The
part of the facade above the horizon projects nowhere, but the strip below it projects onto the ground
behind the wall's foot, so the BEV shows open ground where the wall stands and the robot drives into
it. The camera model and mount say which pixels look above the horizon; where the image's traversable
region continues above it, that surface stands upright. Walking down each such column from the
horizon, pixels that look like the upright part belong to it: they become obstacles, down to the first
edge (the wall's foot, where the ground begins: a wall's shading changes slowly, its foot at once).
Open sky above distant ground stops the walk at once (sky and ground differ in colour and lightness),
and the sky itself never projects.

Ground-truth and SAM-TP masks rarely call a wall traversable, so the check leaves them as they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from genie.geometry.camera import CameraModel
from genie.geometry.mount import CameraMount


@dataclass(frozen=True)
class WallCueConfig:
    band_deg: tuple[float, float] = (1.0, 5.0)  # the reference band: this far above the horizon
    min_band_share: float = 0.5  # the column counts when this share of its band is traversable
    #: a pixel belongs to the upright part when its Lab colour (8-bit scale) differs from the pixel
    #: ``step_rows`` above by less than ``step_de`` (a wall's foot is an edge, its shading a slow
    #: gradient) and from the part above the horizon by less than ``drift_de``
    step_de: float = 8.0
    step_rows: int = 4
    drift_de: float = 25.0
    blur_sigma: float = 1.0  # px; sensor noise would break the walk down a plain wall


class WallCue:
    """``apply(rgb, trav) -> trav``: upright surfaces the traversability image calls ground become 0."""

    def __init__(self, camera: CameraModel, mount: CameraMount, config: WallCueConfig | None = None) -> None:
        self.config = config or WallCueConfig()
        c = self.config
        d = mount.rays_to_robot(camera.rays())
        with np.errstate(invalid="ignore"):
            elevation = np.degrees(np.arcsin(np.clip(d[..., 2], -1.0, 1.0)))
        elevation = np.where(np.isfinite(elevation), elevation, np.nan)
        self.shape = (camera.height, camera.width)
        self.band = (elevation >= c.band_deg[0]) & (elevation <= c.band_deg[1])
        #: pixels the walk may mark: below the band's lower edge (the horizon strip and the ground)
        self.below = np.nan_to_num(elevation, nan=90.0) < c.band_deg[0]

    def walls(self, rgb: np.ndarray, trav: np.ndarray) -> np.ndarray:
        """Bool mask (image shape) of pixels below the horizon that belong to an upright surface."""
        c = self.config
        h, w = self.shape
        if rgb.shape[:2] != (h, w):
            rgb = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA)
        if c.blur_sigma > 0:
            rgb = cv2.GaussianBlur(rgb, (0, 0), c.blur_sigma)
        lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB).astype(np.float32)
        region = np.nan_to_num(trav, nan=0.0) >= 0.5
        up = self.band & region
        n_up, n_band = up.sum(axis=0), self.band.sum(axis=0)
        upright = (n_up > 0) & (n_up >= c.min_band_share * n_band) & self.below.any(axis=0)
        if not upright.any():
            return np.zeros((h, w), bool)
        # per column: the upright part's colour above the horizon (median over its band pixels)
        vals = np.sort(np.where(up[..., None], lab, np.inf)[:, upright], axis=0)  # band pixels first
        k = n_up[upright]
        lo = np.take_along_axis(vals, ((k - 1) // 2)[None, :, None], axis=0)[0]
        hi = np.take_along_axis(vals, (k // 2)[None, :, None], axis=0)[0]
        ref = 0.5 * (lo + hi)  # (columns, 3): the median, as np.median takes it
        sub = lab[:, upright]
        above = np.concatenate([np.repeat(sub[:1], c.step_rows, axis=0), sub[: h - c.step_rows]], axis=0)
        ok = (np.linalg.norm(sub - ref[None], axis=2) < c.drift_de) & (np.linalg.norm(sub - above, axis=2) < c.step_de)
        ok &= np.isfinite(trav[:, upright])
        below = self.below[:, upright]
        # walk down from the horizon: rows above it pass, the run ends at the first pixel that differs
        run = np.cumprod(ok | ~below, axis=0).astype(bool) & below
        out = np.zeros((h, w), bool)
        out[:, upright] = run
        # a streak one column wide is a pole's or a joint's column, not a wall
        return cv2.morphologyEx(out.astype(np.uint8), cv2.MORPH_OPEN, np.ones((1, 3), np.uint8)) > 0

    def apply(self, rgb: np.ndarray, trav: np.ndarray) -> np.ndarray:
        """``trav`` (at the cue's image size) with upright surfaces set to 0 (obstacle)."""
        if trav.shape != self.shape:
            raise ValueError(
                f"traversability is {trav.shape[1]}x{trav.shape[0]} px, "
                f"the wall cue expects {self.shape[1]}x{self.shape[0]}"
            )
        wall = self.walls(rgb, trav)
        if not wall.any():
            return trav
        out = trav.copy()
        out[wall] = 0.0
        return out
