"""What the real 4G link and a cheap wide lens do to frames: rain streaks and drops, sun glare and
over-exposure, motion blur, sensor noise, vignetting, and strong JPEG compression.

Precomputed layers (noise, streaks, vignette) are cut from larger tiles with a per-frame offset drawn
from a seeded generator, so effects cost a few OpenCV calls per frame and a run is repeatable. The layers
are stored with three channels, pre-scaled, so each is one fused OpenCV pass over the frame (no numpy
broadcast temporaries); blur-heavy work (lens drops, bloom) runs at quarter resolution, where it is
cheap and looks the same.

Every size (streak length and density, drop radius, bloom and flare) is relative to the image width
(given in pixels of a 1024-px-wide frame), so a camera rendered at half resolution to save time sees the
same rain and the same sun, not drops and a bloom twice as large.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from genie.sim.environment import Environment


@dataclass
class FrameMotion:
    """Robot motion during the exposure."""

    v: float = 0.0
    w: float = 0.0


#: the frame width the effects' pixel sizes are given for
REFERENCE_WIDTH = 1024


class Effects:
    """Applies the link and lens artefacts for one camera size and environment."""

    def __init__(self, width: int, height: int, env: Environment, seed: int = 0, fx_px: float = 500.0) -> None:
        self.w, self.h, self.env, self.fx = width, height, env, fx_px
        self.scale = s = width / REFERENCE_WIDTH
        rng = np.random.default_rng(seed + 4242)
        self.noise = rng.normal(0, 1, (height + 64, width + 64)).astype(np.float32)
        yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
        r2 = ((xx - width / 2) / (width / 2)) ** 2 + ((yy - height / 2) / (height / 2)) ** 2
        self.vignette = (1.0 - 0.28 * np.clip(r2, 0, 2) / 2)[..., None].astype(np.float32)
        self.rain = None
        if env.weather == "rain":
            layer = np.zeros((height * 2, width), np.float32)
            # streaks stay 1 px thick at any size: s × as many, s × as long keep the share of the frame they cover
            for _ in range(max(1, round(1400 * s))):
                x, y = rng.uniform(0, width), rng.uniform(0, height * 2)
                length = rng.uniform(15, 60) * s
                cv2.line(
                    layer, (int(x), int(y)), (int(x + length * 0.12), int(y + length)), float(rng.uniform(0.3, 1)), 1
                )
            self.rain = cv2.GaussianBlur(layer, (3, 3), 0)
            drops = np.zeros((height, width), np.float32)
            for _ in range(18):
                cv2.circle(
                    drops,
                    (int(rng.uniform(0, width)), int(rng.uniform(0, height))),
                    max(1, int(rng.uniform(8, 30) * s)),
                    1.0,
                    -1,
                )
            self.drops = cv2.GaussianBlur(drops, (0, 0), 4 * s)[..., None]
            # streaks pre-scaled, three channels: one scaleAdd per frame
            self._streak3 = np.repeat(self.rain[..., None] * 70.0, 3, axis=2).astype(np.float32)
            # the drop mask is exactly 0 outside the blurred circles: blend only inside their boxes
            n, _lab, stats, _c = cv2.connectedComponentsWithStats((self.drops[..., 0] > 0).astype(np.uint8))
            self._drop_boxes = [(y, y + hh, x, x + ww) for x, y, ww, hh, _a in stats[1:n]]
        self.rng = rng
        sigma = 3.0 + (9.0 if env.is_night else 0.0)  # sensor noise: stronger in the dark
        self._noise3 = np.repeat(self.noise[..., None] * sigma, 3, axis=2)
        self._vignette3 = np.repeat(self.vignette, 3, axis=2)

    def apply(
        self, rgb: np.ndarray, frame_index: int, motion: FrameMotion, sun_px: tuple[float, float] | None
    ) -> np.ndarray:
        """Return a new uint8 frame with effects."""
        rng = np.random.default_rng(frame_index * 7919 + 17)
        img = rgb
        # motion blur: yaw smears horizontally, exposure ~ 1/60 s on a 4G webcam
        blur_px = int(min(25, abs(motion.w) * self.fx / 30.0 + abs(motion.v) * 3.0))
        if blur_px >= 2:
            img = cv2.blur(img, (blur_px, 1 + blur_px // 6))
        # -0.5: the final conversion rounds (the straightforward chain truncated)
        f = np.subtract(img, np.float32(0.5), dtype=np.float32)
        env = self.env
        h, w = self.h, self.w
        if sun_px is not None or env.glare > 0:
            strength = env.glare + (0.6 if sun_px is not None and env.weather == "clear" else 0.0)
            gain = 1.0 + 0.35 * strength
            if sun_px is not None:
                cv2.add(f, self._glare_layer(sun_px, strength), dst=f)
            cv2.addWeighted(f, gain, f, 0.0, 25 * env.glare, dst=f)
        if self.rain is not None:
            off = int(rng.integers(0, h))
            cv2.scaleAdd(f, 0.9, self._streak3[off : off + h], dst=f)
            # lens drops: the frame seen through a blur (sigma 5 px), quarter resolution then upsampled
            if min(w, h) >= 32:
                small = cv2.resize(f, (w // 4, h // 4), interpolation=cv2.INTER_AREA)
                blur = cv2.GaussianBlur(small, (0, 0), 1.15 * self.scale)
                blurred = cv2.resize(blur, (w, h), interpolation=cv2.INTER_LINEAR)
            else:  # too small to shrink
                blurred = cv2.GaussianBlur(f, (0, 0), 5 * self.scale)
            for y0, y1, x0, x1 in self._drop_boxes:
                fr, d = f[y0:y1, x0:x1], self.drops[y0:y1, x0:x1]
                fr += (blurred[y0:y1, x0:x1] - fr) * d
        ox, oy = int(rng.integers(0, 64)), int(rng.integers(0, 64))
        cv2.add(f, self._noise3[oy : oy + h, ox : ox + w], dst=f)
        return cv2.multiply(f, self._vignette3, dtype=cv2.CV_8U)

    def _glare_layer(self, sun_px: tuple[float, float], strength: float) -> np.ndarray:
        """Sun bloom and lens-flare ghosts, composed on small canvases of a fixed width (1/8 and 1/4 of the
        reference frame's) and upsampled once: the same look at any render resolution."""
        k8, k4 = (REFERENCE_WIDTH // 8) / self.w, (REFERENCE_WIDTH // 4) / self.w  # frame px → canvas px
        w8, h8 = REFERENCE_WIDTH // 8, max(1, round(self.h * k8))
        w4, h4 = REFERENCE_WIDTH // 4, max(1, round(self.h * k4))
        small = np.zeros((h8, w8), np.float32)
        cv2.circle(small, (int(sun_px[0] * k8), int(sun_px[1] * k8)), 3, 1.0, -1)
        bloom = cv2.resize(cv2.GaussianBlur(small, (0, 0), 9) * 9, (w4, h4), interpolation=cv2.INTER_LINEAR)
        # lens flare ghosts along the line through the image centre
        cx, cy = self.w / 2, self.h / 2
        ghosts = np.zeros((h4, w4), np.float32)
        for k, rad in ((0.5, 6), (-0.3, 10), (-0.8, 4)):
            gx, gy = int((cx + (sun_px[0] - cx) * k) * k4), int((cy + (sun_px[1] - cy) * k) * k4)
            cv2.circle(ghosts, (gx, gy), rad, 1.0, -1, cv2.LINE_AA)
        ghosts = cv2.GaussianBlur(ghosts, (0, 0), 1.5)
        layer = bloom[..., None] * (np.array([1.0, 0.95, 0.8], np.float32) * (255 * min(1.0, strength)))
        layer += ghosts[..., None] * (np.array([0.9, 1.0, 0.8], np.float32) * (45 * strength))
        return cv2.resize(layer, (self.w, self.h), interpolation=cv2.INTER_LINEAR)


def encode_jpeg(rgb: np.ndarray, quality: int) -> bytes:
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return buf.tobytes()


def encode_png(rgb: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()
