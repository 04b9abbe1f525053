"""The walkway the robot is following, remembered between frames (the typical seed of recent frames off
crossings): on a zebra crossing, ground like it counts too (the far kerb leads to it), and when the seed has
left it for the verge while it is still in view, the path is preferred over what is only like the seed."""

from __future__ import annotations

from collections import deque

import numpy as np

from genie.perception.classical.config import ClassicalConfig
from genie.perception.classical.seed import SeedModel, seed_distance


class WalkwayMemory:
    """Recent walkway seed models and their lightness, and how long the robot has been on a crossing or off
    the walkway; :meth:`update` folds one frame in and says how that frame's distances change."""

    def __init__(self, config: ClassicalConfig) -> None:
        self.config = config
        self.models: deque[SeedModel] = deque(maxlen=config.walkway_frames)
        self.lightness: deque[float] = deque(maxlen=config.walkway_frames)  #: their seeds' lightness
        self.crossing_frames = 0
        self.off_frames = 0

    def reset(self) -> None:
        self.models.clear()
        self.lightness.clear()
        self.crossing_frames = 0
        self.off_frames = 0

    def walkway(self) -> SeedModel:
        """The seed model typical of the last frames off crossings (their medoid): a kerb gap of a few
        frames, asphalt like the road, cannot become the walkway."""
        models = list(self.models)
        mus = np.array([m[0] for m in models])
        cost = np.abs(mus[:, None, :] - mus[None, :, :]).sum(axis=(1, 2))
        return models[int(np.argmin(cost))]

    def update(
        self,
        f: np.ndarray,
        seed: np.ndarray,
        model: SeedModel,
        d: np.ndarray,
        lab: np.ndarray,
        light: np.ndarray | None,
        on_crossing: bool,
    ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """One frame: remember its seed ``model`` as the walkway, or (on a crossing) let ground like the
        remembered walkway count too. Returns (``d``, prefer, crossing road): the seed distance with the
        walkway's folded in where it counts, the ground like the walkway when the seed has left it (None:
        no verdict), and on a crossing the road-like ground beside it (None: the rule is off or unjudged)."""
        c = self.config
        prefer = crossing_road = None
        # a few frames of hysteresis: the asphalt between the last stripe and the far kerb is no walkway
        self.crossing_frames = c.crossing_hold if on_crossing else max(0, self.crossing_frames - 1)
        if self.crossing_frames == 0:
            held = False
            if self.models:
                held, prefer = self._off_walkway(f, seed, d, lab, light)
            if not held:
                self.models.append(model)
                if light is not None:
                    self.lightness.append(float(np.median(light[seed])))
        elif self.models:
            dw = seed_distance(f, self.walkway())
            if on_crossing and c.crossing_road_value < 1.0 and light is not None and self.lightness:
                # road: unlike the walkway and much darker than it (asphalt; a sidewalk in another
                # light, like the paint under the seed, is not); only while the stripes are under the
                # robot: looking along them, or standing on a wide one, they cannot tell road from
                # crossing asphalt
                dark = light < c.crossing_dark * float(np.median(self.lightness))
                crossing_road = (dw >= c.threshold) & dark
            d = np.minimum(d, dw)
        return d, prefer, crossing_road

    def _off_walkway(
        self, f: np.ndarray, seed: np.ndarray, d: np.ndarray, lab: np.ndarray, light: np.ndarray | None
    ) -> tuple[bool, np.ndarray | None]:
        """Whether the seed has left the remembered walkway (True holds this seed out of the memory), and what
        is more like the walkway than like the seed when the walkway is in view (else None); then ``d`` takes
        the walkway's distance too, in place (both count as ground)."""
        c = self.config
        if c.off_walkway_d <= 0:
            return False, None
        dw = seed_distance(f, self.walkway())
        if float(np.median(dw[seed])) <= c.off_walkway_d:
            self.off_frames = 0
            return False, None
        self.off_frames += 1
        hold = self.off_frames <= c.off_adopt or self._never_walkway(lab, light, seed)
        walk = dw < c.threshold
        prefer = None
        if float(walk.mean()) >= c.off_visible:
            prefer = walk | (dw <= d)
            np.minimum(d, dw, out=d)
        return hold, prefer

    def _never_walkway(self, lab: np.ndarray, light: np.ndarray | None, seed: np.ndarray) -> bool:
        """A seed that does not become the walkway however long the robot stands on it: vegetation, or
        ground far darker than the remembered walkway (the road beside a sidewalk)."""
        c = self.config
        if c.adopt_green_a < 0 and float(np.median(lab[..., 1][seed])) - 128.0 < c.adopt_green_a:
            return True
        if c.adopt_dark > 0 and light is not None and self.lightness:
            return float(np.median(light[seed])) < c.adopt_dark * float(np.median(self.lightness))
        return False
