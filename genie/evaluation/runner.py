"""One mission run end to end — the built-in simulator or a real SDK, perception, navigator, score, record.

Shared by ``genie mission run`` and the mission-suite evaluation, so a headless run and an evaluation run
are the same code path. With no rover URL the mission's scenario is loaded into the built-in simulator
(its checkpoints replaced by the mission's), served over the real SDK HTTP API on a loopback port, and
driven on the lock-step clock by default: repeatable, and as fast as this machine computes.
"""

from __future__ import annotations

import asyncio
import datetime as dt
import json
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from genie.evaluation.signal_stop import SignalStop, confirm_stop
from genie.geometry.robots import get_profile
from genie.navigation import CycleInfo, Navigator, NavigatorConfig, Target
from genie.navigation.config import CheckpointConfig
from genie.navigation.control.commands import ControlConfig
from genie.planning import PlannerConfig
from genie.rover import EarthRoverClient
from missions import Mission, load_rules, score_run

PERCEPTIONS = ("classical", "samtp", "ground-truth")


@dataclass
class RunOptions:
    rover_url: str | None = None  #: None = the built-in simulator with the mission's scenario
    perception: str = "classical"
    samtp_checkpoint: str | None = None
    strategy: str = "fusion"
    control: str = "continuous"
    scenario: str | None = None  #: override the mission's scenario (bundled name or file)
    clock: str = "lockstep"  #: simulator clock: lockstep | fast | realtime
    speed: float = 8.0  #: for clock fast
    seed: int | None = None  #: override the scenario's world seed
    robot: str = "earth_rover_zero"  #: profile for a real rover (the simulator's scenario names its own)
    time_limit_s: float | None = None  #: default: the mission's, else the rule file's
    out_dir: str | None = None  #: run record (JSON) and recording (.rrd) go here; None = nothing written
    rrd: bool = True
    vlm: Any = None
    navigator: dict = field(default_factory=dict)  #: NavigatorConfig field overrides
    camera_scale: float = 1.0  #: built-in simulator: render the front camera at this fraction of its size


def build_model(opts: RunOptions, sim_url: str | None) -> Any:
    if opts.perception == "classical":
        from genie.perception import ClassicalTraversability

        return ClassicalTraversability()
    if opts.perception == "samtp":
        from genie.perception import default_model

        model = default_model(opts.samtp_checkpoint)
        if type(model).__name__ == "ClassicalTraversability":
            raise ValueError("--perception samtp needs --checkpoint or $GENIE_SAMTP_CHECKPOINT")
        return model
    if opts.perception == "ground-truth":
        if sim_url is None:
            raise ValueError("--perception ground-truth needs the built-in simulator (no --rover-url)")
        from genie.evaluation.groundtruth import GroundTruthModel

        return GroundTruthModel(sim_url)
    raise ValueError(f"perception must be one of {PERCEPTIONS}, got {opts.perception!r}")


def scenario_for(mission: Mission, opts: RunOptions):
    """The simulator scenario of a mission, with the mission's checkpoints and the requested clock."""
    from genie.commands.sim import resolve_scenario
    from genie.sim.scenarios import LatLon

    name = opts.scenario or mission.scenario
    if not name:
        raise ValueError(f"mission {mission.name!r} names no scenario: give --scenario or --rover-url")
    sc = resolve_scenario(name)
    cps = [LatLon(lat=c.latitude, lon=c.longitude) for c in mission.checkpoints]
    mcfg = sc.mission.model_copy(update={"checkpoint_list": cps, "radius_m": mission.radius_m, "checkpoints": None})
    clock = sc.clock.model_copy(update={"mode": opts.clock, "speed": opts.speed if opts.clock == "fast" else 1.0})
    update: dict[str, Any] = {"mission": mcfg, "clock": clock}
    if opts.camera_scale != 1.0:
        update["robot"] = sc.robot.model_copy(update={"front_camera_scale": opts.camera_scale})
    if opts.seed is not None:
        update["world"] = sc.world.model_copy(update={"seed": opts.seed})
    return sc.model_copy(update=update)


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
    if url is None:
        from genie.sim.server import ServerThread
        from genie.sim.simulator import Simulator

        scenario = scenario_for(mission, opts)
        sim = Simulator(scenario)
        profile = sim.profile
        server = ServerThread(sim).start()
        url = server.url
    clock = None
    if sim is not None and opts.clock == "lockstep":
        from genie.evaluation.simclock import SimStepClock

        clock = SimStepClock(url)
    model = build_model(opts, url if sim is not None else None)
    lamp = 1 if scenario is not None and _is_dark(scenario) else None
    cfg = NavigatorConfig(
        control=ControlConfig(mode=opts.control),
        planner=PlannerConfig(strategy=opts.strategy),
        time_limit_s=limit,
        checkpoints=CheckpointConfig(radius_m=mission.radius_m),
        lamp=lamp,
    )
    if opts.navigator:
        cfg = cfg.with_overrides(opts.navigator)
    targets = [Target(c.sequence, c.latitude, c.longitude, mission.radius_for(c), c.name) for c in mission.checkpoints]
    out = Path(opts.out_dir) if opts.out_dir else None
    rover = EarthRoverClient(url, timeout_s=30.0 if clock is not None else 5.0)
    nav = Navigator(rover, model, profile, cfg, targets=targets, clock=clock, vlm=opts.vlm)
    recorder = None
    if out is not None and opts.rrd:
        from genie.viz.recording import make_recorder

        recorder = make_recorder(out / "run.rrd", nav.projector)
    last = [-1.0]

    def on_cycle(info: CycleInfo) -> None:
        if recorder is not None:
            if info.t < 1.0 and nav.status().frame is not None:
                recorder.checkpoints(np.array([nav.checkpoint_world(i) for i in range(len(nav.targets))], float))
            recorder.cycle(info)
        if progress is not None and info.t - last[0] >= 1.0:
            last[0] = info.t
            progress(progress_line(info, nav))

    nav.on_cycle = on_cycle
    nav.on_event = recorder.event if recorder is not None else None
    wall0 = time.perf_counter()
    truth: dict[str, Any] | None = None
    stop_check: dict[str, Any] | None = None
    try:
        result = await stopper.drive(nav)
        if sim is not None:
            if clock is not None:
                await clock.sleep(0.5)  # let the final stop reach the simulated rover
            async with httpx.AsyncClient(base_url=url, timeout=30) as h:
                st = (await h.get("/sim/state")).json()
            truth = {k: st[k] for k in ("east_m", "north_m", "collisions", "flipped", "flip_reason", "odometer_m")}
            truth["final_speed_mps"] = st["speed_mps"]
            truth["final_command"] = st["command"]
            truth["watchdog_stops"] = st["watchdog_stops"]
        if stopper.signum is not None:
            # the navigator's own stop went through its client; one more on a fresh connection, checked,
            # is what the operator is told about
            ok, detail = await confirm_stop(url)
            stop_check = {"name": stopper.name, "number": stopper.signum, "stop_acknowledged": ok, "detail": detail}
    finally:
        await rover.aclose()
        if clock is not None:
            await clock.aclose()
        if hasattr(model, "aclose"):
            await model.aclose()
        if recorder is not None:
            recorder.close()
        if server is not None:
            server.stop()
    wall = time.perf_counter() - wall0
    flipped = bool(result.flipped or (truth or {}).get("flipped", False))
    score = score_run(
        rules,
        mission.points,
        len(mission.checkpoints) if not result.sdk_mission else max(result.checkpoints_total, 1),
        min(result.checkpoints_reached, len(mission.checkpoints))
        if not result.sdk_mission
        else result.checkpoints_reached,
        interventions=0,
        flipped=flipped,
        elapsed_s=result.elapsed_s,
        reached_times_s=result.reached_times_s,
        time_limit_s=limit,
    )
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
        "wall_s": round(wall, 2),
        "files": {},
    }
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        if recorder is not None and getattr(recorder, "path", None):
            record["files"]["rrd"] = str(recorder.path)
        record["files"]["record"] = str(out / "run.json")
        (out / "run.json").write_text(json.dumps(record, indent=1, default=_json_default))
    return record


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _is_dark(scenario) -> bool:
    from genie.sim.scenarios import hours

    h = hours(scenario.environment.time_of_day)
    return h < 6.5 or h > 20.0


def run_mission(
    mission: Mission,
    opts: RunOptions,
    progress: Callable[[str], None] | None = None,
    stop_signals: Iterable[int] = (),
    notice: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    return asyncio.run(run_mission_async(mission, opts, progress, stop_signals, notice))
