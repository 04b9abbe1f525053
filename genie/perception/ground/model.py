"""The ground model: a small learned per-pixel classifier on frame-relative features, kept to
the ground the robot can reach.

1. :func:`~genie.perception.ground.features.frame_features` on a 96 px wide copy of the frame;
2. the shipped :class:`~genie.perception.ground.mlp.PixelClassifier` gives P(reachable ground);
3. with a known camera, ground cannot rise above the horizon: where the classifier's ground continues
   above it, that surface stands upright (a facade the colour of the pavement) and is cut down to its
   foot (:class:`~genie.perception.wall_cue.WallCue`, on the classifier's output *before* the horizon
   cut, which would otherwise hide exactly that evidence); then nothing above the horizon is ground
   (its ray never meets the ground plane);
4. opt-in (``crossings=ZEBRA``): zebra crossings (paint and asphalt alternating, found by the classical
   model's stripe test) that touch the reachable ground are ground. The dark stripes look nothing like
   the pavement the seed stands on, and the classifier alone reads most of a simulated crossing as
   blocked (0/5 checkpoints on city_junctions at 600 s, 3/5 with the test). It is off by default because
   on the real development frames the stripe test fires on tiled corridor floors: IoU 0.947 → 0.765 on
   the corridors, 0.958 → 0.895 overall;
5. only ground connected to the seed patch is reachable: what the classifier calls ground beyond a
   wall or across a lawn keeps a fraction of its score, so the planner sees it as poor, not as open.

Stateless (each frame on its own), about 16 ms a 512 × 288 frame on one core, wall cue included
(``genie bench ground``); the weights are 19×32×16×1
numbers in ``weights.npz`` beside this file, rebuilt by ``genie train ground``.
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from genie.geometry.camera_model import CameraModel
from genie.geometry.mount import CameraMount
from genie.perception.base import check_rgb
from genie.perception.classical.config import ClassicalConfig
from genie.perception.classical.features import work_lab
from genie.perception.classical.zebra import bridge_kerb_gaps, zebra_mask
from genie.perception.frame_geometry import below_horizon
from genie.perception.ground.exposure import unexposed
from genie.perception.ground.features import NAMES, frame_features, seed_mask, work_size
from genie.perception.ground.mlp import PixelClassifier
from genie.perception.wall_cue import WallCue, WallCueConfig

WEIGHTS = Path(__file__).with_name("weights.npz")
#: the wall cue works at this width (its thresholds are in pixels of a 256 px wide frame)
WALL_CUE_WIDTH = 256
WALL_CUE = WallCueConfig()  #: the wall cue's default settings (the navigator's own, see NavigatorConfig)
#: the stripe test of the classical model (its sizes are px of its 256 px wide working frame)
ZEBRA = ClassicalConfig()


def weights_path() -> Path:
    """$GENIE_GROUND_WEIGHTS (e.g. a `genie distill` result) or the shipped weights."""
    return Path(os.environ.get("GENIE_GROUND_WEIGHTS") or WEIGHTS)


class GroundModel:
    """``predict(rgb) -> HxW float32 in [0, 1]``; pass the camera to use the horizon it implies."""

    def __init__(
        self,
        classifier: PixelClassifier | None = None,
        camera: CameraModel | None = None,
        mount: CameraMount | None = None,
        unreachable_gain: float = 0.3,
        unknown_unexposed: bool = True,
        wall_cue: WallCueConfig | None = WALL_CUE,
        crossings: ClassicalConfig | None = None,
    ) -> None:
        if classifier is None:
            path = weights_path()
            if not path.is_file():
                raise FileNotFoundError(f"ground model weights {path} not found (GENIE_GROUND_WEIGHTS?)")
            classifier = PixelClassifier.load(path)
        self.classifier = classifier
        if tuple(self.classifier.features) != NAMES:
            raise ValueError(
                f"ground model weights were fitted on features {self.classifier.features}, "
                f"this code computes {NAMES}: retrain with `genie train ground`"
            )
        if (camera is None) != (mount is None):
            raise ValueError("give both camera and mount, or neither")
        self.camera, self.mount = camera, mount
        self.unreachable_gain = unreachable_gain
        self.unknown_unexposed = unknown_unexposed  #: too dark / clipped / sun-washed and unreachable → NaN
        #: with a known camera: cut upright surfaces the classifier calls ground (None = off)
        self.wall_cue = wall_cue
        self.crossings = crossings  #: the zebra-crossing test's settings (None = off)
        self._horizon: dict[tuple[int, int], np.ndarray] = {}
        self._cues: dict[tuple[int, int], WallCue] = {}

    def _below_horizon(self, w: int, h: int) -> np.ndarray | None:
        if self.camera is None or self.mount is None:
            return None
        if (w, h) not in self._horizon:
            self._horizon[(w, h)] = below_horizon(self.camera.scaled(w, h), self.mount)
        return self._horizon[(w, h)]

    def probability(self, rgb: np.ndarray) -> np.ndarray:
        """P(ground) at the working size, before reachability: upright surfaces and everything above the
        horizon are 0 when the camera is known."""
        return self._probability(rgb)[0]

    def _probability(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(P(ground) as :meth:`probability` gives it, the upright surfaces cut from it)."""
        p = self._raw_probability(rgb)
        below = self._below_horizon(p.shape[1], p.shape[0])
        walls = np.zeros(p.shape, bool)
        if below is not None:
            walls = self._walls(rgb, p)
            p[walls] = 0.0
            p[~below] = 0.0
        return p, walls

    def _raw_probability(self, rgb: np.ndarray) -> np.ndarray:
        """The classifier's P(ground) at the working size, the sky and walls above the horizon included."""
        f = frame_features(rgb)
        h, w = f.shape[:2]
        return self.classifier.probability(f.reshape(-1, f.shape[2])).reshape(h, w)

    def _walls(self, rgb: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Bool mask (working size) of pixels below the horizon on a surface whose ground rises above it.

        Why here and not only in the navigator: the navigator's wall cue looks for traversable pixels
        above the horizon, and this model's horizon cut leaves none, so a facade the classifier takes
        for pavement would reach the planner as open ground (the robot then drives into it)."""
        if self.wall_cue is None or self.camera is None or self.mount is None:
            return np.zeros(p.shape, bool)
        h0, w0 = rgb.shape[:2]
        size = (min(WALL_CUE_WIDTH, w0), max(16, round(h0 * min(WALL_CUE_WIDTH, w0) / w0)))
        if size not in self._cues:
            self._cues[size] = WallCue(self.camera.scaled(*size), self.mount, self.wall_cue)
        small = cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)
        walls = self._cues[size].walls(small, cv2.resize(p, size, interpolation=cv2.INTER_LINEAR))
        if not walls.any():
            return np.zeros(p.shape, bool)
        share = cv2.resize(walls.astype(np.float32), (p.shape[1], p.shape[0]), interpolation=cv2.INTER_AREA)
        return share >= 0.5

    def _zebra(self, rgb: np.ndarray, ground: np.ndarray) -> np.ndarray:
        """Bool mask (working size) of zebra-crossing texture, grown over the short asphalt gap between
        a kerb and the first stripe where ``ground`` is on the other side."""
        if self.crossings is None:
            return np.zeros(ground.shape, bool)
        found = zebra_mask(work_lab(rgb, self.crossings), self.crossings)
        if not found.any():
            return np.zeros(ground.shape, bool)
        share = cv2.resize(found.astype(np.float32), ground.shape[::-1], interpolation=cv2.INTER_AREA)
        return bridge_kerb_gaps(share >= 0.5, ground, self.crossings)

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        rgb = check_rgb(rgb)
        h0, w0 = rgb.shape[:2]
        p, walls = self._probability(rgb)
        ground = (p > 0.5).astype(np.uint8)
        seed = seed_mask(p.shape)
        reachable = _connected_to(ground > 0, seed)
        out = np.where(reachable, p, p * self.unreachable_gain).astype(np.float32)
        zebra = self._zebra(rgb, ground) & ~walls
        below = self._below_horizon(p.shape[1], p.shape[0])
        if below is not None:
            zebra &= below  # rows of windows on a facade alternate like stripes; a crossing is on the ground
        if self.crossings is not None and zebra.any():
            # a crossing that touches the robot's ground is the way across; it joins no more than itself:
            # through it the classifier's road-like asphalt beside the crossing would join too
            touching = cv2.dilate(reachable.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
            on = _connected_to(zebra, (touching | seed) & zebra)
            out[on] = np.maximum(out[on], self.crossings.zebra_value)
            reachable = reachable | on
        if self.unknown_unexposed:
            small = cv2.resize(rgb, (p.shape[1], p.shape[0]), interpolation=cv2.INTER_AREA)
            out[unexposed(small, seed) & ~reachable & ~seed & ~walls] = np.nan  # a wall is known, not unknown
        assert out.shape == p.shape and work_size(w0, h0) == (p.shape[1], p.shape[0])
        return np.clip(cv2.resize(out, (w0, h0), interpolation=cv2.INTER_LINEAR), 0.0, 1.0)


def _connected_to(mask: np.ndarray, start: np.ndarray) -> np.ndarray:
    """The pixels of ``mask`` 8-connected to a pixel of ``mask & start``."""
    n, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    keep = np.zeros(n, bool)
    keep[np.unique(labels[start & mask])] = True
    keep[0] = False
    return keep[labels]
