"""The seed distance's quadratic form is the three-operand einsum's, bit for bit: the classical model's masks,
and every lock-step run on them, do not depend on which of the two computes it."""

from __future__ import annotations

import numpy as np
import pytest

from genie.perception.classical.config import ClassicalConfig
from genie.perception.classical.features import features, work_lab
from genie.perception.classical.seed import mahalanobis2, seed_mask, seed_model


def _einsum(diff: np.ndarray, icov: np.ndarray) -> np.ndarray:
    return np.einsum("ni,ij,nj->n", diff, icov, diff)


@pytest.mark.parametrize("seed", range(20))
def test_random_features_match_einsum_exactly(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 40000))
    diff = (rng.normal(size=(n, 4)) * rng.uniform(0.01, 100, 4) + rng.normal(size=4) * 50).astype(np.float32)
    a = rng.normal(size=(4, 4))
    icov = ((a @ a.T + np.eye(4) * rng.uniform(1e-3, 1)) * rng.uniform(1e-4, 1)).astype(np.float32)
    np.testing.assert_array_equal(mahalanobis2(diff, icov), _einsum(diff, icov))


def test_rendered_frame_features_match_einsum_exactly() -> None:
    from genie.sim.scenarios import bundled, load_scenario
    from genie.sim.simulator import Simulator

    c = ClassicalConfig()
    sim = Simulator(load_scenario(bundled()["03_city_junctions"]))
    r = sim.renderer("front")
    route = sim.world.route_xy
    for i in np.linspace(0, len(route) - 2, 4).astype(int):
        x, y = route[i]
        yaw = float(np.arctan2(*(route[i + 1] - route[i])[::-1]))
        lab = work_lab(r.render(float(x), float(y), yaw).rgb, c)
        f = features(lab, c)
        mu, icov = seed_model(f[seed_mask(lab.shape[:2], c)].astype(np.float64), c)
        diff = (f - mu.astype(np.float32)).reshape(-1, f.shape[2])
        np.testing.assert_array_equal(
            mahalanobis2(diff, icov.astype(np.float32)), _einsum(diff, icov.astype(np.float32))
        )
