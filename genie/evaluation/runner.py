"""One mission run end to end — the built-in simulator or a real SDK, perception, navigator, score, record.

Shared by ``genie mission run`` and the mission-suite evaluation, so a headless run and an evaluation run
are the same code path. With no rover URL the mission's scenario is loaded into the built-in simulator
(its checkpoints replaced by the mission's) and driven through its SDK HTTP API on the lock-step clock by
default: repeatable, and as fast as this machine computes. On that clock the navigator calls the SDK app in
process (:mod:`genie.sim.in_process`); otherwise the app is served on a loopback port.
"""

from __future__ import annotations

import asyncio
import datetime as dt
import json
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import httpx

from genie.evaluation.cores import leave_a_core
from genie.evaluation.options import RunOptions, mission_targets
from genie.evaluation.results_log import json_default
from genie.evaluation.signal_stop import SignalStop, confirm_stop
from genie.geometry.robots import get_profile
from genie.navigation import CycleInfo, Navigator, RunResult
from genie.perception.factory import build_model
from genie.rover import EarthRoverClient
from genie.sim.catalog import is_dark, mission_scenario
from missions import Mission, load_rules, score_run
from missions.scoring import ScoreBreakdown

if TYPE_CHECKING:
    from genie.evaluation.simclock import SimStepClock
    from genie.navigation import NavigatorConfig, Target


def scenario_for(mission: Mission, opts: RunOptions):
    """The simulator scenario of a mission, with the mission's checkpoints and the requested clock."""
    return mission_scenario(
        mission, scenario=opts.scenario, clock=opts.clock, speed=opts.speed, seed=opts.seed,
        camera_scale=opts.camera_scale,
    )  # fmt: skip


def progress_line(info: CycleInfo, nav: Navigator) -> str:
    r = nav.result
    d = nav.target_distance()
    speed = info.pose.speed_mps if info.pose else 0.0
    return (
        f"t={info.t:7.1f}s  CP {min(nav.index + 1, len(nav.targets))}/{len(nav.targets)}"
        f"  to go {d if d is not None else math.nan:6.1f} m  v {speed:4.2f} m/s  travelled {r.distance_m:6.1f} m"
        f"  guard {r.guard_stops}  recoveries {r.recoveries}  {nav.cmd.reason[:22]:<22s}"
    )


async def run_mission_async(
    mission: Mission,
    opts: RunOptions,
    progress: Callable[[str], None] | None = None,
    stop_signals: Iterable[int] = (),
    notice: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run one mission; returns the run record (also written to ``opts.out_dir/run.json``).

    ``stop_signals`` (e.g. :data:`~genie.evaluation.signal_stop.STOP_SIGNALS`) end the run in a stop
    instead of killing the process with the rover still driving; the record's ``signal`` says which came
    and whether a last stop on a fresh connection was accepted. Empty by default: a caller running many
    missions (the suite) keeps Ctrl-C for ending all of them. ``notice`` gets one line per signal.
    """
    opts.check_latency()
    with SignalStop(stop_signals, notice) as stopper:
        return await _run_mission(mission, opts, progress, stopper)


async def _run_mission(
    mission: Mission, opts: RunOptions, progress: Callable[[str], None] | None, stopper: SignalStop
) -> dict[str, Any]:
    rules = load_rules(mission.rules)
    limit = opts.time_limit_s or mission.time_limit_s or rules.time_limit_s
    server = sim = None
    url = opts.rover_url
    profile = get_profile(opts.robot)
    scenario = None
    sdk: httpx.AsyncClient | None = None  #: the simulator's app in process (lock-step), shared by every client
    if url is None:
        from genie.sim.simulator import Simulator

        scenario = scenario_for(mission, opts)
        sim = Simulator(scenario)
        profile = sim.profile
        if _in_process(opts, stopper):
            sdk, url = _in_process_client(sim)
        else:
            from genie.sim.server import ServerThread

            server = ServerThread(sim).start()
            url = server.url
    clock = _lockstep_clock(url, sdk) if sim is not None and opts.clock == "lockstep" else None
    model = build_model(
        opts.perception, opts.samtp_checkpoint, url if sim is not None else None, profile.camera, profile.mount
    )
    restore_cores = leave_a_core(model if clock is None else None)  # real time: a core for the loop
    cfg = opts.navigator_config(mission, limit, 1 if scenario is not None and is_dark(scenario) else None)
    targets = mission_targets(mission)
    out = Path(opts.out_dir) if opts.out_dir else None
    rover = EarthRoverClient(url, timeout_s=30.0 if clock is not None else 5.0, client=sdk)
    nav = Navigator(rover, model, profile, cfg, targets=targets, clock=clock, vlm=opts.vlm)
    recorder = _recorder(out, nav, opts, cfg, targets) if out is not None and opts.rrd else None
    _listen(nav, recorder, progress)
    wall0 = time.perf_counter()
    truth: dict[str, Any] | None = None
    stop_check: dict[str, Any] | None = None
    try:
        result = await stopper.drive(nav)
        if sim is not None:
            if clock is not None:
                await clock.sleep(0.5)  # let the final stop reach the simulated rover
            truth = await _sim_truth(url, sdk)
        if stopper.signum is not None:
            # the navigator's own stop went through its client; one more on a fresh connection, checked,
            # is what the operator is told about
            ok, detail = await confirm_stop(url)
            stop_check = {"name": stopper.name, "number": stopper.signum, "stop_acknowledged": ok, "detail": detail}
    finally:
        restore_cores()
        await rover.aclose()
        if clock is not None:
            await clock.aclose()
        if hasattr(model, "aclose"):
            await model.aclose()
        if recorder is not None:
            recorder.close()
        if server is not None:
            server.stop()
        if sdk is not None:
            await sdk.aclose()
    score = _score(rules, mission, result, truth, limit)
    record = {
        "kind": "genie.mission_run",
        "version": 1,
        "created": dt.datetime.now(dt.UTC).isoformat(),
        "mission": mission.to_dict(),
        "options": {k: v for k, v in asdict(opts).items() if k != "vlm"} | {"vlm": opts.vlm is not None},
        "rover": "built-in simulator" if sim is not None else url,
        "scenario": scenario.name if scenario is not None else None,
        "result": result.to_dict(),
        "score": score.to_dict(),
        "score_lines": score.lines(),
        "sim_truth": truth,
        "signal": stop_check,
        "wall_s": round(time.perf_counter() - wall0, 2),
        "files": {},
    }
    if out is not None:
        _write_record(record, out, recorder)
    return record


def _lockstep_clock(url: str, client: httpx.AsyncClient | None = None) -> SimStepClock:
    from genie.evaluation.simclock import SimStepClock

    return SimStepClock(url, client=client)


def _in_process(opts: RunOptions, stopper: SignalStop) -> bool:
    """Does the navigator reach the built-in simulator's app in process? On the lock-step clock nothing waits
    for the wall clock, so sockets, a server thread and its ticker change nothing in the run and only cost
    time. A run that may confirm a stop on a fresh connection after a signal, and a model that reads the
    simulator's ground truth by URL, get the loopback server."""
    if opts.sim_transport not in ("auto", "loopback"):
        raise ValueError(f"sim_transport must be auto or loopback, got {opts.sim_transport!r}")
    return (
        opts.sim_transport == "auto"
        and opts.clock == "lockstep"
        and opts.perception != "ground-truth"
        and not stopper.signals
    )


def _in_process_client(sim: Any) -> tuple[httpx.AsyncClient, str]:
    """An HTTP client on the simulator's SDK app in this process (:mod:`genie.sim.in_process`), and its URL."""
    from genie.sim.in_process import BASE_URL, InProcessClient
    from genie.sim.server import create_app

    sim.warm()  # what the server does before it starts: the first frame request is then not the slow one
    return InProcessClient(create_app(sim)), BASE_URL


def _recorder(out: Path, nav: Navigator, opts: RunOptions, cfg: NavigatorConfig, targets: list[Target]) -> Any:
    """The run's .rrd recording, with the mission's checkpoints on its map."""
    from genie.viz.recording import make_recorder

    recorder = make_recorder(
        out / "run.rrd", nav.projector, config=opts.recording_config(), gps_sigma_m=cfg.localization.gps_sigma_m
    )
    recorder.set_checkpoints(targets)
    return recorder


async def _sim_truth(url: str, client: httpx.AsyncClient | None = None) -> dict[str, Any]:
    """What the simulator knows and the navigator does not: where the rover really is, its collisions."""
    if client is not None:
        st = (await client.get("/sim/state")).json()
    else:
        async with httpx.AsyncClient(base_url=url, timeout=30) as h:
            st = (await h.get("/sim/state")).json()
    truth = {k: st[k] for k in ("east_m", "north_m", "collisions", "flipped", "flip_reason", "odometer_m")}
    truth["final_speed_mps"] = st["speed_mps"]
    truth["final_command"] = st["command"]
    truth["watchdog_stops"] = st["watchdog_stops"]
    truth["longest_moving_gap_s"] = st["counters"].get("longest_moving_gap_s")
    return truth


def _score(rules: Any, mission: Mission, result: RunResult, truth: dict | None, limit: float | None) -> ScoreBreakdown:
    """The ERC score of the run: the mission's checkpoints, or the SDK's when the rover had its own mission."""
    flipped = bool(result.flipped or (truth or {}).get("flipped", False))
    sdk = result.sdk_mission
    return score_run(
        rules,
        mission.points,
        len(mission.checkpoints) if not sdk else max(result.checkpoints_total, 1),
        min(result.checkpoints_reached, len(mission.checkpoints)) if not sdk else result.checkpoints_reached,
        interventions=0,
        flipped=flipped,
        elapsed_s=result.elapsed_s,
        reached_times_s=result.reached_times_s,
        time_limit_s=limit,
    )


def _listen(nav: Navigator, recorder: Any, progress: Callable[[str], None] | None) -> None:
    """Cycles and events go to the recording, and one progress line a simulated second to ``progress``."""
    last = [-1.0]

    def on_cycle(info: CycleInfo) -> None:
        if recorder is not None:
            recorder.cycle(info)
        if progress is not None and info.t - last[0] >= 1.0:
            last[0] = info.t
            progress(progress_line(info, nav))

    nav.on_cycle = on_cycle
    nav.on_event = recorder.event if recorder is not None else None
    nav.on_command = recorder.command if recorder is not None else None


def _write_record(record: dict[str, Any], out: Path, recorder: Any) -> None:
    out.mkdir(parents=True, exist_ok=True)
    if recorder is not None and getattr(recorder, "path", None):
        record["files"]["rrd"] = str(recorder.path)
    record["files"]["record"] = str(out / "run.json")
    (out / "run.json").write_text(json.dumps(record, indent=1, default=json_default))


def run_mission(
    mission: Mission,
    opts: RunOptions,
    progress: Callable[[str], None] | None = None,
    stop_signals: Iterable[int] = (),
    notice: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    return asyncio.run(run_mission_async(mission, opts, progress, stop_signals, notice))
