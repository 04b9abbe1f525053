"""The authors' own planner code, run from a checkout the user points to — for benchmarks only.

Their public repository (github.com/jiaming-ai/GENIE-SAMTP, ``genie_path_planner/``) is never copied
into this project: ``genie bench planner --authors-code DIR`` and ``genie eval planner --authors-code DIR``
import it from DIR (a checkout of that repository, or any folder holding ``genie_path_planner``) and
plan the same maps in the same run as our planner.

Their ``plan_on_bev`` samples its path bank on every call unless one is passed in; that sampling takes
seconds, so :class:`AuthorsPlanner` samples it once per planning-grid size and passes it in, which is
their fastest way to call it (both timings are reported by the benchmark).
"""

from __future__ import annotations

import importlib
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np


def load_authors_code(path: str | Path) -> ModuleType:
    """Import ``genie_path_planner`` from a checkout; a clear error when it is not there."""
    root = Path(path).expanduser().resolve()
    if (root / "genie_path_planner").is_dir():
        pkg_parent = root
    elif root.name == "genie_path_planner" and root.is_dir():
        pkg_parent = root.parent
    else:
        raise FileNotFoundError(
            f"{root}: no genie_path_planner/ folder — give a checkout of github.com/jiaming-ai/GENIE-SAMTP"
        )
    if str(pkg_parent) not in sys.path:
        sys.path.insert(0, str(pkg_parent))
    try:
        return importlib.import_module("genie_path_planner")
    except ImportError as exc:
        raise ImportError(f"could not import the authors' planner from {pkg_parent}: {exc}") from exc


@dataclass
class AuthorsPlan:
    """The fields our evaluation reads, from the authors' ``PlannedPath``."""

    status: str
    path_xy_m: np.ndarray | None
    timings_ms: dict[str, float] = field(default_factory=dict)


class AuthorsPlanner:
    """``plan(traversability, goal_xy_m, resolution_m)`` over the authors' ``plan_on_bev``.

    ``clustering``: their k-means + angle-merge branch selection (``use_clustering``; off in their
    defaults, on in the paper's method). ``bank_per_call`` reproduces their default call, which samples
    the bank every time.
    """

    def __init__(self, module: ModuleType, *, clustering: bool = True, bank_per_call: bool = False) -> None:
        self._mod = module
        self._planner_mod = importlib.import_module(f"{module.__name__}.planner")
        self._sampling = importlib.import_module(f"{module.__name__}.path_sampling")
        self.config = module.PlannerConfig(use_clustering=clustering)
        self.bank_per_call = bank_per_call
        self._banks: dict[int, list[np.ndarray]] = {}

    def bank(self) -> list[np.ndarray]:
        cfg = self.config
        n = int(cfg.grid_size)
        if n not in self._banks:
            self._banks[n] = self._sampling.sample_paths_polynomial(
                robot=(n - 1, n // 2),
                num_goals=int(cfg.num_goals),
                num_mid_points_per_goal=int(cfg.num_mid_points_per_goal),
                num_samples=int(cfg.path_num_samples),
                grid_size=n,
                goal=None,
                include_random_goals=bool(cfg.include_random_goals),
                random_seed=cfg.random_seed,
            )
        return self._banks[n]

    def plan(self, traversability_bev: np.ndarray, goal_xy_m: Any, resolution_m: float) -> AuthorsPlan:
        t0 = time.perf_counter()
        bank = None if self.bank_per_call else self.bank()
        out = self._planner_mod.plan_on_bev(
            np.asarray(traversability_bev, np.float32),
            None,
            float(goal_xy_m[0]),
            float(goal_xy_m[1]),
            float(resolution_m),
            self.config,
            candidate_path_bank=bank,
        )
        ms = (time.perf_counter() - t0) * 1e3
        ok = out.metadata.get("status") == "ok" and len(out.final_path_xy_m) > 0
        path = np.asarray(out.final_path_xy_m, np.float64) if ok else None
        return AuthorsPlan("ok" if ok else "no_path", path, {"total": ms})
