"""Scripted fake-world runs that reach every recovery behaviour, reduced to what the rover was sent.

The bundled scenarios rarely get stuck within a short run; these worlds (from the navigator's unit tests:
a wall the camera sees, a wall it misses, a post against the nose, a remembered wall the route must go
round, an edge under the guard) do within simulated minutes. Regenerate with
``.venv/bin/python -m tests.navigation.scripted`` only on purpose, in a commit that says why.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

EXPECTED = Path(__file__).with_name("scripted_expected.json")


def _config(**fields: Any):
    from genie.navigator import NavigatorConfig  # the name users' scripts import, before and after the move

    base = NavigatorConfig(time_limit_s=fields.pop("time_limit_s"))
    return base.with_overrides(fields) if hasattr(base, "with_overrides") else NavigatorConfig(**fields)


def _first(*modules: str):
    """The first of these modules that imports (the names before and after the navigation package)."""
    import importlib

    for name in modules:
        try:
            return importlib.import_module(name)
        except ImportError:
            continue
    raise ImportError(modules)


def _run(nav, rover) -> dict[str, Any]:
    import tests.navigation.fakes as tn

    r = tn.run(nav)
    events = json.loads(json.dumps(r.events, default=float))
    controls = [[round(float(t), 4), round(float(lin), 6), round(float(ang), 6)] for t, lin, ang in rover.controls]
    return {"status": r.status, "reached": r.checkpoints_reached, "controls": controls, "events": events}


def wall_without_operator() -> dict[str, Any]:
    import tests.navigation.fakes as tn

    nav, rover, _ = tn.make(model=tn.Wall(), time_limit_s=400.0)
    return _run(nav, rover)


def wall_with_operator() -> dict[str, Any]:
    import tests.navigation.fakes as tn

    nav, rover, _ = tn.make(model=tn.Wall(), time_limit_s=400.0, rover_kw={"checkpoints_enu": ((0.0, 8.0),)})

    async def operator(info: dict) -> bool:
        nav.model = tn.OpenGround()
        return True

    nav.on_intervention = operator
    return _run(nav, rover)


def stall_against_unseen_wall() -> dict[str, Any]:
    import tests.navigation.fakes as tn

    clock = tn.FakeClock()
    rover = tn.WalledRover(clock, checkpoints_enu=((0.0, 10.0),))
    nav = tn.Navigator(rover, tn.OpenGround(), tn.PROFILE, _config(time_limit_s=240.0), clock=clock)
    return _run(nav, rover)


def pinned_against_post() -> dict[str, Any]:
    import tests.navigation.fakes as tn

    clock = tn.FakeClock()
    rover = tn.PinnedRover(clock, checkpoints_enu=((0.0, -10.0),))
    nav = tn.Navigator(rover, tn.OpenGround(), tn.PROFILE, _config(time_limit_s=120.0, backoff_m=0.4), clock=clock)
    return _run(nav, rover)


def _walled(route: bool) -> dict[str, Any]:
    import numpy as np

    import tests.navigation.fakes as tn

    route_config = _first("genie.navigation.mapping.route", "genie.route_planner").RouteConfig

    nav, rover, _ = tn.make(
        rover_kw={"checkpoints_enu": ((0.0, 30.0),)}, time_limit_s=150.0, route=route_config(enabled=route)
    )

    def remember_wall(_info) -> None:
        if nav.map is not None and not nav.map.dead_ends:
            for x in np.arange(-30.0, 10.5, 1.5):
                nav.map.mark_dead_end(float(x), 14.0, 1.0)

    nav.on_cycle = remember_wall
    return _run(nav, rover)


def _edge(mode: str) -> dict[str, Any]:
    import tests.navigation.fakes as tn

    control_config = _first("genie.navigation.control", "genie.control").ControlConfig

    clock = tn.FakeClock()
    rover = tn.FakeRover(clock, checkpoints_enu=((-6.0, 12.0),))
    cfg = _config(time_limit_s=120.0, control=control_config(mode=mode))
    nav = tn.Navigator(rover, tn.EdgeAhead(rover), tn.PROFILE, cfg, clock=clock)
    return _run(nav, rover)


CASES: dict[str, Callable[[], dict[str, Any]]] = {
    "wall_without_operator": wall_without_operator,
    "wall_with_operator": wall_with_operator,
    "stall_against_unseen_wall": stall_against_unseen_wall,
    "pinned_against_post": pinned_against_post,
    "remembered_wall_route": lambda: _walled(True),
    "remembered_wall_no_route": lambda: _walled(False),
    "edge_under_guard_stop_and_go": lambda: _edge("stop-and-go"),
    "edge_under_guard_continuous": lambda: _edge("continuous"),
}


def main() -> None:
    names = sys.argv[1:] or list(CASES)
    expected = json.loads(EXPECTED.read_text()) if EXPECTED.exists() else {}
    for name in names:
        expected[name] = CASES[name]()
        e = expected[name]
        kinds = sorted({ev["event"] for ev in e["events"]})
        print(f"{name}: {e['status']}, {len(e['controls'])} commands, events {kinds}", flush=True)
    EXPECTED.write_text(json.dumps(expected, separators=(",", ":")) + "\n")


if __name__ == "__main__":
    main()
