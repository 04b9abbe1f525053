"""Small hand-built worlds and exact (noise-free, zero-latency) scenarios for the simulator tests."""

from __future__ import annotations

import numpy as np

from genie.sim import materials as M
from genie.sim.scenarios import parse_scenario
from genie.sim.simulator import Simulator
from genie.sim.world import World, empty_world

EXACT = {
    "sensors": {"gps_noise_m": 0, "gps_bias_m": 0, "gps_jump_prob": 0, "compass_noise_deg": 0, "compass_bias_deg": 0},
    "link": {"latency_ms": 0, "jitter_ms": 0, "loss": 0, "frame_drop": 0, "late_frame_prob": 0, "effects": False},
    "clock": {"mode": "lockstep"},
}


def flat_world(size: float = 60.0, checkpoints: list[tuple[float, float]] | None = None) -> World:
    w = empty_world((size, size), 0.05, M.PAVED)
    w.start_xy, w.start_yaw = (0.0, 0.0), np.pi / 2  # facing north
    w.checkpoints_xy = np.array(checkpoints or [(0.0, 20.0), (10.0, 20.0)], float)
    return w


def exact_sim(world: World | None = None, **overrides) -> Simulator:
    data = {k: dict(v) for k, v in EXACT.items()}
    for k, v in overrides.items():
        if isinstance(v, dict) and isinstance(data.get(k), dict):
            data[k].update(v)
        else:
            data[k] = v
    data.setdefault("name", "test")
    return Simulator(parse_scenario(data), world=world if world is not None else flat_world())


def pixel_materials(world: World, frame) -> np.ndarray:
    """The material id under every ground pixel of a rendered frame; -1 for sky and obstacles."""
    from genie.sim.render import GROUND

    mat = np.full(frame.kind.shape, -1)
    ground = frame.kind == GROUND
    mat[ground] = world.material_at(frame.ground_xy[..., 0][ground], frame.ground_xy[..., 1][ground])
    return mat


def sim_frames(name: str, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` rendered front-camera frames with ground truth, at seeded poses near the scenario's route."""
    import math

    from genie.sim.groundtruth import traversability_mask
    from genie.sim.scenarios import bundled, load_scenario
    from genie.sim.simulator import Simulator

    sim = Simulator(load_scenario(bundled()[name]))
    r, route = sim.renderer("front"), sim.world.route_xy
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        i = int(rng.integers(0, len(route) - 1))
        x, y = route[i] + rng.normal(0, 0.4, 2)
        d = route[i + 1] - route[i]
        yaw = math.atan2(d[1], d[0]) + float(rng.normal(0, 0.35))
        frame = r.render(float(x), float(y), yaw, float(rng.uniform(0, 300)), lamp=sim.env.is_night)
        out.append((frame.rgb, traversability_mask(sim.world, frame) > 0))
    return out
