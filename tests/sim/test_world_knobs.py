"""The world and robot knobs the families draw: defaults keep the old worlds, each knob changes something."""

from __future__ import annotations

import math

import numpy as np

from genie.geometry.robots import get_profile
from genie.sim import materials as M
from genie.sim.cameras import built_front_camera
from genie.sim.drive_command import DriveCommand
from genie.sim.faults import FaultSchedule
from genie.sim.link import Counters, SimulatedLink
from genie.sim.scenarios import RobotConfig, parse_scenario
from genie.sim.worldgen import generate


def _small(layout: str, **params):
    return generate(layout, 5, size_m=200 if layout == "city" else 120, resolution_m=0.2, layout_params=params or None)


def test_default_knobs_build_the_same_world_as_none():
    for layout, params in [("campus", {"dead_ends": 1, "surface": M.PAVED}), ("city", {"closed_streets": 0.5})]:
        a, b = _small(layout), _small(layout, **params)
        assert np.array_equal(a.material, b.material) and np.array_equal(a.boxes.data, b.boxes.data)


def test_campus_dead_ends_and_surface_change_the_graph():
    edges = {k: len(_small("campus", dead_ends=k).graph.edges) for k in (0, 1, 3)}
    assert edges[0] + 1 == edges[1] and edges[1] + 2 == edges[3]
    gravel = _small("campus", surface=M.GRAVEL)
    assert (gravel.material == M.GRAVEL).sum() > (_small("campus").material == M.GRAVEL).sum()


def test_city_closed_streets_add_buildings_across_roads_and_keep_the_city_connected():
    few, many = _small("city", closed_streets=0.0), _small("city", closed_streets=1.0)
    assert len(many.boxes) > len(few.boxes)
    for seed in range(12):  # every street closed somewhere: the route still exists
        generate("city", seed, size_m=200, resolution_m=0.25, layout_params={"closed_streets": 1.0})


def test_surface_colours_are_validated_and_reach_the_world():
    sc = parse_scenario({"world": {"layout": "park", "size_m": 60, "surface_colours": {"paved": [10, 20, 30]}}})
    assert sc.world.surface_colours == {"paved": (10, 20, 30)}
    try:
        parse_scenario({"world": {"surface_colours": {"lava": [1, 2, 3]}}})
    except ValueError as exc:
        assert "lava" in str(exc)
    else:
        raise AssertionError("an unknown material was accepted")


def test_camera_offsets_move_the_rendered_mount_and_lens_only():
    p = get_profile("earth_rover_zero")
    cam, mount = built_front_camera(p, RobotConfig())
    assert cam is p.camera and mount is p.mount
    cam, mount = built_front_camera(
        p, RobotConfig(camera_height_offset_m=0.02, camera_pitch_offset_deg=-2, lens_focal_scale=1.03)
    )
    assert math.isclose(mount.height_m, p.mount.height_m + 0.02)
    assert math.isclose(mount.pitch_rad, p.mount.pitch_rad - math.radians(2))
    assert math.isclose(cam.fx, p.camera.fx * 1.03) and cam.width == p.camera.width


def test_link_records_the_longest_gap_after_a_moving_command():
    sc = parse_scenario({})
    link = SimulatedLink(sc, np.random.default_rng(0), FaultSchedule(), counters := Counters())
    link.received(DriveCommand(0.5, 0.0), 1.0)
    link.received(DriveCommand(0.5, 0.0), 1.3)
    link.received(DriveCommand(0.0, 0.0), 2.0)  # 0.7 s on a moving command
    link.received(DriveCommand(0.5, 0.0), 9.0)  # stopped meanwhile: not a gap
    assert counters.longest_moving_gap_s == 0.7
