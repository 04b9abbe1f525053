"""What a pixel is compared to the seed by: chroma (the most reliable cue), lightness relative to the local
illumination (so shadows, glare and a lamp's fall-off do not read as a change of surface) and local texture,
all on one small Lab frame made once per image."""

from __future__ import annotations

import cv2
import numpy as np

from genie.perception.classical.config import ClassicalConfig


def work_lab(rgb: np.ndarray, c: ClassicalConfig) -> np.ndarray:
    """The frame at working resolution in Lab (float32, OpenCV's 8-bit scale), made once per frame."""
    h, w = rgb.shape[:2]
    ww = min(c.work_width, w)
    wh = max(8, round(h * ww / w))  # a very wide image still keeps rows for the seed and the blurs
    small = cv2.resize(rgb, (ww, wh), interpolation=cv2.INTER_AREA)
    return cv2.cvtColor(small, cv2.COLOR_RGB2LAB).astype(np.float32)


def features(lab: np.ndarray, c: ClassicalConfig) -> np.ndarray:
    """HxWx4 float32: weighted relative lightness, chroma a and b, weighted texture; smoothed so the grain of
    asphalt or paving does not break the region into speckle."""
    light = lab[..., 0]
    if c.illum_sigma > 0:
        s = c.illum_sigma * lab.shape[1]
        base = cv2.GaussianBlur(light, (0, 0), s) + c.illum_offset_l
        light = 100.0 * np.log((light + c.illum_offset_l) / base)  # the log ratio in percent
    else:
        light = light.copy()
    m = cv2.GaussianBlur(lab[..., 0], (0, 0), c.texture_sigma_px)
    m2 = cv2.GaussianBlur(lab[..., 0] * lab[..., 0], (0, 0), c.texture_sigma_px)
    texture = np.sqrt(np.maximum(m2 - m * m, 0.0))
    ca, cb = lab[..., 1] - 128.0, lab[..., 2] - 128.0
    if c.chroma_norm > 0:
        scale = c.chroma_norm / np.maximum(cv2.GaussianBlur(lab[..., 0], (0, 0), c.chroma_l_sigma_px), c.chroma_min_l)
        ca, cb = ca * scale, cb * scale
    feats = np.dstack([light * c.l_weight, ca, cb, texture * c.texture_weight])
    return cv2.GaussianBlur(feats, (0, 0), c.blur_sigma) if c.blur_sigma > 0 else feats
