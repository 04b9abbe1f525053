"""Planner benchmark: our planner against the authors' planner on the same maps, in the same run.

Every map is planned in turn by each planner (interleaved, so machine load hits all alike), all on one
thread: ours with the default bank on the authors' 240 × 240 grid and on the navigator's 120 × 120 grid,
ours cut to the authors' 277 paths, our loop-based re-implementation of the authors' method (the in-test baseline),
and — given ``authors_code``, a checkout of their repository — their own ``plan_on_bev`` with its bank
sampled once and passed in (their fastest call) and, on a few maps, as they call it by default (the
bank sampled every call). Reported: time per plan (median, p90, stage split), paired speed-ups (the
median of per-map ratios), bank build time and the path-selection accuracy of every planner.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from genie.bench.stats import summary, time_ms, timed
from genie.geometry.grid import GridSpec
from genie.planning import STRATEGIES, Planner, PlannerConfig
from genie.planning.bank import assemble_bank, build_bank, generate_paths
from genie.planning.evaluate import judge
from genie.planning.reference import ReferencePlanner, build_reference_bank
from genie.planning.scenes import SyntheticScene, dead_end, evaluation_set

AUTHORS_BANK_SIZE = 277


def authors_size_planner(grid: GridSpec) -> Planner:
    """Our planner on a bank cut to the authors' 277 paths (every k-th of ours), for a like-for-like time."""
    cfg = PlannerConfig()
    paths = generate_paths(grid, cfg)
    idx = np.linspace(0, paths.shape[0] - 1, AUTHORS_BANK_SIZE).round().astype(int)
    p = Planner(cfg)
    p.use_bank(assemble_bank(paths[idx], grid, cfg))
    return p


def benchmark_scenes(n_maps: int, seed: int) -> list[SyntheticScene]:
    """Junction maps plus one dead end (1–4 m long, expected: no path) for every five junctions."""
    n_dead = max(1, n_maps // 6)
    scenes = evaluation_set(n_maps - n_dead, seed=seed)
    for i in range(n_dead):
        rng = np.random.default_rng([seed, 10_000 + i])
        scenes.append(
            dead_end(
                length_m=float(rng.uniform(1.0, 4.0)),
                width_m=float(rng.uniform(0.9, 1.6)),
                rng=rng,
                name=f"dead-end-s{seed}-{i:03d}",
            )
        )
    return scenes


def save_examples(scenes: list[SyntheticScene], out_dir, n: int = 8) -> list[str]:
    """Montages of the first ``n`` maps with our chosen path and with the reference's, side by side."""
    from pathlib import Path

    from genie.planning.scenes import save_montage

    out_dir = Path(out_dir)
    shown = scenes[:n]
    ours = Planner()
    reference = ReferencePlanner(bank=build_reference_bank(shown[0].grid.rows, shown[0].grid.cols))
    files = []
    for name, p in (("ours", ours), ("reference", reference)):
        paths = [p.plan(s.traversability, s.goal_xy_m, s.resolution_m).path_xy_m for s in shown]
        files.append(str(save_montage(shown, out_dir / f"bench_planner_examples_{name}.png", paths)))
    return files


def navigator_grid_scenes(scenes: list[SyntheticScene]) -> list[SyntheticScene]:
    """The same maps resampled to the navigator's 120 × 120 grid at 6.7 cm (nearest cell; NaN kept)."""
    from dataclasses import replace

    nav = GridSpec(120, 120, 8.0 / 120)
    out = []
    for s in scenes:
        r = (np.arange(nav.rows) * s.grid.rows / nav.rows).astype(int)
        c = (np.arange(nav.cols) * s.grid.cols / nav.cols).astype(int)
        out.append(replace(s, traversability=s.traversability[np.ix_(r, c)].copy(), resolution_m=nav.resolution_m,
                           arm_labels=s.arm_labels[np.ix_(r, c)].copy()))  # fmt: skip
    return out


def run(
    n_maps: int = 60, repeats: int = 5, seed: int = 2026, progress=print, authors_code: str | Path | None = None
) -> dict:
    """The whole benchmark on one core: OpenCV and every BLAS / OpenMP pool pinned to one thread, for our
    planner and theirs alike (a plan is one robot's cycle, and the other cores have other work)."""
    import cv2
    from threadpoolctl import threadpool_limits

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        with threadpool_limits(1):
            return {"threads": 1, **_run(n_maps, repeats, seed, progress, authors_code)}
    finally:
        cv2.setNumThreads(threads)


def _run(n_maps: int, repeats: int, seed: int, progress, authors_code: str | Path | None) -> dict:
    scenes = benchmark_scenes(n_maps, seed)
    nav_scenes = navigator_grid_scenes(scenes)
    grid = scenes[0].grid
    ours = Planner()
    small = authors_size_planner(grid)
    ref_bank = build_reference_bank(grid.rows, grid.cols)
    reference = ReferencePlanner(bank=ref_bank)
    authors = None
    if authors_code is not None:
        from genie.bench.authors import AuthorsPlanner, load_authors_code

        authors = AuthorsPlanner(load_authors_code(authors_code), clustering=True)
        authors.bank()  # sampled once, outside the timings (as ours is built once)

    t_ours, t_nav, t_small, t_ref, t_auth, ratios, auth_ratios = [], [], [], [], [], [], []
    cpu: dict[str, list[float]] = {"ours_default_bank": [], "ours_navigator_grid_120": [], "authors_code": []}
    cpu_ratios: list[float] = []
    stages: dict[str, list[float]] = {}
    for i, (s, sn) in enumerate(zip(scenes, nav_scenes, strict=True)):
        args = (s.traversability, s.goal_xy_m, s.resolution_m)
        o, o_cpu = timed(lambda a=args: ours.plan(*a), repeats)
        n, n_cpu = timed(lambda a=(sn.traversability, sn.goal_xy_m, sn.resolution_m): ours.plan(*a), repeats)
        cpu["ours_default_bank"] += o_cpu
        cpu["ours_navigator_grid_120"] += n_cpu
        m = time_ms(lambda a=args: small.plan(*a), repeats)
        r = time_ms(lambda a=args: reference.plan(*a), max(1, repeats // 2), warmup=1)
        t_ours += o
        t_nav += n
        t_small += m
        t_ref += r
        ratios.append(float(np.median(r) / np.median(o)))
        if authors is not None:
            a, a_cpu = timed(lambda a=args: authors.plan(*a), max(1, repeats // 2), warmup=1)
            t_auth += a
            cpu["authors_code"] += a_cpu
            auth_ratios.append(float(np.median(a) / np.median(o)))
            cpu_ratios.append(float(np.median(a_cpu) / np.median(o_cpu)))
        for k, v in ours.plan(*args).timings_ms.items():
            stages.setdefault(k, []).append(v)
        if progress and (i + 1) % max(1, len(scenes) // 6) == 0:
            progress(f"  planner bench: {i + 1}/{len(scenes)} maps")

    planners = {strategy: Planner(PlannerConfig(strategy=strategy)) for strategy in STRATEGIES}
    planners["reference_authors"] = reference
    if authors is not None:
        planners["authors_code"] = authors
    kinds = sorted({s.kind for s in scenes})
    accuracy, by_kind = {}, {}
    for name, p in planners.items():
        hits = []
        for s in scenes:
            pl = p.plan(s.traversability, s.goal_xy_m, s.resolution_m)
            hits.append(judge(s, pl.status, pl.path_xy_m))
        hits = np.array(hits)
        accuracy[name] = float(hits.mean())
        by_kind[name] = {k: float(hits[np.array([s.kind == k for s in scenes])].mean()) for k in kinds}

    builds = []
    for _ in range(5):
        t = time.perf_counter()
        assemble_bank(generate_paths(grid, PlannerConfig()), grid, PlannerConfig())
        builds.append((time.perf_counter() - t) * 1e3)
    ref_build = time_ms(lambda: build_reference_bank(grid.rows, grid.cols), repeats=2, warmup=0)
    with tempfile.TemporaryDirectory() as cache:
        build_bank(grid, PlannerConfig(), Path(cache))  # writes the cache file
        cached = time_ms(lambda: build_bank(grid, PlannerConfig(), Path(cache)), repeats=5, warmup=1)

    plan_ms = {
        "ours_default_bank": summary(t_ours),
        "ours_navigator_grid_120": summary(t_nav),
        f"ours_{AUTHORS_BANK_SIZE}_paths": summary(t_small),
        "reference_authors": summary(t_ref),
    }
    authors_figures: dict = {}
    if authors is not None:
        plan_ms["authors_code_bank_passed_in"] = summary(t_auth)
        default_call = AuthorsPlanner(authors._mod, clustering=True, bank_per_call=True)
        few = scenes[:2]
        t_default = [default_call.plan(s.traversability, s.goal_xy_m, s.resolution_m).timings_ms["total"] for s in few]
        plan_ms["authors_code_default_call"] = summary(t_default)
        authors_figures = {
            "speedup_vs_authors_code_median_paired": float(np.median(auth_ratios)),
            "speedup_vs_authors_code_cpu_median_paired": float(np.median(cpu_ratios)),
            "speedup_vs_authors_code_default_call": float(np.median(t_default) / np.median(t_ours)),
            "authors_code": str(authors_code),
        }
    return {
        **authors_figures,
        # these machines are shared: the load the figures were taken under (1, 5, 15 min means)
        "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        "maps": {
            "n": len(scenes),
            "seed": seed,
            "kinds": {k: sum(s.kind == k for s in scenes) for k in {s.kind for s in scenes}},
        },
        "bank_paths": {"ours": ours.bank_for(grid).size, "reference": len(ref_bank)},
        "plan_ms": plan_ms,
        # the same plans in CPU time of the planning thread (what a quiet core would take)
        "plan_cpu_ms": {k: summary(v) for k, v in cpu.items() if v},
        "speedup_median_paired": float(np.median(ratios)),
        "speedup_277_vs_reference": float(np.median(t_ref) / np.median(t_small)),
        "stage_median_ms": {k: float(np.median(v)) for k, v in stages.items()},
        "bank_build_ms": {
            "ours": summary(builds),
            "ours_from_disk_cache": summary(cached),
            "reference": summary(ref_build),
        },
        "accuracy": accuracy,
        "accuracy_by_kind": by_kind,
    }
