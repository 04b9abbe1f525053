"""The mission suite's statistics over worlds: means with bootstrap intervals, and paired comparisons.

One run per world is one draw, so a figure is reported as a mean over the worlds of a family with a 95 %
percentile-bootstrap interval over those worlds. Two configurations are compared on the worlds both ran
(paired: the same world's difficulty cancels out), as the mean per-world difference with its own bootstrap
interval; the verdict is ``ahead`` or ``behind`` when that interval excludes 0 and ``tie`` when it does not.
The resampling generator has a fixed seed, so the same rows always give the same report.

A row's family is its ``family`` column (generated worlds); the bundled scenarios count as the family
``regression``. A configuration is (perception, strategy, control); the perception column carries an
imposed latency (``classical@1.5s``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from genie.bootstrap import bootstrap_interval

LEVEL = 0.95
BOOTSTRAP_SAMPLES = 2000
BOOTSTRAP_SEED = 0
REGRESSION = "regression"  #: the family of the bundled named scenarios
ALL = "all"  #: every family's worlds together

Config = tuple[str, str, str]


def bootstrap_mean(
    values: Sequence[float], level: float = LEVEL, samples: int = BOOTSTRAP_SAMPLES, seed: int = BOOTSTRAP_SEED
) -> dict[str, Any]:
    """``{"mean", "lo", "hi", "n"}``: the mean and its percentile-bootstrap interval. One value has no
    spread to resample (lo = hi = the value); none gives None everywhere."""
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], np.float64)
    if len(x) == 0:
        return {"mean": None, "lo": None, "hi": None, "n": 0}
    mean = float(x.mean())
    if len(x) == 1:
        return {"mean": mean, "lo": mean, "hi": mean, "n": 1}
    lo, hi = bootstrap_interval(x, n=samples, seed=seed, level=level)
    return {"mean": mean, "lo": lo, "hi": hi, "n": len(x)}


def verdict(interval: dict[str, Any]) -> str:
    """``ahead`` / ``behind`` when the paired difference's interval lies above / below 0, else ``tie``."""
    if interval["n"] < 2 or interval["lo"] is None:
        return "tie"
    if interval["lo"] > 0:
        return "ahead"
    if interval["hi"] < 0:
        return "behind"
    return "tie"


def family_of(row: dict[str, Any]) -> str:
    return row.get("family") or REGRESSION


def config_of(row: dict[str, Any]) -> Config:
    return (row["perception"], row["strategy"], row["control"])


def world_of(row: dict[str, Any]) -> tuple[str, Any]:
    """The world a row ran on: its scenario (``campus@17`` for a generated one) and seed override."""
    return (row["scenario"], row.get("seed"))


def path_efficiency(row: dict[str, Any]) -> float | None:
    """Distance driven ÷ route length: 1 = drove the route's length; more = detours, backing off, loops.
    Driven is the simulator's odometer (the navigator's own estimate where there is none)."""
    route = row.get("route_m")
    driven = row.get("odometer_m")
    if driven is None:
        driven = row.get("distance_m")
    if not route or driven is None:
        return None
    return float(driven) / float(route)


def completion_time(row: dict[str, Any]) -> float | None:
    """Simulated seconds to finish; only completed runs have one."""
    return float(row["time_s"]) if row.get("status") == "completed" else None


#: the per-world figures reported beside the score, each a row → number (None = not measured for that row)
METRICS: dict[str, Callable[[dict[str, Any]], float | None]] = {
    "normalized": lambda r: float(r["normalized"]),
    "completion_time_s": completion_time,
    "path_efficiency": path_efficiency,
    "collisions": lambda r: None if r.get("collisions") is None else float(r["collisions"]),
    "interventions": lambda r: float(r.get("interventions_requested", r.get("interventions", 0))),
    "flips": lambda r: float(bool(r.get("flipped"))),
    "longest_command_gap_s": lambda r: r.get("longest_moving_gap_s"),
}


def _groups(rows: Iterable[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Rows by family, plus ``all`` when there is more than one family."""
    by: dict[str, list[dict[str, Any]]] = {}
    rows = list(rows)
    for r in rows:
        by.setdefault(family_of(r), []).append(r)
    if len(by) > 1:
        by[ALL] = rows
    return by


def family_table(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """One line per family and configuration: how many worlds, and each metric's mean and interval over
    them (completion time over the completed runs only; ``completed`` counts those)."""
    out = []
    for family, rs in _groups(rows).items():
        by_config: dict[Config, list[dict[str, Any]]] = {}
        for r in rs:
            by_config.setdefault(config_of(r), []).append(r)
        for cfg, crs in sorted(by_config.items()):
            line: dict[str, Any] = {
                "family": family, "perception": cfg[0], "strategy": cfg[1], "control": cfg[2],
                "worlds": len({world_of(r) for r in crs}),
                "completed": sum(r.get("status") == "completed" for r in crs),
            }  # fmt: skip
            for name, metric in METRICS.items():
                line[name] = bootstrap_mean([metric(r) for r in crs])
            out.append(line)
    return out


def paired_comparisons(rows: Iterable[dict[str, Any]], metric: str = "normalized") -> list[dict[str, Any]]:
    """Every two configurations of a family compared on the worlds both ran: ``a`` minus ``b`` per world,
    the mean difference with its interval, and the verdict for ``a`` (ahead / behind / tie)."""
    fn = METRICS[metric]
    out = []
    for family, rs in _groups(rows).items():
        per: dict[Config, dict[tuple[str, Any], float]] = {}
        for r in rs:
            value = fn(r)
            if value is not None:
                per.setdefault(config_of(r), {})[world_of(r)] = value
        for a, b in itertools.combinations(sorted(per), 2):
            shared = sorted(set(per[a]) & set(per[b]), key=str)
            if not shared:
                continue
            diff = bootstrap_mean([per[a][w] - per[b][w] for w in shared])
            out.append({
                "family": family, "metric": metric, "a": "/".join(a), "b": "/".join(b), "worlds": len(shared),
                "difference": diff, "verdict": verdict(diff),
            })  # fmt: skip
    return out


def interval_text(stat: dict[str, Any], digits: int = 3) -> str:
    """``0.812 [0.700, 0.905]`` (one world: no interval; none: –)."""
    if stat["mean"] is None:
        return "–"
    if stat["n"] < 2:
        return f"{stat['mean']:.{digits}f}"
    return f"{stat['mean']:.{digits}f} [{stat['lo']:.{digits}f}, {stat['hi']:.{digits}f}]"
