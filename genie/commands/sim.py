"""Serve a simulated Earth Rover over the real Earth Rovers SDK HTTP API (default port 8000).

Any SDK client (genie.rover.EarthRoverClient, the navigator, the SDK's own examples) drives it unchanged.
Simulator-only endpoints live under /sim/... (state, step, faults, reset, scenario, groundtruth, map).
"""

from __future__ import annotations

import argparse

from genie.sim.catalog import resolve_scenario


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8000, help="port (the SDK's default is 8000)")
    parser.add_argument(
        "--scenario",
        default="campus_loop",
        help="scenario YAML file, the name of a bundled one under missions/scenarios (default campus_loop), or a "
        "generated world (campus@17: family@seed)",
    )
    parser.add_argument("--clock", choices=["realtime", "fast", "lockstep"], help="override the scenario's clock mode")
    parser.add_argument("--speed", type=float, help="speed factor for --clock fast")
    parser.add_argument("--seed", type=int, help="override the world seed")
    parser.add_argument("--no-mission", action="store_true", help="no MISSION_SLUG: nothing gated")
    parser.add_argument("--strict-control", action="store_true", help="reject /control values outside [-1, 1]")
    parser.add_argument("--list", action="store_true", help="list the bundled scenarios and exit")


def run(args: argparse.Namespace) -> int:
    from genie.sim.clock import SimClock
    from genie.sim.scenarios import ScenarioError, bundled, load_scenario
    from genie.sim.server import serve
    from genie.sim.simulator import Simulator

    if args.list:
        for stem, p in bundled().items():
            sc = load_scenario(p)
            print(f"{stem:24s} {sc.points:2d} pts  {sc.world.layout:6s} {sc.robot.profile:17s} {sc.description}")
        return 0
    try:
        sc = resolve_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"genie sim: {exc}")
        return 2
    updates: dict = {}
    if args.seed is not None:
        updates["world"] = sc.world.model_copy(update={"seed": args.seed})
    if args.no_mission:
        updates["mission"] = None
    if args.strict_control:
        updates["strict_control"] = True
    sc = sc.model_copy(update=updates)
    mode = args.clock or sc.clock.mode
    speed = args.speed if args.speed is not None else sc.clock.speed
    clock = SimClock(mode, speed if mode == "fast" else 1.0, sc.clock.epoch)
    print(f"genie sim: scenario {sc.name!r} ({sc.points} pts), {sc.robot.profile}, clock {mode} ×{clock.speed:g}")
    sim = Simulator(sc, clock=clock)
    print(f"genie sim: SDK API on http://{args.host}:{args.port}  (mission {sc.mission_slug or 'none'})")
    serve(sim, args.host, args.port)
    return 0
