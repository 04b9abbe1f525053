"""Lock-step mission throughput: simulated seconds per wall second and per CPU second, and where the time goes.

Each run is the evaluation's own code path (:func:`genie.evaluation.runner.run_mission`): classical perception,
fusion, stop-and-go, the built-in simulator on the lock-step clock, nothing written (no run record, no
``.rrd``). OpenCV and BLAS are pinned to one thread, so the figure is per core. CPU time is the process's
(every thread), reported next to wall time because the machine that runs it may be shared.

The stage breakdown comes from timers put around the functions that do each stage's work, for the bench run
only (they are taken off afterwards). Each timer counts the CPU time of the thread it runs on, exclusive of any
timed stage nested in it, so the stages add up; what no timer covers (the navigator's own logic, the event loop,
the hand-offs to the simulator's worker threads) is reported as one remainder.
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

DEFAULT_SCENARIOS: tuple[str, ...] = ("01_campus_loop",)
TARGET_X = 10.0  #: the goal: ten times real time per core
SDK_REQUESTS = "SDK requests (HTTP client, app routing, JSON)"
REST = "other (navigator logic, event loop, worker threads)"


@dataclass
class _Stage:
    cpu_s: float = 0.0
    wall_s: float = 0.0
    calls: int = 0


@dataclass
class StageTimers:
    """Exclusive CPU and wall time per named stage, across threads (a stack of open timers per thread)."""

    stages: dict[str, _Stage] = field(default_factory=dict)
    local: threading.local = field(default_factory=threading.local)
    lock: threading.Lock = field(default_factory=threading.Lock)

    @contextlib.contextmanager
    def timed(self, name: str) -> Iterator[None]:
        stack: list[list[float]] = self.local.__dict__.setdefault("stack", [])
        frame = [0.0, 0.0]  # CPU and wall time of timed stages nested in this one
        stack.append(frame)
        c0, w0 = time.thread_time(), time.perf_counter()
        try:
            yield
        finally:
            dc, dw = time.thread_time() - c0, time.perf_counter() - w0
            # by identity, not the top: an async stage stays open across awaits, where another task may time
            i = next(k for k in range(len(stack) - 1, -1, -1) if stack[k] is frame)
            del stack[i]
            if i > 0:
                stack[i - 1][0] += dc
                stack[i - 1][1] += dw
            with self.lock:
                s = self.stages.setdefault(name, _Stage())
                s.cpu_s += dc - frame[0]
                s.wall_s += dw - frame[1]
                s.calls += 1

    def wrap(self, fn: Callable, name: str | Callable[..., str]) -> Callable:
        """``fn`` timed as ``name`` (or as ``name(*args)``, e.g. per camera)."""

        @functools.wraps(fn)
        def timed_fn(*args: Any, **kwargs: Any) -> Any:
            with self.timed(name(*args) if callable(name) else name):
                return fn(*args, **kwargs)

        return timed_fn

    def wrap_async(self, fn: Callable, name: str) -> Callable:
        """A coroutine function timed as ``name``: the CPU time of its thread until it returns, awaits included
        (in lock-step nothing else runs on the loop meanwhile)."""

        @functools.wraps(fn)
        async def timed_fn(*args: Any, **kwargs: Any) -> Any:
            with self.timed(name):
                return await fn(*args, **kwargs)

        return timed_fn


@contextlib.contextmanager
def _patched(timers: StageTimers) -> Iterator[dict[str, float]]:
    """The stage timers in place for the duration; the returned dict gets the loop's start and end times."""
    from genie.evaluation.simclock import SimStepClock
    from genie.navigation.events import EventLog
    from genie.navigation.goal import GoalTracker
    from genie.navigation.guard import CollisionGuard
    from genie.navigation.localization import Localizer
    from genie.navigation.mapping.local_map import LocalMap
    from genie.navigation.navigator import Navigator
    from genie.navigation.perception_cycle import PerceptionCycle
    from genie.perception.classical import ClassicalTraversability
    from genie.planning import Planner
    from genie.rover import earth_rover
    from genie.sim import cameras
    from genie.sim.effects import Effects
    from genie.sim.simulator import Simulator

    targets: list[tuple[Any, str, str | Callable[..., str]]] = [
        (cameras.CameraRig, "render_snap", lambda _rig, name, _snap: f"render {name} camera"),
        (Effects, "apply", "camera effects (lens, link)"),
        (cameras, "encode_jpeg", "JPEG encode"),
        (earth_rover, "decode_image", "JPEG decode"),
        (ClassicalTraversability, "predict", "perception (classical)"),
        (PerceptionCycle, "to_bev", "BEV projection"),
        (CollisionGuard, "blocked", "collision guard"),
        (Planner, "plan", "planner"),
        (LocalMap, "fuse", "local map + route"),
        (LocalMap, "apply_memory", "local map + route"),
        (Simulator, "_substep", "physics, link, telemetry (20 ms steps)"),
        (Localizer, "update", "localization (EKF)"),
        (GoalTracker, "update_route", "local map + route"),
        (EventLog, "__call__", "logging (events)"),
    ]
    #: the SDK requests on the navigator's thread: the HTTP client, and in process the app's routing and JSON
    #: too (the simulator's own work runs on worker threads and is timed by the stages above)
    requests = [(earth_rover.EarthRoverClient, "_request"), (SimStepClock, "sleep")]
    saved = [(owner, attr, owner.__dict__[attr]) for owner, attr, _ in targets]
    saved += [(owner, attr, owner.__dict__[attr]) for owner, attr in requests]
    marks: dict[str, float] = {}
    run = Navigator.run

    async def marked_run(self: Navigator) -> Any:
        marks["loop_cpu0"], marks["loop_wall0"] = time.process_time(), time.perf_counter()
        try:
            return await run(self)
        finally:
            marks["loop_cpu1"], marks["loop_wall1"] = time.process_time(), time.perf_counter()

    try:
        for owner, attr, name in targets:
            setattr(owner, attr, timers.wrap(owner.__dict__[attr], name))
        for owner, attr in requests:
            setattr(owner, attr, timers.wrap_async(owner.__dict__[attr], SDK_REQUESTS))
        Navigator.run = marked_run  # type: ignore[method-assign]
        yield marks
    finally:
        Navigator.run = run  # type: ignore[method-assign]
        for owner, attr, fn in saved:
            setattr(owner, attr, fn)


def one_run(scenario: str, seconds: float, camera_scale: float, transport: str = "auto") -> dict[str, Any]:
    """One timed mission: throughput of its navigator loop and of the whole run (setup included)."""
    from genie.evaluation.runner import RunOptions, run_mission
    from genie.evaluation.suite import mission_from_scenario

    opts = RunOptions(
        perception="classical", strategy="fusion", control="stop-and-go", time_limit_s=seconds,
        camera_scale=camera_scale, out_dir=None, rrd=False, sim_transport=transport,
    )  # fmt: skip
    mission = mission_from_scenario(scenario)
    timers = StageTimers()
    with _patched(timers) as marks:
        c0, w0 = time.process_time(), time.perf_counter()
        record = run_mission(mission, opts)
        c1, w1 = time.process_time(), time.perf_counter()
    result = record["result"]
    sim_s = float(result["elapsed_s"])
    loop_cpu, loop_wall = marks["loop_cpu1"] - marks["loop_cpu0"], marks["loop_wall1"] - marks["loop_wall0"]
    timed = {k: v.cpu_s for k, v in sorted(timers.stages.items(), key=lambda kv: -kv[1].cpu_s)}
    # stages timed outside the loop (none today: the setup renders no frame) would not belong to it
    timed[REST] = max(0.0, loop_cpu - sum(timed.values()))
    return {
        "sim_s": sim_s,
        "wall_s": w1 - w0,
        "cpu_s": c1 - c0,
        "x_wall": sim_s / (w1 - w0),
        "x_cpu": sim_s / (c1 - c0),
        "loop_wall_s": loop_wall,
        "loop_cpu_s": loop_cpu,
        "loop_x_wall": sim_s / loop_wall,
        "loop_x_cpu": sim_s / loop_cpu,
        "setup_cpu_s": (c1 - c0) - loop_cpu,
        "frames": result["frames"],
        "plans": result["plans"],
        "status": result["status"],
        "checkpoints_reached": result["checkpoints_reached"],
        "stage_cpu_s": timed,
        "stage_calls": {k: v.calls for k, v in timers.stages.items()},
    }


def _case(samples: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians over one scenario's runs, and each stage's share of the loop's CPU time."""
    case: dict[str, Any] = {"runs": samples, "status": samples[0]["status"]}
    for k in ("x_wall", "x_cpu", "loop_x_wall", "loop_x_cpu", "wall_s", "cpu_s", "loop_cpu_s", "setup_cpu_s"):
        case[f"{k}_median"] = float(np.median([s[k] for s in samples]))
    names = samples[0]["stage_cpu_s"].keys()
    med = {k: float(np.median([s["stage_cpu_s"].get(k, 0.0) for s in samples])) for k in names}
    total = sum(med.values())
    case["stage_cpu_s_median"] = med
    case["stage_share"] = {k: v / total for k, v in med.items()} if total > 0 else {}
    return case


def run(
    seconds: float = 120.0,
    scenarios: tuple[str, ...] = DEFAULT_SCENARIOS,
    runs: int = 3,
    camera_scale: float = 0.5,
    transports: tuple[str, ...] = ("auto",),
) -> dict[str, Any]:
    """``runs`` timed missions per scenario and SDK transport, interleaved so that a busy spell on a shared
    machine hits every variant alike; figures are medians over runs. ``auto`` is what evaluation uses (the
    simulator's app in process); ``loopback`` serves it on a port, as ``genie sim`` does."""
    import cv2
    from threadpoolctl import threadpool_limits

    cv2.setNumThreads(1)
    out: dict[str, Any] = {
        "sim_seconds": seconds, "camera_scale": camera_scale, "runs": runs, "cpu_count": os.cpu_count(),
        "perception": "classical", "strategy": "fusion", "control": "stop-and-go", "clock": "lockstep",
        "target_x": TARGET_X,
    }  # fmt: skip
    samples: dict[str, dict[str, list]] = {tr: {name: [] for name in scenarios} for tr in transports}
    with threadpool_limits(1):
        for _ in range(runs):
            for name in scenarios:
                for tr in transports:
                    samples[tr][name].append(one_run(name, seconds, camera_scale, tr))
    out["transports"] = {tr: {name: _case(s) for name, s in by.items()} for tr, by in samples.items()}
    auto = out["transports"][transports[0]]
    out["loop_x_cpu_median_all"] = float(np.median([c["loop_x_cpu_median"] for c in auto.values()]))
    out["x_cpu_median_all"] = float(np.median([c["x_cpu_median"] for c in auto.values()]))
    out["x_wall_median_all"] = float(np.median([c["x_wall_median"] for c in auto.values()]))
    out["meets_target"] = out["loop_x_cpu_median_all"] >= TARGET_X
    if "loopback" in out["transports"] and "auto" in out["transports"]:
        lb, ip = out["transports"]["loopback"], out["transports"]["auto"]
        # how many times the loop's CPU time the loopback server costs against the app in process
        out["loopback_vs_in_process_cpu"] = {
            n: lb[n]["loop_cpu_s_median"] / c["loop_cpu_s_median"] for n, c in ip.items()
        }
    return out
