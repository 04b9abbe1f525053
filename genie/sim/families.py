"""Scenario families: distributions over worlds, so a result is a mean over many worlds, not eight.

A family (``campus``, ``park``, ``city``) is one of the world generator's layouts with a distribution
over every knob the simulator has: world size, dead ends and closed streets (junction types), the path
surface and the surfaces' colours, obstacles on and beside the paths, trees, puddles, pedestrians, the
number of checkpoints, time of day, weather and glare, the robot (and its camera mount and lens within
the profile's tolerance), GPS and compass noise, and the link's latency, jitter, loss, frame rate,
compression and frame drops. :func:`family_scenario` draws one world from a seed; the same family and
seed always give the same scenario, and so the same world, bit for bit. Seeds are split into dev and
test ranges (:mod:`genie.sim.world_seeds`).
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from typing import Any

import numpy as np

from genie.sim import materials as M
from genie.sim.scenarios import Scenario, ScenarioError, parse_scenario
from genie.sim.world_seeds import SplitError, split_of, world_name

Rng = np.random.Generator

#: the robot's camera as built against the profile: height (m), pitch (degrees), focal length (fraction)
CAMERA_TOLERANCE = {"height_m": 0.02, "pitch_deg": 2.0, "focal": 0.03}


def _hhmm(hours: float) -> str:
    minutes = round(hours * 60) % (24 * 60)
    return f"{minutes // 60:02d}:{minutes % 60:02d}"


def _colour(rng: Rng, material: int, spread: float = 0.12) -> list[int]:
    """A material's table colour, each channel scaled by up to ±``spread`` (worn, new, wet-looking)."""
    base = np.asarray(M.MATERIALS[material].rgb, np.float64)
    return [int(c) for c in np.clip(np.round(base * rng.uniform(1 - spread, 1 + spread, 3)), 0, 255)]


def _conditions(rng: Rng, night_prob: float) -> dict[str, Any]:
    """Time of day, weather and glare: mostly daylight, some dusk and night; low sun brings glare."""
    if rng.random() < night_prob:
        hour = float(rng.choice([rng.uniform(20.5, 23.5), rng.uniform(4.5, 6.0)]))
    else:
        hour = float(rng.uniform(6.5, 20.0))
    weather = str(rng.choice(["clear", "overcast", "rain", "fog"], p=[0.45, 0.3, 0.18, 0.07]))
    low_sun = 6.5 <= hour < 8.5 or 17.5 < hour <= 20.0
    glare = round(float(rng.uniform(0.2, 0.7)), 2) if low_sun and weather == "clear" else 0.0
    return {"time_of_day": _hhmm(hour), "weather": weather, "glare": glare}


def _robot(rng: Rng, mini_prob: float) -> dict[str, Any]:
    """Which rover, and how far its camera sits from the profile's mount and lens (within tolerance)."""
    tol = CAMERA_TOLERANCE
    return {
        "profile": "earth_rover_mini" if rng.random() < mini_prob else "earth_rover_zero",
        "camera_height_offset_m": round(float(rng.uniform(-tol["height_m"], tol["height_m"])), 4),
        "camera_pitch_offset_deg": round(float(rng.uniform(-tol["pitch_deg"], tol["pitch_deg"])), 3),
        "lens_focal_scale": round(float(rng.uniform(1 - tol["focal"], 1 + tol["focal"])), 4),
    }


def _sensors(rng: Rng, mini: bool) -> dict[str, Any]:
    """GPS and compass noise around the profile's defaults (the Mini's are worse), from 0.7× to 1.6×."""
    gps, gps_bias, jump, compass, compass_bias = (2.0, 2.5, 0.03, 4.0, 6.0) if mini else (0.8, 1.2, 0.008, 2.0, 3.0)
    k = lambda: float(rng.uniform(0.7, 1.6))  # noqa: E731
    return {
        "gps_noise_m": round(gps * k(), 3),
        "gps_bias_m": round(gps_bias * k(), 3),
        "gps_jump_prob": round(jump * k(), 4),
        "gps_jump_m": round(float(rng.uniform(5.0, 12.0)), 2),
        "compass_noise_deg": round(compass * k(), 3),
        "compass_bias_deg": round(compass_bias * k(), 3),
    }


def _link(rng: Rng) -> dict[str, Any]:
    """The camera and command link: latency, jitter, loss, ERC's 3–5 fps, compression and frame drops."""
    latency = float(rng.uniform(60.0, 320.0))
    return {
        "latency_ms": round(latency, 1),
        "jitter_ms": round(latency * float(rng.uniform(0.15, 0.5)), 1),
        "loss": round(float(rng.uniform(0.0, 0.05)), 4),
        "fps": float(rng.choice([3.0, 4.0, 5.0])),
        "jpeg_quality": int(rng.integers(30, 71)),
        "frame_drop": round(float(rng.uniform(0.0, 0.08)), 4),
        "late_frame_prob": round(float(rng.uniform(0.0, 0.08)), 4),
    }


def _campus(rng: Rng) -> dict[str, Any]:
    surface = str(rng.choice(["paved", "paved", "sidewalk", "gravel", "plaza"]))
    return {
        "size_m": round(float(rng.uniform(170.0, 230.0)), 1),
        "dead_ends": int(rng.integers(0, 4)),
        "path_surface": surface,
        "surface_colours": {surface: _colour(rng, M.material_id(surface)), "grass": _colour(rng, M.GRASS)},
        "pedestrians": int(rng.integers(2, 16)),
        "clutter": round(float(rng.uniform(0.5, 2.0)), 3),
        "trees": int(rng.integers(30, 121)),
        "puddles": round(float(rng.uniform(0.0, 2.0)), 3),
    }


def _park(rng: Rng) -> dict[str, Any]:
    return {
        "size_m": round(float(rng.uniform(170.0, 230.0)), 1),
        "surface_colours": {name: _colour(rng, M.material_id(name)) for name in ("paved", "dirt", "grass")},
        "pedestrians": int(rng.integers(2, 14)),
        "clutter": round(float(rng.uniform(0.5, 2.0)), 3),
        "trees": int(rng.integers(40, 161)),
        "puddles": round(float(rng.uniform(0.5, 3.0)), 3),
    }


def _city(rng: Rng) -> dict[str, Any]:
    return {
        "size_m": round(float(rng.uniform(200.0, 270.0)), 1),
        "closed_streets": round(float(rng.uniform(0.2, 1.0)), 3),
        "surface_colours": {"sidewalk": _colour(rng, M.SIDEWALK), "road": _colour(rng, M.ROAD)},
        "pedestrians": int(rng.integers(6, 31)),
        "clutter": round(float(rng.uniform(0.8, 2.2)), 3),
        "puddles": round(float(rng.uniform(0.0, 2.0)), 3),
    }


#: family → (layout, its world draws, points of one of its missions, P(night), P(the Mini))
FAMILIES: dict[str, tuple[str, Callable[[Rng], dict[str, Any]], int, float, float]] = {
    "campus": ("campus", _campus, 4, 0.15, 0.25),
    "park": ("park", _park, 6, 0.15, 0.25),
    "city": ("city", _city, 7, 0.1, 0.25),
}


def family_rng(family: str, seed: int) -> Rng:
    """The family's own stream for ``seed``: ``campus@5`` and ``city@5`` share nothing."""
    return np.random.default_rng([zlib.crc32(family.encode()), seed])


def family_scenario_dict(family: str, seed: int) -> dict[str, Any]:
    """The scenario file (as a mapping) that ``family`` draws for ``seed``; every draw in a fixed order. A
    seed in no split names no world, so that every world run is a dev or a test world."""
    if family not in FAMILIES:
        raise ScenarioError(f"unknown scenario family {family!r}; known: {', '.join(FAMILIES)}")
    try:
        split = split_of(seed)
    except SplitError as exc:
        raise ScenarioError(f"world {world_name(family, seed)}: {exc}") from None
    layout, draw_world, points, night_prob, mini_prob = FAMILIES[family]
    rng = family_rng(family, seed)
    world = {"layout": layout, "seed": int(rng.integers(2**31 - 1)), **draw_world(rng)}
    robot = _robot(rng, mini_prob)
    environment = _conditions(rng, night_prob)
    sensors = _sensors(rng, "mini" in robot["profile"])
    link = _link(rng)
    checkpoints = int(rng.integers(3, 7))
    name = world_name(family, seed)
    return {
        "name": name,
        "description": f"{family} world {seed} ({split} split), drawn from the {family} family",
        "points": points,
        "world": world,
        "robot": robot,
        "mission": {"checkpoints": checkpoints},
        "environment": environment,
        "sensors": sensors,
        "link": link,
    }


def family_scenario(family: str, seed: int) -> Scenario:
    """World ``seed`` of ``family`` as a validated scenario (the seed must be in a split)."""
    return parse_scenario(family_scenario_dict(family, seed), world_name(family, seed))
