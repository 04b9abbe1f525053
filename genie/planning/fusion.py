"""Path fusion: cluster the surviving paths, merge clusters that are one route, fuse each into a path.

k-means runs for every k = 2..K in one compiled call (:mod:`genie.planning.kernels`) and silhouettes
come from the bank's precomputed pairwise distances: scikit-learn's KMeans + silhouette_score cost
~50 ms per cycle here, this costs a fraction of one. The tests check both against scikit-learn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from genie.planning import kernels


@dataclass(frozen=True)
class Clustering:
    labels: np.ndarray  #: (n,) cluster id per surviving path, 0..k-1
    k: int
    scores: dict[int, float]  #: model-selection score per k (silhouette; k = 1: -inertia·weight)
    inertia: dict[int, float]


def farthest_first(features: np.ndarray, distances: np.ndarray, k: int) -> np.ndarray:
    """Deterministic k-means seeds: the path farthest from the mean, then farthest from all chosen."""
    features = np.ascontiguousarray(features, dtype=np.float64)
    index = np.arange(features.shape[0])
    return kernels.farthest_first(features, np.ascontiguousarray(distances, dtype=np.float64), index, int(k))


def kmeans_pp_seeds(distances: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """k-means++ seeding (D² sampling) from a precomputed distance matrix."""
    n = distances.shape[0]
    chosen = [int(rng.integers(n))]
    d2 = distances[chosen[0]] ** 2
    for _ in range(1, k):
        total = d2.sum()
        nxt = int(rng.choice(n, p=d2 / total)) if total > 0 else int(rng.integers(n))
        chosen.append(nxt)
        d2 = np.minimum(d2, distances[nxt] ** 2)
    return np.asarray(chosen)


def batched_kmeans(features: np.ndarray, seeds: list[np.ndarray], iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """Lloyd's algorithm for several runs at once (run i starts from the centres ``seeds[i]``, so it has
    k = len(seeds[i])). Returns labels (runs, n) and inertia (runs,)."""
    features = np.ascontiguousarray(features, dtype=np.float64)
    ks = np.array([len(s) for s in seeds], dtype=np.int64)
    centres = np.zeros((len(seeds), int(ks.max()), features.shape[1]))
    for i, s in enumerate(seeds):
        centres[i, : len(s)] = features[s]
    return kernels.lloyd(features, centres, ks, int(iterations))


def silhouette(distances: np.ndarray, labels: np.ndarray, index: np.ndarray | None = None) -> float:
    """Mean silhouette coefficient from a precomputed distance matrix (scikit-learn's definition).
    ``index``: point i's distances are row index[i] of ``distances`` (default: row i)."""
    index = np.arange(labels.size) if index is None else index.astype(np.int64)
    d = np.ascontiguousarray(distances, dtype=np.float64)
    return float(kernels.silhouettes(d, index, labels.astype(np.int64)[None, :])[0])


def cluster_paths(
    features: np.ndarray,
    distances: np.ndarray,
    max_k: int,
    iterations: int,
    k1_weight: float,
    n_init: int = 3,
    seed: int = 0,
    index: np.ndarray | None = None,
) -> Clustering:
    """k-means for k = 1..max_k, k chosen by silhouette (k = 1 scored -inertia·k1_weight).

    Each k starts from farthest-first seeds and from n_init - 1 seeded k-means++ draws, all in one
    batched Lloyd run; the lowest inertia per k is kept (deterministic for a given ``seed``).
    ``index``: row i of ``features`` is row index[i] of ``distances`` (the bank's whole matrix, so the
    planner copies no sub-matrix); default: the rows of ``distances`` are the rows of ``features``.
    """
    features = np.ascontiguousarray(features, dtype=np.float64)
    n = features.shape[0]
    index = np.arange(n) if index is None else index.astype(np.int64)
    distances = np.ascontiguousarray(distances, dtype=np.float64)
    ks = [k for k in range(2, max_k + 1) if k < n]
    starts: list[np.ndarray] = []
    run_k: list[int] = []
    if ks:
        rng = np.random.default_rng(seed)
        ff = kernels.farthest_first(features, distances, index, max(ks))
        own = distances[np.ix_(index, index)] if n_init > 1 else distances  # k-means++ draws only
        for k in ks:
            starts.append(ff[:k])
            run_k.append(k)
            for _ in range(n_init - 1):
                starts.append(kmeans_pp_seeds(own, k, rng))
                run_k.append(k)
    centres = np.zeros((len(starts), max(ks, default=1), features.shape[1]))
    for r, s in enumerate(starts):
        centres[r, : len(s)] = features[s]
    labels, best_k, scores, inertia = kernels.choose_clustering(
        features, distances, index, centres, np.array(run_k, dtype=np.int64), int(iterations), float(k1_weight)
    )
    tried = [1, *ks]
    return Clustering(
        labels=labels,
        k=int(best_k),
        scores={k: float(scores[k]) for k in tried},
        inertia={k: float(inertia[k]) for k in tried},
    )


def assign_to_centres(features: np.ndarray, sample_features: np.ndarray, sample_labels: np.ndarray) -> np.ndarray:
    """Label every row of ``features`` with the nearest centre of the clustered sample."""
    return kernels.nearest_centres(
        np.ascontiguousarray(features, dtype=np.float64),
        np.ascontiguousarray(sample_features, dtype=np.float64),
        sample_labels.astype(np.int64),
    )


def compact_labels(labels: np.ndarray) -> np.ndarray:
    """Renumber labels 0..m-1 (a k-means run may leave a centre empty)."""
    counts = np.bincount(labels)
    if counts.all():
        return labels
    return (np.cumsum(counts > 0) - 1)[labels]


def angle_diff(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    """Absolute wrapped angle difference in [0, π]."""
    return np.abs((np.asarray(a) - np.asarray(b) + np.pi) % (2 * np.pi) - np.pi)


def merge_clusters(headings_rad: np.ndarray, threshold_rad: float, separated: np.ndarray) -> list[list[int]]:
    """Complete-linkage merge: groups join only if EVERY pair across them is within the angle
    threshold and not separated by an obstacle. The authors' single-linkage chaining let a chain of
    small steps fuse arms far apart (defect 1); complete linkage cannot chain.

    Greedy: the closest compatible pair (by mean heading) merges first; compatibility of a merged
    group is the AND of its parts' (one compiled loop, :func:`kernels.merge_groups`).
    """
    h = np.ascontiguousarray(headings_rad, dtype=np.float64)
    members, starts = kernels.merge_groups(h, np.sin(h), np.cos(h), float(threshold_rad), separated.astype(bool))
    return [members[a:b].tolist() for a, b in zip(starts[:-1], starts[1:], strict=True)]
