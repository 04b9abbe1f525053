"""The fixed path bank: quadratic curves from the robot to the edges of the planning window.

Built once per (config, grid) and only re-scored every cycle (defect 7 of the authors' code is
rebuilding it on every call). Paths are in metres, so the same bank geometry works on any BEV
resolution; everything the hot path needs per cycle (cell indices, clustering features, pairwise
distances, headings) is precomputed here.
"""

from __future__ import annotations

import logging
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from genie.geometry.grid import GridSpec
from genie.planning.config import PlannerConfig

log = logging.getLogger(__name__)

_DENSE_SAMPLES = 400  # samples per curve before arc-length resampling


@dataclass(frozen=True)
class PathBank:
    """Candidate paths and their precomputed per-grid lookups."""

    grid: GridSpec
    paths_xy_m: np.ndarray  #: (N, P, 2) float64, (x_right_m, y_forward_m); point 0 is the robot
    cells: np.ndarray  #: (N, P) int64 flat index of the nearest grid cell of every point
    features: np.ndarray  #: (N, F) float64 clustering features (cluster_points waypoints, in cells)
    distances: np.ndarray  #: (N, N) float64 Euclidean distances between features
    travel_bearings_rad: np.ndarray  #: (N, P-1) bearing of every segment (direction of travel)
    config_key: str
    ranges_m: np.ndarray  #: (N, P) distance of every point from the robot
    _memo: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def size(self) -> int:
        return int(self.paths_xy_m.shape[0])

    def cells_beyond(self, clearance_m: float) -> np.ndarray:
        """``cells`` with every point nearer the robot than ``clearance_m`` replaced by one past the
        last cell (``grid.rows · grid.cols``): a gather from a map with one extra, never-blocked cell
        at the end then ignores those points without a second pass. Kept per clearance."""
        key = ("beyond", float(clearance_m))
        if key not in self._memo:
            sentinel = self.grid.rows * self.grid.cols
            self._memo[key] = np.where(self.ranges_m >= clearance_m, self.cells, sentinel)
        return self._memo[key]


def bearing_rad(dx_right: np.ndarray, dy_forward: np.ndarray) -> np.ndarray:
    """Bearing of a planner-frame direction: 0 straight ahead, positive to the right."""
    return np.arctan2(dx_right, dy_forward)


def edge_goals(grid: GridSpec, config: PlannerConfig) -> np.ndarray:
    """(G, 2) goals on the far edge and the far part of both side edges, in metres."""
    x_min, _ = grid.cell_to_xy(0, 0)
    x_max, y_max = grid.cell_to_xy(0, grid.cols - 1)
    margin = grid.resolution_m  # one cell inside the window so rounding never leaves it
    x_lo, x_hi, y_hi = float(x_min) + margin, float(x_max) - margin, float(y_max) - margin
    top = np.stack([np.linspace(x_lo, x_hi, config.top_goals), np.full(config.top_goals, y_hi)], axis=1)
    side_y = np.linspace(y_hi * (1.0 - config.side_goal_fraction), y_hi, config.side_goals + 1)[:-1]
    left = np.stack([np.full_like(side_y, x_lo), side_y], axis=1)
    right = np.stack([np.full_like(side_y, x_hi), side_y], axis=1)
    return np.concatenate([top, left, right])


def _quadratic_curves(goals: np.ndarray, midpoints: np.ndarray) -> np.ndarray:
    """Dense samples of the quadratic from the origin through ``midpoints`` (at t=0.5) to ``goals``."""
    control = 2.0 * midpoints - 0.5 * goals  # B(0.5) = 0.25·P0 + 0.5·C + 0.25·P2 with P0 = 0
    t = np.linspace(0.0, 1.0, _DENSE_SAMPLES)[None, :, None]
    return 2.0 * t * (1.0 - t) * control[:, None, :] + t**2 * goals[:, None, :]


def _resample_by_arc_length(curves: np.ndarray, points: int) -> np.ndarray:
    """Resample each (S, 2) curve at ``points`` equal arc-length steps, all curves at once."""
    n = curves.shape[0]
    seg = np.linalg.norm(np.diff(curves, axis=1), axis=2)
    cum = np.concatenate([np.zeros((n, 1)), np.cumsum(seg, axis=1)], axis=1)
    frac = cum / cum[:, -1:]
    targets = np.linspace(0.0, 1.0, points)
    # one searchsorted over all curves: offset curve i's fractions by 2·i so they stay sorted
    offsets = 2.0 * np.arange(n)[:, None]
    flat = (frac + offsets).ravel()
    want = (targets[None, :] + offsets).ravel()
    hi = np.clip(np.searchsorted(flat, want, side="left"), 1, flat.size - 1)
    lo = hi - 1
    span = np.where(flat[hi] > flat[lo], flat[hi] - flat[lo], 1.0)
    w = np.clip((want - flat[lo]) / span, 0.0, 1.0)[:, None]
    pts = curves.reshape(-1, 2)
    out = pts[lo] * (1.0 - w) + pts[hi] * w
    out = out.reshape(n, points, 2)
    out[:, 0] = curves[:, 0]
    out[:, -1] = curves[:, -1]
    return out


def turning_paths(grid: GridSpec, config: PlannerConfig) -> np.ndarray:
    """(M, P, 2) straight–arc–straight paths, sampled at equal arc length in closed form.

    Straight ahead for d, an arc of radius r turning to bearing θ, then straight until the window's
    edge; both sides. The quadratic family rounds every corner over the whole path, so it cannot
    follow an arm that leaves a junction sharply; these can.
    """
    if not config.turn_starts_m or not config.turn_bearings_deg:
        return np.zeros((0, config.path_points, 2))
    r = float(config.turn_radius_m)
    d, theta = np.meshgrid(np.asarray(config.turn_starts_m, float), np.radians(config.turn_bearings_deg))
    d, theta = d.ravel(), theta.ravel()
    res = grid.resolution_m
    x_lo, _ = grid.cell_to_xy(0, 0)
    x_hi, y_hi = grid.cell_to_xy(0, grid.cols - 1)
    out = []
    for side, bound in ((1.0, float(x_hi) - 0.5 * res), (-1.0, -float(x_lo) - 0.5 * res)):
        ax, ay = r - r * np.cos(theta), d + r * np.sin(theta)  # arc end (right-turn frame)
        ux, uy = np.sin(theta), np.cos(theta)
        tail = np.minimum((bound - ax) / ux, (float(y_hi) - 0.5 * res - ay) / uy)
        keep = (tail > 0) & (ax < bound) & (ay < float(y_hi))
        length = d + r * theta + np.where(keep, tail, 0.0)
        s_ = np.linspace(0.0, 1.0, config.path_points)[None, :] * length[:, None]
        dd, th = d[:, None], theta[:, None]
        a = np.clip((s_ - dd) / r, 0.0, th)
        t = np.maximum(s_ - dd - r * th, 0.0)
        x = np.where(s_ <= dd, 0.0, r - r * np.cos(a) + t * np.sin(th))
        y = np.where(s_ <= dd, s_, dd + r * np.sin(a) + t * np.cos(th))
        out.append(np.stack([side * x, y], axis=-1)[keep])
    return np.concatenate(out)


def generate_paths(grid: GridSpec, config: PlannerConfig) -> np.ndarray:
    """The bank's geometry: (N, P, 2) paths kept if inside the window and moving forward every step."""
    rng = np.random.default_rng(config.bank_seed)
    goals = edge_goals(grid, config)
    g = np.repeat(goals, config.midpoints_per_goal, axis=0)
    chord = np.linalg.norm(g, axis=1, keepdims=True)
    perp = np.stack([g[:, 1], -g[:, 0]], axis=1) / chord  # right-hand normal of the chord
    # stratified draws: every goal's midpoints cover the whole lateral range evenly (still seeded)
    m = config.midpoints_per_goal
    strata = (np.arange(m)[None, :] + rng.uniform(0.0, 1.0, size=(goals.shape[0], m))) / m
    lateral = (2.0 * strata.reshape(-1, 1) - 1.0) * config.midpoint_spread * chord
    along = rng.uniform(-0.1, 0.1, size=(g.shape[0], 1)) * chord
    mids = 0.5 * g + lateral * perp + along * g / chord
    if config.include_straight:
        straight_goal = np.array([[0.0, goals[:, 1].max()]])
        g = np.concatenate([straight_goal, g])
        mids = np.concatenate([0.5 * straight_goal, mids])
    paths = _resample_by_arc_length(_quadratic_curves(g, mids), config.path_points)
    paths = np.concatenate([paths, turning_paths(grid, config)])
    inside = grid.contains_xy(paths[..., 0], paths[..., 1]).all(axis=1)
    forward = (np.diff(paths[..., 1], axis=1) > 0).all(axis=1)
    return paths[inside & forward]


def _features(paths_xy_m: np.ndarray, grid: GridSpec, cluster_points: int) -> np.ndarray:
    idx = np.linspace(0, paths_xy_m.shape[1] - 1, cluster_points).round().astype(int)
    return (paths_xy_m[:, idx, :] / grid.resolution_m).reshape(paths_xy_m.shape[0], -1)


def exit_headings(paths_xy_m: np.ndarray, from_fraction: float) -> np.ndarray:
    """Bearing of each path's last part (from ``from_fraction`` of its points to the end)."""
    j = round(from_fraction * (paths_xy_m.shape[-2] - 1))
    d = paths_xy_m[..., -1, :] - paths_xy_m[..., j, :]
    return bearing_rad(d[..., 0], d[..., 1])


def assemble_bank(paths_xy_m: np.ndarray, grid: GridSpec, config: PlannerConfig) -> PathBank:
    rows, cols = grid.xy_to_cell(paths_xy_m[..., 0], paths_xy_m[..., 1])
    r = np.clip(np.rint(rows).astype(np.int64), 0, grid.rows - 1)
    c = np.clip(np.rint(cols).astype(np.int64), 0, grid.cols - 1)
    feats = _features(paths_xy_m, grid, config.cluster_points)
    sq = (feats**2).sum(axis=1)
    d2 = np.maximum(sq[:, None] + sq[None, :] - 2.0 * feats @ feats.T, 0.0)
    np.fill_diagonal(d2, 0.0)
    return PathBank(
        grid=grid,
        paths_xy_m=paths_xy_m,
        cells=r * grid.cols + c,
        features=feats,
        distances=np.sqrt(d2),
        travel_bearings_rad=bearing_rad(*np.moveaxis(np.diff(paths_xy_m, axis=1), -1, 0)),
        config_key=config.bank_key(),
        ranges_m=np.hypot(paths_xy_m[..., 0], paths_xy_m[..., 1]),
    )


def default_cache_dir() -> Path:
    return Path(os.environ.get("GENIE_CACHE_DIR", Path.home() / ".cache" / "genie"))


def _cache_file(cache_dir: Path, grid: GridSpec, config: PlannerConfig) -> Path:
    name = f"pathbank-{config.bank_key()}-{grid.rows}x{grid.cols}-{grid.resolution_m:.9f}.npy"
    return cache_dir / name


def build_bank(grid: GridSpec, config: PlannerConfig, cache_dir: Path | None = None) -> PathBank:
    """Build (or load from ``cache_dir``) the bank for this grid; a damaged cache file is rebuilt."""
    paths = None
    if cache_dir is not None:
        f = _cache_file(Path(cache_dir), grid, config)
        if f.exists():
            try:
                loaded = np.load(f, allow_pickle=False)
                if loaded.ndim == 3 and loaded.shape[1:] == (config.path_points, 2):
                    paths = loaded.astype(np.float64)
            except (OSError, ValueError) as exc:
                log.warning("ignoring unreadable path-bank cache %s: %s", f, exc)
    if paths is None:
        paths = generate_paths(grid, config)
        if cache_dir is not None:
            _write_atomic(_cache_file(Path(cache_dir), grid, config), paths)
    if paths.shape[0] == 0:
        raise ValueError(f"path bank is empty for grid {grid}: no candidate path fits the window")
    return assemble_bank(paths, grid, config)


def _write_atomic(path: Path, array: np.ndarray) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".tmp", delete=False) as tmp:
            np.save(tmp, array)
        os.replace(tmp.name, path)
    except OSError as exc:  # a read-only home must not stop the robot
        log.warning("could not cache the path bank at %s: %s", path, exc)
