"""The classical model itself: one frame through the cues (seed similarity, walkway memory, exposure, night,
zebra crossings) into the grown region and its soft traversability, in the order each cue needs the last."""

from __future__ import annotations

from collections import deque

import cv2
import numpy as np

from genie.perception.base import check_rgb
from genie.perception.classical.config import ClassicalConfig
from genie.perception.classical.exposure import blank_unexposed, blurred_light, join_clipped
from genie.perception.classical.features import features, work_lab
from genie.perception.classical.night import glints, is_night, unlit
from genie.perception.classical.region import grow_region
from genie.perception.classical.seed import SeedModel, seed_distance, seed_mask, seed_model
from genie.perception.classical.walkway import WalkwayMemory
from genie.perception.classical.zebra import bridge_kerb_gaps, zebra_mask


class ClassicalTraversability:
    """``predict(rgb) -> HxW float32 in [0, 1]``: similarity to the seed inside the grown region, low outside."""

    def __init__(self, config: ClassicalConfig | None = None) -> None:
        self.config = config or ClassicalConfig()
        self._memory = WalkwayMemory(self.config)
        self._prefer: np.ndarray | None = None  #: this frame's ground like the walkway (None: no verdict)
        self._crossing_road: np.ndarray | None = None  #: on a crossing: this frame's road-like ground

    @property
    def _walkways(self) -> deque[SeedModel]:
        """The remembered walkway seed models, under the name the tests count them by."""
        return self._memory.models

    def reset(self) -> None:
        """Forget the remembered walkway (a new stream of frames begins)."""
        self._memory.reset()

    def similarity(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(similarity in [0,1], seed mask) at working resolution; pixels too dark to judge are NaN."""
        lab = work_lab(rgb, self.config)
        return self._similarity(lab, light=blurred_light(lab, self.config))

    def _similarity(
        self, lab: np.ndarray, on_crossing: bool | None = None, light: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``on_crossing``: None = a single image (no memory); else whether the seed lies on a crossing,
        which decides whether this seed is remembered as the walkway or the remembered one is used too.
        ``light``: :func:`blurred_light` of ``lab`` (needed when ``dark_l`` or ``glare_l`` is on)."""
        c = self.config
        f = features(lab, c)
        seed = seed_mask(lab.shape[:2], c)
        model = seed_model(f[seed].astype(np.float64), c)
        d = seed_distance(f, model)
        self._prefer = self._crossing_road = None
        if on_crossing is not None and c.walkway_memory:
            d, self._prefer, self._crossing_road = self._memory.update(f, seed, model, d, lab, light, on_crossing)
        # the exponent is capped only so a far pixel cannot overflow exp
        sim = (1.0 / (1.0 + np.exp(np.minimum(c.sim_slope * (d - c.threshold) / c.threshold, 50.0)))).astype(np.float32)
        if c.dark_l > 0 or c.glare_l > 0:
            assert light is not None
            blank_unexposed(sim, light, seed, c)
        if is_night(lab, c):
            sim[unlit(lab, seed, c) & ~seed] = np.nan
        return sim, seed

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        c = self.config
        rgb = check_rgb(rgb)
        h, w = rgb.shape[:2]
        lab = work_lab(rgb, c)
        zebra = zebra_mask(lab, c) if c.zebra else None
        on_crossing = zebra is not None and zebra[seed_mask(zebra.shape, c)].mean() >= c.zebra_seed
        light = blurred_light(lab, c)
        sim, seed = self._similarity(lab, on_crossing, light)
        dark = np.isnan(sim)
        cand = (np.nan_to_num(sim, nan=0.0) >= 0.5).astype(np.uint8)
        crossing_road = None
        if self._crossing_road is not None:
            # asphalt beside the crossing looks like the seed; only the crossing's own (below) may join.
            # At the robot's feet asphalt is the crossing's own (its outer gaps have paint on one side
            # only, and the zebra test misses them): walling them off narrows the way across
            crossing_road = self._crossing_road & ~seed
            crossing_road[-round(c.zebra_near * lab.shape[0]) :] = False
            cand[crossing_road] = 0
        if zebra is not None:
            zebra = bridge_kerb_gaps(zebra, cand, c)
            cand[zebra] = 1
        cand[seed] = 1
        region = grow_region(cand, seed, c)
        if c.glare_l > 0:
            region = join_clipped(region, light >= c.glare_l, c)
        out = np.where(region > 0, 0.5 + 0.5 * np.nan_to_num(sim, nan=0.0), c.outside_gain * sim).astype(np.float32)
        if self._prefer is not None:  # off the walkway: ground only like the seed is worth less than the path
            less = (region > 0) & ~self._prefer
            out[less] = np.minimum(out[less], c.off_value)
        if crossing_road is not None:
            road = crossing_road if zebra is None else crossing_road & ~zebra
            out[road] = np.minimum(out[road], c.crossing_road_value)
        if zebra is not None:
            on = zebra & (region > 0)
            out[on] = np.maximum(out[on], c.zebra_value)
        out[dark & (region == 0)] = np.nan
        if c.night_glint_dl > 0 and is_night(lab, c):
            out[glints(region, light, seed, c)] = np.nan
        return np.clip(cv2.resize(out, (w, h), interpolation=cv2.INTER_LINEAR), 0.0, 1.0)
