"""Summaries of repeated timings."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


def summary(samples_ms: list[float] | np.ndarray) -> dict[str, float]:
    a = np.asarray(samples_ms, dtype=np.float64)
    return {
        "median_ms": float(np.median(a)),
        "p90_ms": float(np.percentile(a, 90)),
        "min_ms": float(a.min()),
        "n": int(a.size),
    }


def timed(fn: Callable[[], object], repeats: int, warmup: int = 2) -> tuple[list[float], list[float]]:
    """(wall ms, CPU ms) of each of ``repeats`` calls after ``warmup``. The CPU time is this thread's
    own: on a shared machine it leaves out the time spent waiting for a core, which wall time does not."""
    for _ in range(warmup):
        fn()
    wall, cpu = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.thread_time()
        fn()
        cpu.append((time.thread_time() - c) * 1e3)
        wall.append((time.perf_counter() - t) * 1e3)
    return wall, cpu


def time_ms(fn: Callable[[], object], repeats: int, warmup: int = 2) -> list[float]:
    """Wall ms of each of ``repeats`` calls after ``warmup``."""
    return timed(fn, repeats, warmup)[0]


def table(rows: list[tuple[str, ...]], header: tuple[str, ...]) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    lines = [fmt.format(*header), fmt.format(*("-" * w for w in widths))]
    lines += [fmt.format(*r) for r in rows]
    return "\n".join(lines)
