"""The fast clustering pieces agree with scikit-learn; branch choice beats the authors' method."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.cluster import KMeans
from sklearn.metrics import pairwise_distances, silhouette_score

from genie.planning import Planner
from genie.planning.fusion import assign_to_centres, batched_kmeans, cluster_paths, farthest_first, silhouette
from genie.planning.reference import ReferencePlanner, build_reference_bank
from genie.planning.scenes import evaluation_set


def branchy_points(seed: int, n_per: int = 40, dims: int = 22) -> np.ndarray:
    """Three well-separated blobs plus a loose one, like waypoint vectors of paths into arms."""
    rng = np.random.default_rng(seed)
    centres = rng.normal(scale=30.0, size=(4, dims))
    spread = [2.0, 3.0, 2.5, 8.0]
    return np.concatenate([c + rng.normal(scale=s, size=(n_per, dims)) for c, s in zip(centres, spread, strict=True)])


@pytest.mark.parametrize("seed", range(5))
def test_silhouette_equals_scikit_learn(seed):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(60, 5))
    labels = rng.integers(0, 3, size=60)
    labels[:3] = [0, 1, 2]
    d = pairwise_distances(x)
    assert silhouette(d, labels) == pytest.approx(silhouette_score(x, labels), abs=1e-9)


def test_silhouette_handles_singletons_like_scikit_learn():
    x = np.array([[0.0], [0.1], [5.0], [9.0]])
    labels = np.array([0, 0, 1, 2])
    assert silhouette(pairwise_distances(x), labels) == pytest.approx(silhouette_score(x, labels), abs=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_batched_kmeans_matches_scikit_learn_inertia(seed):
    x = branchy_points(seed)
    d = pairwise_distances(x)
    result = cluster_paths(x, d, max_k=4, iterations=50, k1_weight=1e-4, n_init=8)
    for k in (2, 3, 4):
        ref = KMeans(n_clusters=k, n_init=10, random_state=0).fit(x)
        assert result.inertia[k] <= ref.inertia_ * 1.02, k  # as good as 10 random restarts
    labels, inertia = batched_kmeans(x, [farthest_first(x, d, 4)], iterations=50)
    assert len(np.unique(labels[0])) == 4
    assert inertia[0] == pytest.approx(KMeans(n_clusters=4, n_init=10, random_state=0).fit(x).inertia_, rel=1e-6)


def test_cluster_paths_picks_the_number_of_blobs():
    x = branchy_points(0)
    result = cluster_paths(x, pairwise_distances(x), max_k=4, iterations=50, k1_weight=1e-4)
    assert result.k == 4
    best_sklearn = max(
        range(2, 5), key=lambda k: silhouette_score(x, KMeans(n_clusters=k, n_init=10, random_state=0).fit_predict(x))
    )
    assert result.k == best_sklearn


def test_assign_to_centres_puts_points_in_their_blob():
    x = branchy_points(1)
    labels = np.repeat(np.arange(4), 40)
    sample = np.arange(0, 160, 4)
    assert np.array_equal(assign_to_centres(x, x[sample], labels[sample]), labels)


@pytest.mark.slow
def test_branch_choice_toward_the_goal_beats_the_authors_planner():
    """What the planner is judged on: the share of junction maps where it takes the goal's arm."""
    scenes = evaluation_set(40, seed=11)
    ours = Planner()
    reference = ReferencePlanner(bank=build_reference_bank())
    hit_ours = np.mean(
        [s.path_is_correct(ours.plan(s.traversability, s.goal_xy_m, s.resolution_m).path_xy_m) for s in scenes]
    )
    hit_ref = np.mean(
        [s.path_is_correct(reference.plan(s.traversability, s.goal_xy_m, s.resolution_m).path_xy_m) for s in scenes]
    )
    assert hit_ours >= 0.9
    assert hit_ours > hit_ref + 0.3
