"""A training-free traversability model: ground that looks like the ground just in front of the robot
and is connected to it.

Why this design: the paper's label is "ground directly reachable from the robot", so the seed is a
patch at the bottom centre (where the wheels are about to go) and only the region grown from the seed
counts. Similarity to the seed is a Mahalanobis distance over

* chroma (CIE Lab a, b): the most reliable cue; surfaces differ in colour far more than lighting
  changes it, and the seed's own spread (plus a small floor) sets the tolerance;
* lightness, weakly weighted and measured against a *local* illumination estimate (a heavy blur of L
  divided out), so perspective brightening of the same pavement, shadows, glare and the fall-off of a
  lamp at night do not read as a change of surface;
* local texture (standard deviation of L), weakly weighted.

Features are smoothed before comparison so that the grain of asphalt or paving does not break the
region into speckle, and the seed statistics are robust (the farthest fifth of the seed pixels are
dropped and the model refitted) so a seed that clips a kerb or grass edge still describes the path.
The grown region is closed and its small holes are filled; the output is soft: ``>= 0.5`` inside the
region (rising with similarity), ``< 0.5`` outside. Pixels too dark to judge (at night, beyond the lamp's
cone and in its fall-off at the image's lower corners; in a night frame everything outside the lit
ground's convex hull) are NaN, "unknown", not "obstacle": the BEV leaves them unobserved and the
planner treats them as unseen ground instead of a wall at the robot's feet. The model remembers the
walkway (the typical seed of recent frames): on a zebra crossing ground like it counts too (the far
kerb leads to it), and when the seed has left it for the verge while it is still in view, the path is
preferred over what is only like the seed. It needs no weights, runs in a few ms at working
resolution, and is the default model when no SAM-TP checkpoint is configured (and a baseline in
evaluation).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np

from genie.perception.base import check_rgb


@dataclass(frozen=True)
class ClassicalConfig:
    work_width: int = 256  # processing width in px (aspect kept)
    seed_width: float = 0.3  # seed patch: fraction of the width, centred
    seed_height: float = 0.12  # ... and of the height, at the bottom
    l_weight: float = 0.05  # lightness counts far less than chroma (perspective, shadows, lamp fall-off)
    illum_sigma: float = 0.05  # > 0: divide L by a blur of this sigma (fraction of work width) first
    chroma_norm: float = 150.0  # > 0: chroma scaled by this / max(L, chroma_min_l) (lamp tint grows with brightness)
    chroma_min_l: float = 40.0
    texture_weight: float = 0.2
    threshold: float = 2.2  # distance (in seed standard deviations) at which similarity is 0.5
    blur_sigma: float = 1.5
    floor: tuple[float, float, float, float] = (2.0, 2.0, 2.0, 2.0)  # std floor per feature (L, a, b, tex)
    trim: float = 0.2  # fraction of the seed pixels dropped as outliers before the refit
    close_px: int = 5  # morphological closing of the grown region at working resolution
    hole_frac: float = 0.02  # holes of the region smaller than this fraction of the image are filled
    dark_l: float = 14.0  # outside the region, pixels darker than this (8-bit Lab L, blurred) are NaN; 0 = off
    glare_l: float = 248.0  # outside the region, pixels this bright (over-exposed, clipped) are NaN; 0 = off
    sun_radius: float = 0.35  # ... and near a clipped sun (share of the width), pixels much brighter than
    sun_dl: float = 25.0  # ... the seed (by this much lightness) are NaN too: washed out by the bloom
    night_l: float = 45.0  # a frame whose median lightness is below this is a lamp-lit night frame; 0 = off
    night_rel: float = 0.4  # ... where pixels dimmer than this share of the seed's lightness are unknown
    night_rim: float = 0.04  # ... and so is a rim this wide (share of the image width) inside the lit hull
    night_glint_dl: float = 40.0  # ... and non-region this much brighter than the seed (the lamp's
    # reflection and hot spot on wet ground: white, lamp-tinted blobs the robot's own light puts ahead); 0 = off
    zebra: bool = True  # zebra crossings touching the region join it
    zebra_window: float = 0.12  # horizontal window for the stripe test, fraction of the working width
    zebra_contrast: float = 70.0  # 8-bit L between paint and asphalt within the window, at least
    zebra_value: float = 0.75  # traversability given to crossing pixels
    #: on a crossing, ground like the walkway the robot stepped off also counts (the far kerb leads to
    #: it); the model then keeps state between frames: call reset() between unrelated images
    walkway_memory: bool = True
    zebra_seed: float = 0.3  # the robot stands on a crossing when this share of the seed is crossing
    walkway_frames: int = 40  # the walkway is the typical seed of this many recent frames off crossings
    crossing_hold: int = 10  # frames the robot still counts as on the crossing after its seed left it
    #: off the walkway: a seed far (this many seed deviations, median) from the remembered walkway has
    #: left the path (a wheel on the grass verge); where the walkway is in view (at least ``off_visible``
    #: of the frame), ground like the seed but not like the walkway stays traversable but is worth at most
    #: ``off_value``, so the planner steers back onto the path; such seeds join the memory only after
    #: ``off_adopt`` frames in a row (the path really changed surface), in view of the old one or not
    off_walkway_d: float = 4.0
    off_visible: float = 0.03
    off_value: float = 0.7
    off_adopt: int = 40
    #: ... and never when they are vegetation (Lab a* below this, 8-bit scale minus 128: grass is about
    #: -30, paving, dirt and gravel 0 to +8) or far darker than the walkway (below ``adopt_dark`` × its
    #: lightness: asphalt beside a pale sidewalk): a robot that drove off onto the grass or the road
    #: keeps looking for the path instead of taking what it stands on for it (0 = off)
    adopt_green_a: float = -12.0
    adopt_dark: float = 0.6
    #: on a crossing, ground like the seed (paint and asphalt) but neither like the walkway nor part of
    #: the crossing, and darker than ``crossing_dark`` × the walkway's lightness, is road beside it:
    #: worth at most this (an obstacle to the planner; 0.4 is the measured setting) while the stripes are
    #: seen under the robot, so a robot that turns on the crossing does not take the road for the way on;
    #: 1 = off, the default: on the scenario suite it won city_junctions and lost more on mini_city
    crossing_road_value: float = 1.0
    crossing_dark: float = 0.6
    zebra_near: float = 0.3  # in this bottom fraction of the image the border may stand in for a stripe
    zebra_bridge: float = 0.05  # crossing pixels bridge a kerb gap this tall (fraction of the height)


class ClassicalTraversability:
    """``predict(rgb) -> HxW float32 in [0, 1]``: similarity to the seed inside the grown region, low outside."""

    def __init__(self, config: ClassicalConfig | None = None) -> None:
        self.config = config or ClassicalConfig()
        self._walkways: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=self.config.walkway_frames)
        self._crossing_frames = 0
        self._off_frames = 0
        self._prefer: np.ndarray | None = None  #: this frame's ground like the walkway (None: no verdict)
        self._walkway_light: deque[float] = deque(maxlen=self.config.walkway_frames)  #: their seeds' lightness
        self._crossing_road: np.ndarray | None = None  #: on a crossing: this frame's road-like ground

    def reset(self) -> None:
        """Forget the remembered walkway (a new stream of frames begins)."""
        self._walkways.clear()
        self._walkway_light.clear()
        self._crossing_frames = 0
        self._off_frames = 0

    def _walkway(self) -> tuple[np.ndarray, np.ndarray]:
        """The seed model typical of the last frames off crossings (their medoid): a kerb gap of a few
        frames, asphalt like the road, cannot become the walkway."""
        models = list(self._walkways)
        mus = np.array([m[0] for m in models])
        cost = np.abs(mus[:, None, :] - mus[None, :, :]).sum(axis=(1, 2))
        return models[int(np.argmin(cost))]

    def _lab(self, rgb: np.ndarray) -> np.ndarray:
        """The frame at working resolution in Lab (float32, OpenCV's 8-bit scale), made once per frame."""
        c = self.config
        h, w = rgb.shape[:2]
        ww = min(c.work_width, w)
        wh = max(8, round(h * ww / w))
        small = cv2.resize(rgb, (ww, wh), interpolation=cv2.INTER_AREA)
        return cv2.cvtColor(small, cv2.COLOR_RGB2LAB).astype(np.float32)

    def _features(self, lab: np.ndarray) -> np.ndarray:
        c = self.config
        light = lab[..., 0]
        if c.illum_sigma > 0:
            s = c.illum_sigma * lab.shape[1]
            base = cv2.GaussianBlur(light, (0, 0), s) + 8.0
            light = 100.0 * np.log((light + 8.0) / base)
        else:
            light = light.copy()
        m = cv2.GaussianBlur(lab[..., 0], (0, 0), 2.0)
        m2 = cv2.GaussianBlur(lab[..., 0] * lab[..., 0], (0, 0), 2.0)
        texture = np.sqrt(np.maximum(m2 - m * m, 0.0))
        ca, cb = lab[..., 1] - 128.0, lab[..., 2] - 128.0
        if c.chroma_norm > 0:
            scale = c.chroma_norm / np.maximum(cv2.GaussianBlur(lab[..., 0], (0, 0), 2.0), c.chroma_min_l)
            ca, cb = ca * scale, cb * scale
        feats = np.dstack([light * c.l_weight, ca, cb, texture * c.texture_weight])
        return cv2.GaussianBlur(feats, (0, 0), c.blur_sigma) if c.blur_sigma > 0 else feats

    def _seed_model(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c = self.config
        floor = np.diag(np.asarray(c.floor, np.float64) ** 2)
        mu = np.median(s, axis=0)
        cov = np.cov(s, rowvar=False) + floor
        if c.trim > 0 and len(s) > 20:
            d2 = np.einsum("ni,ij,nj->n", s - mu, np.linalg.inv(cov), s - mu)
            keep = s[d2 <= np.quantile(d2, 1.0 - c.trim)]
            mu = keep.mean(0)
            cov = np.cov(keep, rowvar=False) + floor
        return mu, np.linalg.inv(cov)

    def similarity(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(similarity in [0,1], seed mask) at working resolution; pixels too dark to judge are NaN."""
        lab = self._lab(rgb)
        return self._similarity(lab, light=self._light(lab))

    def _seed_mask(self, shape: tuple[int, int]) -> np.ndarray:
        c = self.config
        wh, ww = shape
        seed = np.zeros((wh, ww), bool)
        sw, sh = max(2, round(ww * c.seed_width)), max(2, round(wh * c.seed_height))
        x0 = (ww - sw) // 2
        seed[wh - sh :, x0 : x0 + sw] = True
        return seed

    @staticmethod
    def _distance(f: np.ndarray, model: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        mu, icov = model
        diff = (f - mu.astype(np.float32)).reshape(-1, f.shape[2])
        d2 = np.einsum("ni,ij,nj->n", diff, icov.astype(np.float32), diff).reshape(f.shape[:2])
        return np.sqrt(np.maximum(d2, 0.0))

    @staticmethod
    def _light(lab: np.ndarray) -> np.ndarray:
        """Blurred lightness: what the dark, clipped and sun-washed tests judge (one blur per frame)."""
        return cv2.GaussianBlur(lab[..., 0], (0, 0), 1.5)

    def _similarity(
        self, lab: np.ndarray, on_crossing: bool | None = None, light: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``on_crossing``: None = a single image (no memory); else whether the seed lies on a crossing,
        which decides whether this seed is remembered as the walkway or the remembered one is used too.
        ``light``: :meth:`_light` of ``lab`` (needed when ``dark_l`` or ``glare_l`` is on)."""
        c = self.config
        f = self._features(lab)
        seed = self._seed_mask(lab.shape[:2])
        model = self._seed_model(f[seed].astype(np.float64))
        d = self._distance(f, model)
        self._prefer = self._crossing_road = None
        if on_crossing is not None and c.walkway_memory:
            # a few frames of hysteresis: the asphalt between the last stripe and the far kerb is no walkway
            self._crossing_frames = c.crossing_hold if on_crossing else max(0, self._crossing_frames - 1)
            if self._crossing_frames == 0:
                if not self._walkways or not self._off_walkway(f, seed, d, lab, light):
                    self._walkways.append(model)
                    if light is not None:
                        self._walkway_light.append(float(np.median(light[seed])))
            elif self._walkways:
                dw = self._distance(f, self._walkway())
                if on_crossing and c.crossing_road_value < 1.0 and light is not None and self._walkway_light:
                    # road: unlike the walkway and much darker than it (asphalt; a sidewalk in another
                    # light, like the paint under the seed, is not); only while the stripes are under the
                    # robot: looking along them, or standing on a wide one, they cannot tell road from
                    # crossing asphalt
                    dark = light < c.crossing_dark * float(np.median(self._walkway_light))
                    self._crossing_road = (dw >= c.threshold) & dark
                d = np.minimum(d, dw)
        sim = (1.0 / (1.0 + np.exp(np.minimum(3.0 * (d - c.threshold) / c.threshold, 50.0)))).astype(np.float32)
        if c.dark_l > 0 or c.glare_l > 0:
            assert light is not None
            if c.dark_l > 0:
                sim[(light < c.dark_l) & ~seed] = np.nan
            if c.glare_l > 0:
                # clipped by the sun (a path toward a low sun, glare): no colour left to judge
                clipped = light >= c.glare_l
                sim[clipped & ~seed] = np.nan
                if c.sun_radius > 0:
                    sim[self._sun_washed(light, clipped, seed) & ~seed] = np.nan
        if self._is_night(lab):
            # a lamp-lit night frame: beyond the cone, rain and sensor noise lift the dark above dark_l,
            # but ground far dimmer than the lit seed is unseen, not seen to be an obstacle
            # (outside the lit area's convex hull: a dark obstacle standing in the cone stays an obstacle)
            local = cv2.GaussianBlur(lab[..., 0], (0, 0), 3.0)
            lit = (local >= c.night_rel * float(np.median(lab[..., 0][seed]))).astype(np.uint8)
            _n, labels = cv2.connectedComponents(lit | seed.astype(np.uint8), connectivity=8)
            ids = np.unique(labels[seed])
            pts = cv2.findNonZero(np.isin(labels, ids[ids > 0]).astype(np.uint8))
            cone = np.zeros_like(lit)
            if pts is not None:
                cv2.fillConvexPoly(cone, cv2.convexHull(pts), 1)
            if c.night_rim > 0:
                # the rim of the beam, where the light falls off, is too dim to judge: without this the
                # path at the lamp's edge (and beside the robot, below the beam) reads as a wall
                k = max(3, round(c.night_rim * lab.shape[1]) | 1)
                cone = cv2.erode(cone, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
            sim[(cone == 0) & ~seed] = np.nan
        return sim, seed

    def _off_walkway(
        self, f: np.ndarray, seed: np.ndarray, d: np.ndarray, lab: np.ndarray, light: np.ndarray | None
    ) -> bool:
        """Whether the seed has left the remembered walkway; if so and the walkway is in view, ``d`` takes
        the walkway's distance too (both count as ground) and ``_prefer`` marks what is more like the
        walkway than like the seed. True holds this seed out of the memory."""
        c = self.config
        if c.off_walkway_d <= 0:
            return False
        dw = self._distance(f, self._walkway())
        if float(np.median(dw[seed])) <= c.off_walkway_d:
            self._off_frames = 0
            return False
        self._off_frames += 1
        hold = self._off_frames <= c.off_adopt or self._never_walkway(lab, light, seed)
        walk = dw < c.threshold
        if float(walk.mean()) >= c.off_visible:
            self._prefer = walk | (dw <= d)
            np.minimum(d, dw, out=d)
        return hold

    def _never_walkway(self, lab: np.ndarray, light: np.ndarray | None, seed: np.ndarray) -> bool:
        """A seed that does not become the walkway however long the robot stands on it: vegetation, or
        ground far darker than the remembered walkway (the road beside a sidewalk)."""
        c = self.config
        if c.adopt_green_a < 0 and float(np.median(lab[..., 1][seed])) - 128.0 < c.adopt_green_a:
            return True
        if c.adopt_dark > 0 and light is not None and self._walkway_light:
            return float(np.median(light[seed])) < c.adopt_dark * float(np.median(self._walkway_light))
        return False

    def _is_night(self, lab: np.ndarray) -> bool:
        return self.config.night_l > 0 and float(np.median(lab[..., 0])) < self.config.night_l

    def _glints(self, region: np.ndarray, light: np.ndarray, seed: np.ndarray) -> np.ndarray:
        """Non-region far brighter than the ground under the robot: at night, the lamp's own reflection on
        wet ground (a hole half a metre ahead) and the beam's hot spot a few metres out (reaching into
        the region from its far edge). Their colour is the lamp's, not the ground's, so they read as an
        obstacle on every frame; they are unknown instead (the map has seen that ground from farther
        away, before the glint moved onto it). A dark obstacle in the beam stays an obstacle."""
        bright = float(np.median(light[seed])) + self.config.night_glint_dl
        # the hot spot where the beam meets the ground reaches into the region from its far edge
        out = (region == 0) & (light >= bright)
        labels, _stats, hole = self._holes(region)
        glint = [k for k in np.flatnonzero(hole) if float(np.median(light[labels == k])) >= bright]
        return out | np.isin(labels, glint) if glint else out

    def _sun_washed(self, light: np.ndarray, clipped: np.ndarray, seed: np.ndarray) -> np.ndarray:
        """Pixels washed out by the sun's bloom: near a clipped sun in the upper image and much brighter
        than the ground under the robot. The bloom adds a bright yellow haze, so the path toward a low
        sun no longer looks like the path under the robot; that is unknown ground, not an obstacle."""
        c = self.config
        h, w = light.shape
        upper = clipped.copy()
        upper[int(0.4 * h) :] = False  # the sun is in the sky: the upper part of the frame
        n, _labels, stats, cents = cv2.connectedComponentsWithStats(upper.astype(np.uint8), connectivity=8)
        if n <= 1:
            return np.zeros_like(clipped)
        k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        if stats[k, cv2.CC_STAT_AREA] < 0.002 * h * w:
            return np.zeros_like(clipped)  # a few white pixels, no sun
        sx, sy = cents[k]
        yy, xx = np.mgrid[0:h, 0:w]
        near = (xx - sx) ** 2 + (yy - sy) ** 2 < (c.sun_radius * w) ** 2
        return near & (light > float(np.median(light[seed])) + c.sun_dl)

    def _zebra(self, lab: np.ndarray) -> np.ndarray:
        """Pixels of zebra-crossing texture: neutral colours alternating bright and dark along the row,
        tested at three window widths (stripes near the camera are several times wider than far ones)."""
        c = self.config
        light = cv2.GaussianBlur(lab[..., 0], (0, 0), 0.8)
        chroma = np.hypot(lab[..., 1] - 128.0, lab[..., 2] - 128.0)
        found = np.zeros(light.shape, np.uint8)
        for scale in (1.0, 2.0, 4.0):
            k = max(5, round(c.zebra_window * scale * lab.shape[1]) | 1)
            row = np.ones((1, k), np.uint8)
            hi, lo = cv2.dilate(light, row), cv2.erode(light, row)
            share = cv2.blur((light > (hi + lo) / 2).astype(np.float32), (k, 1))
            neutral = cv2.blur((chroma < 12).astype(np.float32), (k, 3)) > 0.9
            m = (hi - lo > c.zebra_contrast) & (share > 0.2) & (share < 0.8) & neutral & (hi > 140) & (lo < 120)
            # only between stripes: paint within half a window on *both* sides (not the road past the last)
            paint = ((light > (hi + lo) / 2) & (light > 140)).astype(np.uint8)
            h = k // 2 + 1
            left = cv2.dilate(paint, np.ones((1, h), np.uint8), anchor=(h - 1, 0))
            right = cv2.dilate(paint, np.ones((1, h), np.uint8), anchor=(0, 0))
            # at the robot's feet a stripe may run out of the image: there the border stands in for it
            near = round(c.zebra_near * light.shape[0])
            if near > 0:
                left[-near:, :h] = 1
                right[-near:, -h:] = 1
            found |= (m & (left > 0) & (right > 0)).astype(np.uint8)
        k = max(5, round(c.zebra_window * lab.shape[1]) | 1)
        found = cv2.morphologyEx(found, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_RECT, (k, 3)))
        _n, labels, stats, _ = cv2.connectedComponentsWithStats(found, connectivity=8)
        # a crossing seen from the kerb is a wide band: drop specks and tall narrow things (poles, windows)
        ok = (stats[:, cv2.CC_STAT_AREA] >= 0.002 * found.size) & (stats[:, cv2.CC_STAT_WIDTH] >= stats[:, 3] * 1.5)
        ok[0] = False
        return ok[labels]

    @staticmethod
    def _holes(region: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Components of the non-region (4-connected): (labels, stats, is_hole per label). A hole is one
        the region encloses: it touches no image border. Label 0 is the region itself, never a hole."""
        _n, labels, stats, _ = cv2.connectedComponentsWithStats((region == 0).astype(np.uint8), connectivity=4)
        h, w = region.shape
        x, y, bw, bh = (stats[:, i] for i in range(4))
        hole = ~((x == 0) | (y == 0) | (x + bw == w) | (y + bh == h))
        hole[0] = False
        return labels, stats, hole

    def _fill_small_holes(self, region: np.ndarray) -> np.ndarray:
        labels, stats, hole = self._holes(region)
        fill = hole & (stats[:, cv2.CC_STAT_AREA] < self.config.hole_frac * region.size)
        return np.where(fill[labels], 1, region).astype(np.uint8) if fill.any() else region

    @staticmethod
    def _join_clipped(region: np.ndarray, clipped: np.ndarray) -> np.ndarray:
        """Over-exposed blobs mostly surrounded by the region join it: the robot's own lamp clipping a pale
        sidewalk is still sidewalk. Clipped ground that runs into clipped sky (a path toward a low sun)
        borders mostly non-region pixels and stays out (and unknown)."""
        # grown by 2.5 % of the width: the blob's fringe (blurred features, texture) is neither clipped nor
        # like the seed
        k = max(3, round(0.05 * clipped.shape[1]) | 1)
        clipped = cv2.dilate(clipped.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))) > 0
        n, labels = cv2.connectedComponents((clipped & (region == 0)).astype(np.uint8), connectivity=4)
        if n <= 1:
            return region
        grown = cv2.dilate(labels.astype(np.float32), np.ones((3, 3), np.uint8)).astype(np.int64)
        ring = (labels == 0) & (grown > 0)
        inside = np.bincount(grown[ring], weights=region[ring].astype(np.float64), minlength=n)
        total = np.bincount(grown[ring], minlength=n)
        join = inside / np.maximum(total, 1) > 0.6
        join[0] = False
        return np.where(join[labels], 1, region).astype(np.uint8)

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        rgb = check_rgb(rgb)
        h, w = rgb.shape[:2]
        lab = self._lab(rgb)
        zebra = self._zebra(lab) if self.config.zebra else None
        on_crossing = zebra is not None and zebra[self._seed_mask(zebra.shape)].mean() >= self.config.zebra_seed
        light = self._light(lab)
        sim, seed = self._similarity(lab, on_crossing, light)
        dark = np.isnan(sim)
        cand = (np.nan_to_num(sim, nan=0.0) >= 0.5).astype(np.uint8)
        crossing_road = None
        if self._crossing_road is not None:
            # asphalt beside the crossing looks like the seed; only the crossing's own (below) may join.
            # At the robot's feet asphalt is the crossing's own (its outer gaps have paint on one side
            # only, and the zebra test misses them): walling them off narrows the way across
            crossing_road = self._crossing_road & ~seed
            crossing_road[-round(self.config.zebra_near * lab.shape[0]) :] = False
            cand[crossing_road] = 0
        if zebra is not None:
            g = round(self.config.zebra_bridge * lab.shape[0])
            if g > 1:  # the asphalt between a kerb and the stripes: a short gap with ground on either side
                col, z = np.ones((g, 1), np.uint8), zebra.astype(np.uint8)
                ground = np.vstack([cand, np.ones((g, cand.shape[1]), np.uint8)])  # the robot stands below the image
                ground_below = cv2.dilate(ground, col, anchor=(0, 0))[: cand.shape[0]] > 0
                ground_above = cv2.dilate(cand, col, anchor=(0, g - 1)) > 0
                zebra_above = cv2.dilate(z, col, anchor=(0, g - 1)) > 0
                zebra_below = cv2.dilate(z, col, anchor=(0, 0)) > 0
                zebra = zebra | (zebra_above & ground_below) | (zebra_below & ground_above)
            cand[zebra] = 1
        cand[seed] = 1
        _, labels = cv2.connectedComponents(cand, connectivity=4)
        keep = np.unique(labels[seed & (cand > 0)])
        region = np.isin(labels, keep[keep > 0]).astype(np.uint8)
        if self.config.close_px > 1:
            k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (self.config.close_px, self.config.close_px))
            region = cv2.morphologyEx(region, cv2.MORPH_CLOSE, k)
        if self.config.hole_frac > 0:
            region = self._fill_small_holes(region)
        if self.config.glare_l > 0:
            region = self._join_clipped(region, light >= self.config.glare_l)
        out = np.where(region > 0, 0.5 + 0.5 * np.nan_to_num(sim, nan=0.0), 0.45 * sim).astype(np.float32)
        if self._prefer is not None:  # off the walkway: ground only like the seed is worth less than the path
            less = (region > 0) & ~self._prefer
            out[less] = np.minimum(out[less], self.config.off_value)
        if crossing_road is not None:
            road = crossing_road if zebra is None else crossing_road & ~zebra
            out[road] = np.minimum(out[road], self.config.crossing_road_value)
        if zebra is not None:
            on = zebra & (region > 0)
            out[on] = np.maximum(out[on], self.config.zebra_value)
        out[dark & (region == 0)] = np.nan
        if self.config.night_glint_dl > 0 and self._is_night(lab):
            out[self._glints(region, light, seed)] = np.nan
        return np.clip(cv2.resize(out, (w, h), interpolation=cv2.INTER_LINEAR), 0.0, 1.0)
