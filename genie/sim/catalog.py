"""Finding a simulator scenario (a bundled name or a file), fitting it to a mission, and what the navigator
must know about it. Shared by the CLI, the evaluation and the server, so all three load the same world."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from genie.sim.scenarios import LatLon, Scenario, ScenarioError, bundled, hours, load_scenario
from genie.sim.world_seeds import parse_world_name
from missions import Mission

#: before this hour or after the second the scene is dark: the rover's lamp goes on
DAWN_H, DUSK_H = 6.5, 20.0


def resolve_scenario(name: str) -> Scenario:
    """A scenario file, a bundled scenario by its name with or without the number (``01_campus_loop``,
    ``campus_loop``), or a generated world by its name (``campus@17``: family and seed)."""
    path = Path(name)
    if path.is_file():
        return load_scenario(path)
    world = parse_world_name(name)
    if world is not None:
        from genie.sim.families import family_scenario

        return family_scenario(*world)
    options = bundled()
    for stem, p in options.items():
        if name in (stem, stem.split("_", 1)[-1]):
            return load_scenario(p)
    raise ScenarioError(
        f"no scenario file {name!r} and no bundled scenario of that name; bundled: {', '.join(options)}"
    )


def is_dark(scenario: Scenario) -> bool:
    h = hours(scenario.environment.time_of_day)
    return h < DAWN_H or h > DUSK_H


def mission_scenario(
    mission: Mission,
    *,
    scenario: str | None = None,
    clock: str = "lockstep",
    speed: float = 8.0,
    seed: int | None = None,
    camera_scale: float = 1.0,
) -> Scenario:
    """The mission's scenario (or ``scenario``) with the mission's checkpoints and radius, on ``clock``
    (``speed`` for the fast clock), optionally another world seed and a smaller front camera."""
    name = scenario or mission.scenario
    if not name:
        raise ValueError(f"mission {mission.name!r} names no scenario: give --scenario or --rover-url")
    sc = resolve_scenario(name)
    cps = [LatLon(lat=c.latitude, lon=c.longitude) for c in mission.checkpoints]
    mcfg = sc.mission.model_copy(update={"checkpoint_list": cps, "radius_m": mission.radius_m, "checkpoints": None})
    clk = sc.clock.model_copy(update={"mode": clock, "speed": speed if clock == "fast" else 1.0})
    update: dict[str, Any] = {"mission": mcfg, "clock": clk}
    if camera_scale != 1.0:
        update["robot"] = sc.robot.model_copy(update={"front_camera_scale": camera_scale})
    if seed is not None:
        update["world"] = sc.world.model_copy(update={"seed": seed})
    return sc.model_copy(update=update)
