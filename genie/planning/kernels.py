"""The planner's inner loops, compiled with numba.

A plan is a few hundred small array operations (k-means on ~256 paths, a silhouette per k, a gap test
per cluster pair, a cost per path); in numpy each is a call of a few microseconds on an array too small
to amortise it, so the calls, not the arithmetic, were most of a plan's time. Each kernel here is one
loop nest that does what a chain of those calls did, with the same definitions (nearest-centre ties go
to the lower index, empty clusters keep their centre, a path is cut at its first blocked point).

Signatures are given, so the kernels compile when this module is first imported and load from numba's
on-disk cache after that: no plan, in a test or on the robot, waits for a compiler. They stay in this one
file because numba's cache is keyed by the file a kernel lives in: a kernel calling one from another file
would keep a stale compiled copy of it after that file changed.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_OPTS = dict(cache=True, nogil=True, fastmath=False, boundscheck=False)


@njit("Tuple((i8[:], f8[:], f8[:, :]))(b1[:], i8[:, :], f4[:], i8[:, :], i8, f8, f8[:, :, :], f8)", **_OPTS)
def score_paths(
    blocked: np.ndarray,
    cells_beyond: np.ndarray,
    footprint_cost: np.ndarray,
    cells: np.ndarray,
    min_free: int,
    cut_cost: float,
    paths_xy_m: np.ndarray,
    heading_from: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(free, costs, exit directions) of every path.

    ``free`` = points before the first blocked one; ``costs`` = the sum of the footprint cost over those
    (float64, in order) + ``cut_cost`` per cut point, inf below ``min_free``; the exit direction is the
    (dx, dy) from ``heading_from`` of the free part to its end (its bearing is left to numpy's arctan2,
    which every other heading in the planner uses). ``cells_beyond`` holds the flat cell of each
    point, or one past the map for the points the robot already stands on, which never block.
    """
    n, p = cells.shape
    size = blocked.size
    free = np.empty(n, np.int64)
    costs = np.empty(n, np.float64)
    exits = np.empty((n, 2), np.float64)
    for i in range(n):
        f = p
        for j in range(p):
            c = cells_beyond[i, j]
            if c < size and blocked[c]:
                f = j
                break
        free[i] = f
        end = max(f - 1, 1)
        start = min(int(np.rint(heading_from * end)), end - 1)
        exits[i, 0] = paths_xy_m[i, end, 0] - paths_xy_m[i, start, 0]
        exits[i, 1] = paths_xy_m[i, end, 1] - paths_xy_m[i, start, 1]
        if f < min_free:
            costs[i] = np.inf
            continue
        s = 0.0
        for j in range(f):
            s += np.float64(footprint_cost[cells[i, j]])
        costs[i] = s + (p - f) * cut_cost
    return free, costs, exits


@njit(cache=True, nogil=True)
def _nearest(columns: np.ndarray, centres: np.ndarray, best: np.ndarray, best_d: np.ndarray, dist: np.ndarray) -> None:
    """Fill ``best`` with each point's nearest centre (ties to the lower centre) and ``best_d`` with its
    squared distance. Points lie along the inner axis of ``columns`` (dims, n): the distance of every point
    to one centre is a loop the compiler vectorises, each point's sum still taken over the dimensions in
    order. ``dist`` is scratch."""
    dims, n = columns.shape
    best[:] = 0
    best_d[:] = np.inf
    for c in range(centres.shape[0]):
        dist[:] = 0.0
        for t in range(dims):
            ct = centres[c, t]
            for i in range(n):
                e = columns[t, i] - ct
                dist[i] += e * e
        for i in range(n):
            if dist[i] < best_d[i]:
                best_d[i] = dist[i]
                best[i] = c


@njit(cache=True, nogil=True)
def _mean_rows(features: np.ndarray) -> np.ndarray:
    """Mean of the rows, summed in row order."""
    n, dims = features.shape
    mean = np.zeros(dims)
    for i in range(n):
        for t in range(dims):
            mean[t] += features[i, t]
    return mean / n


@njit("Tuple((i8[:, :], f8[:]))(f8[:, :], f8[:, :, :], i8[:], i8)", **_OPTS)
def lloyd(features: np.ndarray, centres0: np.ndarray, ks: np.ndarray, iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """Lloyd's k-means for several runs; run r starts from ``centres0[r, :ks[r]]``.

    Returns labels (runs, n) and inertia (runs,). A run stops once its labels repeat (its centres are then
    a fixed point, so more iterations would change nothing).
    """
    n, dims = features.shape
    runs = ks.size
    labels = np.empty((runs, n), np.int64)
    inertia = np.zeros(runs)
    columns = np.ascontiguousarray(features.T)
    best = np.empty(n, np.int64)
    best_d = np.empty(n)
    dist = np.empty(n)
    for r in range(runs):
        k = ks[r]
        centres = centres0[r, :k].copy()
        lab = np.full(n, -1, np.int64)
        sums = np.empty((k, dims))
        counts = np.empty(k, np.int64)
        for _ in range(iterations):
            _nearest(columns, centres, best, best_d, dist)
            changed = False
            for i in range(n):
                if lab[i] != best[i]:
                    lab[i] = best[i]
                    changed = True
            if not changed:
                break
            sums[:] = 0.0
            counts[:] = 0
            for i in range(n):
                c = lab[i]
                counts[c] += 1
                for t in range(dims):
                    sums[c, t] += features[i, t]
            for c in range(k):
                if counts[c] > 0:
                    for t in range(dims):
                        centres[c, t] = sums[c, t] / counts[c]
        total = 0.0
        for i in range(n):
            c = lab[i]
            for t in range(dims):
                e = features[i, t] - centres[c, t]
                total += e * e
        labels[r] = lab
        inertia[r] = total
    return labels, inertia


@njit("b1[:](f8[:, :], f8[:, :], b1[:, :])", **_OPTS)
def segments_hit(a: np.ndarray, b: np.ndarray, obstacle: np.ndarray) -> np.ndarray:
    """For each segment a[i] → b[i] (fractional row, col): does it cross an obstacle cell? Sampled about
    once per cell it spans (its own count per segment), ends included, each sample rounded to a cell and
    clipped to the map."""
    rows, cols = obstacle.shape
    m = a.shape[0]
    out = np.zeros(m, np.bool_)
    for i in range(m):
        n = int(math.ceil(max(abs(a[i, 0] - b[i, 0]), abs(a[i, 1] - b[i, 1])))) + 2
        for s in range(n):
            t = s / (n - 1)
            r = int(np.rint(a[i, 0] * (1 - t) + b[i, 0] * t))
            c = int(np.rint(a[i, 1] * (1 - t) + b[i, 1] * t))
            r = min(max(r, 0), rows - 1)
            c = min(max(c, 0), cols - 1)
            if obstacle[r, c]:
                out[i] = True
                break
    return out


@njit(
    "Tuple((f8[:, :], b1, f8, i8, f8))(i8[:], f8[:], i8[:], f8[:], f8[:, :, :], i8[:, :], b1[:], f4[:], b1[:], "
    "i8, i8, f8, f8, i8, i8, f8)",
    **_OPTS,
)
def fuse_members(
    members: np.ndarray,
    costs: np.ndarray,
    free: np.ndarray,
    misalign: np.ndarray,
    paths_xy_m: np.ndarray,
    bank_cells: np.ndarray,
    blocked: np.ndarray,
    footprint_cost: np.ndarray,
    observed: np.ndarray,
    rows: int,
    cols: int,
    resolution_m: float,
    goal_weight: float,
    reach_slack: int,
    top_k: int,
    cut_cost: float,
) -> tuple[np.ndarray, bool, float, int, float]:
    """A branch's path from its member paths: (path, fused, cost, best, observed share of the path).

    Members are ranked by cost × (1 + goal_weight · misalignment); the best ``top_k`` of those that run
    nearly as far as the best (within ``reach_slack`` points) are averaged with inverse-cost weights over
    their common free part. The mean is kept only when it lies on the grid, meets no blocked cell and
    costs no more than the dearest path in it; otherwise the best single path (its free part) is used.
    """
    m = members.size
    rank = np.empty(m)
    for i in range(m):
        rank[i] = costs[members[i]] * (1.0 + goal_weight * misalign[members[i]])
    order = members[np.argsort(rank, kind="mergesort")]
    best = order[0]
    top = np.empty(min(top_k, m), np.int64)
    nt = 0
    for i in range(m):
        if nt == top.size:
            break
        if free[order[i]] >= free[best] - reach_slack:
            top[nt] = order[i]
            nt += 1
    top = top[:nt]
    n = free[top[0]]
    wsum = 0.0
    dearest = -np.inf
    for i in range(nt):
        n = min(n, free[top[i]])
        wsum += 1.0 / max(costs[top[i]], 1e-9)
        dearest = max(dearest, costs[top[i]])
    fused = np.zeros((n, 2))
    for i in range(nt):
        w = (1.0 / max(costs[top[i]], 1e-9)) / wsum
        for j in range(n):
            fused[j, 0] += w * paths_xy_m[top[i], j, 0]
            fused[j, 1] += w * paths_xy_m[top[i], j, 1]
    cells = np.empty(n, np.int64)
    inside = True
    for j in range(n):
        r = int(np.rint((rows - 1) - fused[j, 1] / resolution_m))
        c = int(np.rint(cols // 2 + fused[j, 0] / resolution_m))
        if r < 0 or r >= rows or c < 0 or c >= cols:
            inside = False
            break
        cells[j] = r * cols + c
    ok = False
    cost = np.inf
    if inside and nt > 1:
        safe = True
        s = 0.0
        for j in range(n):
            if blocked[cells[j]]:
                safe = False
            s += np.float64(footprint_cost[cells[j]])
        cost = s + (bank_cells.shape[1] - n) * cut_cost
        ok = safe and cost <= dearest
    if not ok:
        n = free[best]
        fused = paths_xy_m[best, :n].copy()
        cells = bank_cells[best, :n].copy()
        cost = costs[best]
    seen = 0
    for j in range(n):
        if observed[cells[j]]:
            seen += 1
    return fused, ok, cost, best, seen / n


@njit(cache=True, nogil=True)
def _point_at(path: np.ndarray, n: int, fraction: float) -> tuple[float, float]:
    """The point at ``fraction`` of the first ``n`` points' index range (paths are sampled at equal arc
    length, so this is a fraction of their length), linearly interpolated."""
    u = fraction * (n - 1)
    lo = int(math.floor(u))
    hi = min(lo + 1, n - 1)
    w = u - lo
    return path[lo, 0] * (1 - w) + path[hi, 0] * w, path[lo, 1] * (1 - w) + path[hi, 1] * w


@njit(cache=True, nogil=True)
def _separated(
    a: np.ndarray, na: int, b: np.ndarray, nb: int, fractions: np.ndarray, obstacle: np.ndarray, res: float
) -> bool:
    rows, cols = obstacle.shape
    ends = np.empty((fractions.size, 2))
    starts = np.empty((fractions.size, 2))
    for f in range(fractions.size):
        ax, ay = _point_at(a, na, fractions[f])
        bx, by = _point_at(b, nb, fractions[f])
        starts[f, 0], starts[f, 1] = (rows - 1) - ay / res, cols // 2 + ax / res
        ends[f, 0], ends[f, 1] = (rows - 1) - by / res, cols // 2 + bx / res
    return segments_hit(starts, ends, obstacle).any()


@njit("b1(f8[:, :], f8[:, :], f8[:], b1[:, :], f8)", **_OPTS)
def paths_separated(a: np.ndarray, b: np.ndarray, fractions: np.ndarray, obstacle: np.ndarray, res: float) -> bool:
    """Does an obstacle lie between two paths? Tested on the segments that join their points at the same
    fractions of their length (metres in, the map's cells inside)."""
    return _separated(a, a.shape[0], b, b.shape[0], fractions, obstacle, res)


@njit("i8[:](f8[:, :], f8[:, :], i8[:], i8)", **_OPTS)
def farthest_first(features: np.ndarray, distances: np.ndarray, idx: np.ndarray, k: int) -> np.ndarray:
    """Farthest-first seeds (positions 0..n-1 into ``features``): the point farthest from the mean, then
    each time the point farthest from every seed chosen so far. Point i's distances are row ``idx[i]``
    of ``distances`` (the bank's matrix, so no sub-matrix is copied)."""
    n, dims = features.shape
    mean = _mean_rows(features)
    first, far = 0, -1.0
    for i in range(n):
        d = 0.0
        for t in range(dims):
            e = features[i, t] - mean[t]
            d += e * e
        if d > far:
            first, far = i, d
    chosen = np.empty(k, np.int64)
    chosen[0] = first
    mind = np.empty(n)
    for i in range(n):
        mind[i] = distances[idx[first], idx[i]]
    for s in range(1, k):
        nxt = int(np.argmax(mind))
        chosen[s] = nxt
        for i in range(n):
            mind[i] = min(mind[i], distances[idx[nxt], idx[i]])
    return chosen


@njit(
    "i8[:](i8[:], i8[:], f8[:], i8[:], f8[:, :, :], f8[:, :], f8[:, :], b1[:, :], f8, f8[:], f8, i8, i8, b1)",
    **_OPTS,
)
def split_incoherent(
    labels: np.ndarray,
    survivors: np.ndarray,
    exit_headings: np.ndarray,
    free: np.ndarray,
    paths_xy_m: np.ndarray,
    features: np.ndarray,
    distances: np.ndarray,
    obstacle: np.ndarray,
    res: float,
    fractions: np.ndarray,
    merge_angle: float,
    max_branches: int,
    iterations: int,
    check_gap: bool,
) -> np.ndarray:
    """Split clusters until each is one route (see :func:`genie.planning.routes.split_incoherent`)."""
    labels = labels.copy()
    k = labels.max() + 1
    verified = np.zeros(max(k, max_branches) + 1, np.bool_)
    while k < max_branches:
        # 1. fans wider than the merge angle: cut at the widest heading gap
        c = 0
        while c < k and k < max_branches:
            idx = np.flatnonzero(labels == c)
            h = exit_headings[survivors[idx]]
            if idx.size >= 2 and h.max() - h.min() >= merge_angle:
                order = np.argsort(h, kind="mergesort")
                cut = int(np.argmax(np.diff(h[order]))) + 1
                labels[idx[order[cut:]]] = k
                k += 1
                verified[c] = False
                continue
            c += 1
        if not check_gap:
            break
        # 2. an obstacle between a cluster's two extreme members (by exit heading): split it in two
        split_any = False
        for c in range(k):
            if verified[c]:
                continue
            idx = np.flatnonzero(labels == c)
            if idx.size < 2:
                continue
            verified[c] = True
            members = survivors[idx]
            h = exit_headings[members]
            lo, hi = members[np.argmin(h)], members[np.argmax(h)]
            if k >= max_branches or not _separated(
                paths_xy_m[lo], free[lo], paths_xy_m[hi], free[hi], fractions, obstacle, res
            ):
                continue
            feats = features[members]
            seeds = farthest_first(feats, distances, members, 2)
            centres = np.empty((1, 2, features.shape[1]))
            for s in range(2):
                centres[0, s] = feats[seeds[s]]
            halves, _ = lloyd(feats, centres, np.array([2], np.int64), iterations)
            second = halves[0] == 1
            if second.all() or not second.any():
                continue
            labels[idx[second]] = k
            k += 1
            verified[c] = False
            split_any = True
        if not split_any:
            break
    return labels


@njit(["Tuple((f4[:, :], b1, f8))(f4[:, :])", "Tuple((f4[:, :], b1, f8))(f8[:, :])"], **_OPTS)
def clean_bev(trav: np.ndarray) -> tuple[np.ndarray, bool, float]:
    """(float32 map with NaN = unobserved, holds inf, largest finite value or 0) in one pass.

    Values <= -0.5 are unobserved (the authors' BEV files mark them -1); other values outside [0, 1] are
    rounding and are clipped, so a tiny negative stays an obstacle.
    """
    rows, cols = trav.shape
    out = np.empty((rows, cols), np.float32)
    has_inf = False
    top = -np.inf
    for r in range(rows):
        for c in range(cols):
            v = trav[r, c]
            if np.isnan(v):
                out[r, c] = np.nan
                continue
            if np.isinf(v):
                has_inf = True
            top = max(top, np.float64(v))
            out[r, c] = np.nan if v <= -0.5 else min(max(v, 0.0), 1.0)
    return out, has_inf, top if top > -np.inf else 0.0


@njit("Tuple((f4[:, :], b1[:, :]))(f4[:, :])", **_OPTS)
def cost_from_bev(trav: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cost = 1 - traversability, 1 where unobserved; observed mask)."""
    rows, cols = trav.shape
    cost = np.empty((rows, cols), np.float32)
    observed = np.empty((rows, cols), np.bool_)
    one = np.float32(1.0)
    for r in range(rows):
        for c in range(cols):
            v = trav[r, c]
            ok = np.isfinite(v)
            observed[r, c] = ok
            if ok:
                cost[r, c] = one - min(max(v, np.float32(0.0)), one)
            else:
                cost[r, c] = one
    return cost, observed


@njit("f4[:, :](f4[:, :], b1[:, :], f4[:, :], i4[:, :], f4, f4)", **_OPTS)
def fill_from_nearest(
    cost: np.ndarray, observed: np.ndarray, dist: np.ndarray, labels: np.ndarray, prior: float, neg_inv_decay: float
) -> np.ndarray:
    """Unobserved cells: the cost of the nearest observed cell (``labels``: OpenCV's pixel labels, which
    number the observed cells 1..N in row-major order), fading to ``prior`` as exp(-distance / decay)."""
    rows, cols = cost.shape
    lut = np.zeros(rows * cols + 1, np.float32)
    k = 0
    for r in range(rows):
        for c in range(cols):
            if observed[r, c]:
                k += 1
                lut[k] = cost[r, c]
    out = cost.copy()
    one = np.float32(1.0)
    for r in range(rows):
        for c in range(cols):
            if not observed[r, c]:
                w = np.exp(dist[r, c] * neg_inv_decay)
                out[r, c] = w * lut[labels[r, c]] + (one - w) * prior
    return out


@njit("f8[:](f8[:, :], i8[:], f8)", **_OPTS)
def goal_misalignments(travel_bearings: np.ndarray, indices: np.ndarray, goal_bearing: float) -> np.ndarray:
    """(N,) mean wrapped angle between each listed path's segments and the goal bearing, as a fraction of
    π (0 for paths not listed). Both bearings lie in [-π, π], so the wrapped difference is min(|d|, 2π - |d|)."""
    n, segs = travel_bearings.shape
    out = np.zeros(n)
    for i in indices:
        s = 0.0
        for j in range(segs):
            d = abs(travel_bearings[i, j] - goal_bearing)
            s += min(d, 2.0 * np.pi - d)
        out[i] = s / segs / np.pi
    return out


@njit(cache=True, nogil=True)
def _angle_diff(a: float, b: float) -> float:
    return abs((a - b + np.pi) % (2 * np.pi) - np.pi)


@njit("Tuple((i8[:], i8[:]))(f8[:], f8[:], f8[:], f8, b1[:, :])", **_OPTS)
def merge_groups(
    headings: np.ndarray, sin_h: np.ndarray, cos_h: np.ndarray, threshold: float, separated: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Complete-linkage merge of clusters by heading (see :func:`genie.planning.fusion.merge_clusters`).

    Returns the groups flattened: (members in group order, start of each group + the end). A merged group
    takes the place of its first part, so groups keep the order of their first cluster.
    """
    m = headings.size
    groups = np.full((m, m), -1, np.int64)
    size = np.ones(m, np.int64)
    compatible = np.zeros((m, m), np.bool_)
    for i in range(m):
        groups[i, 0] = i
        for j in range(m):
            compatible[i, j] = i != j and _angle_diff(headings[i], headings[j]) < threshold and not separated[i, j]
    means = headings.copy()
    alive = np.ones(m, np.bool_)
    while True:
        bi, bj, best = -1, -1, np.inf
        for i in range(m):
            if not alive[i]:
                continue
            for j in range(m):
                if alive[j] and compatible[i, j]:
                    g = _angle_diff(means[i], means[j])
                    if g < best:
                        bi, bj, best = i, j, g
        if bi < 0:
            break
        i, j = min(bi, bj), max(bi, bj)
        for t in range(size[j]):
            groups[i, size[i] + t] = groups[j, t]
        size[i] += size[j]
        s, c = 0.0, 0.0
        for t in range(size[i]):
            s += sin_h[groups[i, t]]
            c += cos_h[groups[i, t]]
        means[i] = math.atan2(s, c)
        for t in range(m):
            compatible[i, t] = compatible[i, t] and compatible[j, t]
            compatible[t, i] = compatible[t, i] and compatible[t, j]
        compatible[i, i] = False
        alive[j] = False
    members = np.empty(m, np.int64)
    starts = np.zeros(alive.sum() + 1, np.int64)
    k, g = 0, 0
    for i in range(m):
        if alive[i]:
            members[k : k + size[i]] = groups[i, : size[i]]
            k += size[i]
            g += 1
            starts[g] = k
    return members, starts


@njit("f8[:](f8[:, :], i8[:], i8[:, :])", **_OPTS)
def silhouettes(distances: np.ndarray, idx: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Mean silhouette coefficient of several labellings of the same points (scikit-learn's definition: a
    point alone in its cluster scores 0; -1 when fewer than two clusters are used), reading each distance
    once. Point i's distances are row ``idx[i]`` of ``distances`` (the bank's matrix, not a copy)."""
    runs, n = labels.shape
    k = 0
    for r in range(runs):
        for i in range(n):
            k = max(k, labels[r, i] + 1)
    counts = np.zeros((runs, k), np.int64)
    for r in range(runs):
        for i in range(n):
            counts[r, labels[r, i]] += 1
    sums = np.empty((runs, k))
    total = np.zeros(runs)
    for i in range(n):
        sums[:] = 0.0
        row = idx[i]
        for j in range(n):
            d = distances[row, idx[j]]
            for r in range(runs):
                sums[r, labels[r, j]] += d
        for r in range(runs):
            own = labels[r, i]
            if counts[r, own] <= 1:
                continue
            a = sums[r, own] / (counts[r, own] - 1)
            b = np.inf
            for c in range(k):
                if c != own and counts[r, c] > 0:
                    b = min(b, sums[r, c] / counts[r, c])
            total[r] += (b - a) / max(max(a, b), 1e-12)
    out = np.empty(runs)
    for r in range(runs):
        used = 0
        for c in range(k):
            if counts[r, c] > 0:
                used += 1
        out[r] = total[r] / n if used >= 2 else -1.0
    return out


@njit(cache=True, nogil=True)
def _compact(labels: np.ndarray) -> np.ndarray:
    """Labels renumbered 0..m-1 in order (a k-means run may leave a centre empty)."""
    k = labels.max() + 1
    new = np.full(k, -1, np.int64)
    used = np.zeros(k, np.bool_)
    for v in labels:
        used[v] = True
    m = 0
    for c in range(k):
        if used[c]:
            new[c] = m
            m += 1
    out = np.empty_like(labels)
    for i in range(labels.size):
        out[i] = new[labels[i]]
    return out


@njit("Tuple((i8[:], i8, f8[:], f8[:]))(f8[:, :], f8[:, :], i8[:], f8[:, :, :], i8[:], i8, f8)", **_OPTS)
def choose_clustering(
    features: np.ndarray,
    distances: np.ndarray,
    idx: np.ndarray,
    centres0: np.ndarray,
    ks: np.ndarray,
    iterations: int,
    k1_weight: float,
) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """k-means from every start in ``centres0`` (run r has k = ks[r]), the lowest-inertia run per k, and
    the k with the best silhouette (k = 1 scores -inertia · k1_weight).

    Returns (labels, k, score per k, inertia per k), the last two indexed by k (NaN for a k not run).
    ``k`` is the number of clusters the chosen run really uses, and later candidates are compared
    against that k's score.
    """
    n, dims = features.shape
    max_k = max(1, ks.max()) if ks.size else 1
    scores = np.full(max_k + 1, np.nan)
    inertia = np.full(max_k + 1, np.nan)
    mean = _mean_rows(features)
    total = 0.0
    for i in range(n):
        for t in range(dims):
            e = features[i, t] - mean[t]
            total += e * e
    inertia[1] = total
    scores[1] = -total * k1_weight
    best_labels = np.zeros(n, np.int64)
    best_k = 1
    if ks.size == 0:
        return best_labels, best_k, scores, inertia
    labels, inert = lloyd(features, centres0, ks, iterations)
    order = np.unique(ks)
    picked = np.empty((order.size, n), np.int64)
    for q in range(order.size):
        best_r = -1
        for r in range(ks.size):
            if ks[r] == order[q] and (best_r < 0 or inert[r] < inert[best_r]):
                best_r = r
        picked[q] = _compact(labels[best_r])
        inertia[order[q]] = inert[best_r]
    sil = silhouettes(distances, idx, picked)
    for q in range(order.size):
        scores[order[q]] = sil[q]
        if sil[q] > scores[best_k]:
            best_k = picked[q].max() + 1
            best_labels = picked[q]
    return best_labels, best_k, scores, inertia


@njit("i8[:](f8[:, :], f8[:, :], i8[:])", **_OPTS)
def nearest_centres(features: np.ndarray, sample_features: np.ndarray, sample_labels: np.ndarray) -> np.ndarray:
    """Label of the nearest centre (mean of each labelled group of ``sample_features``) for every row."""
    k = sample_labels.max() + 1
    dims = features.shape[1]
    centres = np.zeros((k, dims))
    counts = np.zeros(k, np.int64)
    for i in range(sample_labels.size):
        counts[sample_labels[i]] += 1
        for t in range(dims):
            centres[sample_labels[i], t] += sample_features[i, t]
    for c in range(k):
        for t in range(dims):
            centres[c, t] /= max(counts[c], 1)
    n = features.shape[0]
    out = np.empty(n, np.int64)
    _nearest(np.ascontiguousarray(features.T), centres, out, np.empty(n), np.empty(n))
    return out
