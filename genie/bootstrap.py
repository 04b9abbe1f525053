"""The percentile bootstrap every report in the project puts around its means (perception IoU, planner
accuracy, mission scores over worlds): one implementation, so the intervals mean the same everywhere."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def bootstrap_interval(
    values: Sequence[float] | np.ndarray, n: int = 2000, seed: int = 0, level: float = 0.95
) -> tuple[float, float]:
    """Percentile-bootstrap interval of the mean at ``level`` (``n`` resamples from a seeded generator,
    so a report repeats exactly); a single value gives a point, none gives NaNs. For a paired comparison
    pass the per-item differences."""
    v = np.asarray(values, np.float64)
    if v.size == 0:
        return (float("nan"), float("nan"))
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, v.size, size=(n, v.size))].mean(axis=1)
    tail = round((1.0 - level) / 2.0, 12)  # 0.025 exactly for 95 %, not 0.025000000000000022
    lo, hi = np.quantile(means, [tail, 1.0 - tail])
    return (float(lo), float(hi))
