"""A scenario's world: the generated layout, with the scenario's own checkpoints and start pose on top.

Kept apart from :mod:`genie.sim.worldgen` so that the generator knows nothing of scenario files, and
from the simulator so that the evaluation can read a scenario's checkpoints without building a rover.
"""

from __future__ import annotations

import math

import numpy as np

from genie.sim import materials as M
from genie.sim.scenarios import Scenario
from genie.sim.world import World
from genie.sim.worldgen import generate


def build_world(sc: Scenario) -> World:
    w = sc.world
    world = generate(
        w.layout,
        w.seed,
        size_m=w.size_m,
        resolution_m=w.resolution_m,
        origin=(w.origin.lat, w.origin.lon),
        pedestrians=w.pedestrians,
        clutter=w.clutter,
        trees=w.trees,
        puddles=w.puddles,
        n_checkpoints=sc.mission.checkpoints if sc.mission else None,
        name=sc.name,
        layout_params={
            "dead_ends": w.dead_ends,
            "closed_streets": w.closed_streets,
            "surface": M.material_id(w.path_surface),
        },
    )
    if w.surface_colours:
        rgb = M.MEAN_RGB.copy()
        for name, colour in w.surface_colours.items():
            rgb[M.material_id(name)] = colour
        world.ground_rgb = rgb
    if sc.mission and sc.mission.checkpoint_list:
        pts = [world.frame.to_enu(p.lat, p.lon) for p in sc.mission.checkpoint_list]
        world.checkpoints_xy = np.array(pts, dtype=np.float64)
    if sc.robot.start is not None:
        world.start_xy = (sc.robot.start.east_m, sc.robot.start.north_m)
        world.start_yaw = math.radians(90.0 - sc.robot.start.heading_deg)
    return world
