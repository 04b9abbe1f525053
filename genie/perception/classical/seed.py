"""The seed: the patch at the bottom centre where the wheels are about to go, and its robust statistics, which
every other pixel is measured against (a Mahalanobis distance in seed standard deviations)."""

from __future__ import annotations

import numpy as np

from genie.perception.classical.config import ClassicalConfig

#: a seed model: the feature mean and the inverse covariance (with the per-feature floor added)
SeedModel = tuple[np.ndarray, np.ndarray]


def seed_mask(shape: tuple[int, int], c: ClassicalConfig) -> np.ndarray:
    wh, ww = shape
    seed = np.zeros((wh, ww), bool)
    sw, sh = max(2, round(ww * c.seed_width)), max(2, round(wh * c.seed_height))
    x0 = (ww - sw) // 2
    seed[wh - sh :, x0 : x0 + sw] = True
    return seed


def seed_model(s: np.ndarray, c: ClassicalConfig) -> SeedModel:
    """Fitted twice: the farthest ``trim`` of the seed pixels are dropped before the refit, so a seed that
    clips a kerb or a grass edge still describes the path."""
    floor = np.diag(np.asarray(c.floor, np.float64) ** 2)
    mu = np.median(s, axis=0)
    cov = np.cov(s, rowvar=False) + floor
    if c.trim > 0 and len(s) > c.trim_min_px:
        d2 = np.einsum("ni,ij,nj->n", s - mu, np.linalg.inv(cov), s - mu)
        keep = s[d2 <= np.quantile(d2, 1.0 - c.trim)]
        mu = keep.mean(0)
        cov = np.cov(keep, rowvar=False) + floor
    return mu, np.linalg.inv(cov)


def seed_distance(f: np.ndarray, model: SeedModel) -> np.ndarray:
    """Per-pixel Mahalanobis distance of the features ``f`` from ``model``."""
    mu, icov = model
    diff = (f - mu.astype(np.float32)).reshape(-1, f.shape[2])
    d2 = mahalanobis2(diff, icov.astype(np.float32)).reshape(f.shape[:2])
    return np.sqrt(np.maximum(d2, 0.0))


def mahalanobis2(diff: np.ndarray, icov: np.ndarray) -> np.ndarray:
    """``einsum("ni,ij,nj->n", diff, icov, diff)`` for float32, bit for bit, in a fraction of its time.

    The three-operand einsum runs a scalar loop per pixel. Its sum, for each pixel, is the i-major, j-minor
    sum of ``(diff_i * icov_ij) * diff_j`` in float32, from zero; the same sum here goes a whole feature plane
    at a time (contiguous planes, one scratch array), so every rounding, and so every mask, stays the same.
    """
    planes = np.ascontiguousarray(diff.T)
    acc = np.zeros(planes.shape[1], np.float32)
    term = np.empty_like(acc)
    for i in range(planes.shape[0]):
        for j in range(planes.shape[0]):
            np.multiply(planes[i], icov[i, j], out=term)
            term *= planes[j]
            acc += term
    return acc
