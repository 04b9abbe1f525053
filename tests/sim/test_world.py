"""Ground-truth masks on hand-built worlds, worlds and scenarios from seeds, determinism, rendering."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from genie.geometry.robots import get_profile
from genie.sim import materials as M
from genie.sim.environment import Environment
from genie.sim.groundtruth import groundtruth_bev, traversability_mask
from genie.sim.render import GROUND, OBSTACLE, Renderer
from genie.sim.scenarios import ScenarioError, bundled, load_scenario, parse_scenario
from genie.sim.world import empty_world, paint_rect
from genie.sim.worldgen import LAYOUTS, generate
from tests.sim_helpers import exact_sim

ZERO = get_profile("earth_rover_zero")
NORTH = math.pi / 2


def render(world, x=0.0, y=0.0, yaw=NORTH):
    r = Renderer(world, ZERO.camera, ZERO.mount, Environment(12.0, "clear"))
    return r.render(x, y, yaw, 0.0)


def ground_north(frame) -> np.ndarray:
    return frame.ground_xy[..., 1]


def test_open_pavement_is_reachable():
    w = empty_world((60, 60))
    f = render(w)
    mask = traversability_mask(w, f)
    ground = f.kind == GROUND
    assert mask[-1, 512] == 255
    assert (mask[ground] == 255).mean() > 0.97  # all visible pavement within the 30 m window
    assert not mask[f.kind != GROUND].any()  # never sky / obstacles


def test_ground_behind_low_wall_is_not_reachable():
    w = empty_world((60, 60))
    w.boxes.add(0.0, 4.0, 60.0, 0.2, 0.0, 0.12, (150, 60, 50), "wall")  # a kerb-height wall across the world
    w.invalidate()
    f = render(w)
    mask = traversability_mask(w, f)
    yn = ground_north(f)
    beyond = (f.kind == GROUND) & (yn > 4.2)
    before = (f.kind == GROUND) & (yn < 3.8)
    assert beyond.sum() > 1000  # the pavement behind it is visible ...
    assert not mask[beyond].any()  # ... but not reachable
    assert (mask[before] == 255).mean() > 0.97
    assert (f.kind == OBSTACLE).any()


def test_grass_strip_cuts_reachability():
    w = empty_world((60, 60))
    paint_rect(w, -30, 5.0, 30, 6.0, M.GRASS)
    f = render(w)
    mask = traversability_mask(w, f)
    yn = ground_north(f)
    assert not mask[(f.kind == GROUND) & (yn > 6.1)].any()
    assert not mask[(f.kind == GROUND) & (yn > 5.05) & (yn < 5.95)].any()  # grass itself
    assert (mask[(f.kind == GROUND) & (yn < 4.9)] == 255).mean() > 0.97


def test_obstacle_splits_the_reachable_region():
    w = empty_world((60, 60))
    paint_rect(w, -30, -30, -2.0, 30, M.GRASS)  # a 4 m wide path ...
    paint_rect(w, 2.0, -30, 30, 30, M.GRASS)
    w.boxes.add(0.0, 5.0, 1.0, 1.2, 0.0, 1.0, (120, 80, 50), "bench")  # ... with a bench in the middle
    w.invalidate()
    f = render(w)
    mask = traversability_mask(w, f)
    gx, gy = f.ground_xy[..., 0], f.ground_xy[..., 1]
    ground = f.kind == GROUND
    left = ground & (gx < -0.8) & (gx > -1.9) & (gy > 4.5) & (gy < 6)
    right = ground & (gx > 0.8) & (gx < 1.9) & (gy > 4.5) & (gy < 6)
    assert (mask[left] == 255).mean() > 0.95 and (mask[right] == 255).mean() > 0.95  # both sides reachable
    assert not mask[f.kind == OBSTACLE].any()  # the bench is not
    assert not mask[ground & ((gx < -2.05) | (gx > 2.05))].any()  # nor the grass
    # with a wall across the whole path the far part is cut off
    w.boxes.add(0.0, 8.0, 6.0, 0.2, 0.0, 0.12, (150, 60, 50), "wall")
    w.invalidate()
    f2 = render(w)
    m2 = traversability_mask(w, f2)
    assert not m2[(f2.kind == GROUND) & (f2.ground_xy[..., 1] > 8.2)].any()


def test_groundtruth_bev_convention():
    w = empty_world((60, 60))
    paint_rect(w, 1.0, -30, 30, 30, M.GRASS)  # grass to the right of x = 1 m (robot faces north)
    bev = groundtruth_bev(w, 0.0, 0.0, NORTH)
    assert bev.shape == (240, 240)
    assert bev[-1, 120] == 1.0 and bev[-1, 120 + 60] == 0.0 and bev[0, 60] == 1.0
    bev_cam = groundtruth_bev(w, 0.0, 0.0, NORTH, camera=ZERO.camera, mount=ZERO.mount)
    assert np.isnan(bev_cam[-1, 0]) and bev_cam[0, 120] == 1.0  # corner beside the robot is outside the FOV


@pytest.mark.parametrize("layout", LAYOUTS)
def test_worlds_are_deterministic_per_seed(layout):
    a = generate(layout, 5, size_m=120)
    b = generate(layout, 5, size_m=120)
    c = generate(layout, 6, size_m=120)
    assert np.array_equal(a.material, b.material) and np.array_equal(a.boxes.data, b.boxes.data)
    assert np.array_equal(a.checkpoints_xy, b.checkpoints_xy)
    assert not (np.array_equal(a.material, c.material) and np.array_equal(a.cylinders.data, c.cylinders.data))
    # the route runs over drivable ground and starts clear of obstacles
    mats = a.material_at(a.route_xy[:, 0], a.route_xy[:, 1])
    assert M.DRIVABLE[mats].mean() > 0.9
    assert not a.collides(*a.start_xy, a.start_yaw, 0.56, 0.375, 0.0)


def test_park_has_dead_end_and_city_has_many_junctions():
    park = generate("park", 2, size_m=200)
    deg = np.array(park.graph.degree())
    assert (deg == 1).sum() >= 2 and (deg >= 3).sum() >= 2
    city = generate("city", 2, size_m=200)
    assert (np.array(city.graph.degree()) >= 3).sum() >= 8


def test_simulation_repeats_exactly_in_lockstep():
    def run() -> tuple:
        sim = exact_sim(world=generate("campus", 3, size_m=100), link={"loss": 0.1, "effects": True, "frame_drop": 0.2})
        sim.start_mission()
        out = []
        for k in range(20):
            sim.control({"command": {"linear": 0.7, "angular": 0.3 * math.sin(k)}})
            sim.step(0.25)
            out.append(sim.data()["latitude"])
        st = sim.true_state()
        frame = sim.v2_frame("front")
        return out, st["east_m"], st["north_m"], frame["front_frame"]

    assert run() == run()


def test_bundled_scenarios_validate_and_rise_in_difficulty():
    files = bundled()
    assert len(files) >= 6
    scs = [load_scenario(p) for p in files.values()]
    points = [s.points for s in scs]
    assert points == sorted(points) and points[0] == 1 and points[-1] == 10
    assert {s.world.layout for s in scs} == set(LAYOUTS)
    assert any(s.robot.profile == "earth_rover_mini" for s in scs)
    assert any(s.environment.weather == "rain" for s in scs)


def test_bundled_scenarios_start_on_drivable_ground():
    # 02_park_dead_end used to put a random puddle on its start node: the robot began on undrivable
    # ground (ground truth marks nothing reachable) and every strategy was stuck within a minute
    from genie.sim.simulator import build_world

    for name, path in bundled().items():
        world = build_world(load_scenario(path))
        sx, sy = world.start_xy
        yy, xx = np.mgrid[-0.6:0.61:0.1, -0.6:0.61:0.1]  # the robot's footprint and a little more
        near = np.hypot(xx, yy) <= 0.6
        mats = world.material_at(sx + xx[near], sy + yy[near])
        assert M.DRIVABLE[mats].all(), (name, sorted({M.MATERIALS[m].name for m in mats[~M.DRIVABLE[mats]]}))


def test_scenario_errors_name_the_field(tmp_path):
    with pytest.raises(ScenarioError, match=r"world\.colour: unknown field"):
        parse_scenario({"world": {"colour": "red"}})
    with pytest.raises(ScenarioError, match=r"world\.seed"):
        parse_scenario({"world": {"seed": "abc"}})
    with pytest.raises(ScenarioError, match=r"robot\.profile.*known"):
        parse_scenario({"robot": {"profile": "tank"}})
    with pytest.raises(ScenarioError, match="time_of_day"):
        parse_scenario({"environment": {"time_of_day": "25:99"}})
    with pytest.raises(ScenarioError, match=r"link\.fps"):
        parse_scenario({"link": {"fps": 0}})
    bad = tmp_path / "bad.yaml"
    bad.write_text("world: [1, 2\n")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "missing.yaml")


def test_night_is_dark_and_lamp_lights_the_ground():
    w = empty_world((60, 60))
    night = Renderer(w, ZERO.camera, ZERO.mount, Environment(23.0, "clear"))
    day = Renderer(w, ZERO.camera, ZERO.mount, Environment(12.0, "clear"))
    dark = night.render(0, 0, NORTH, 0.0, lamp=False).rgb
    lit = night.render(0, 0, NORTH, 0.0, lamp=True).rgb
    bright = day.render(0, 0, NORTH, 0.0).rgb
    assert dark.mean() < 0.35 * bright.mean()
    assert lit[400:, 400:624].mean() > 2 * dark[400:, 400:624].mean()


def test_fisheye_renders_through_camera_model():
    w = empty_world((60, 60))
    w.cylinders.add(0.0, 6.0, 0.2, 2.0, (200, 30, 30), "pole")  # straight ahead
    f = render(w)
    cols = np.flatnonzero((f.kind == OBSTACLE).any(axis=0))
    uv, ok = ZERO.camera.project(ZERO.mount.robot_to_camera(np.array([[6.0, 0.0, 1.0]])))
    assert ok[0] and cols.min() <= uv[0, 0] <= cols.max()
    assert f.rgb.shape == (576, 1024, 3) and f.rgb.dtype == np.uint8


@pytest.mark.slow
def test_dataset_export_passes_the_samtp_checker(tmp_path):
    from genie.perception.data import check_dataset
    from genie.sim.dataset import export

    scs = [
        parse_scenario({"name": "day", "world": {"size_m": 80, "trees": 5}}),
        parse_scenario({"name": "mini", "robot": {"profile": "earth_rover_mini"}, "world": {"size_m": 80, "trees": 5}}),
    ]
    counts = export(scs, tmp_path / "ds", frames_per_scenario=2)
    assert counts["cross_embodiment"] == 2 and counts["normal"] == 2
    r = check_dataset(tmp_path / "ds")
    assert r["ok"], r["errors"]
    assert r["tags"] == {"normal": 2, "cross_embodiment": 2}
    mask = cv2.imread(str(tmp_path / "ds" / "masks" / "day_00000.png"), cv2.IMREAD_UNCHANGED)
    assert mask.dtype == np.uint8 and set(np.unique(mask)) <= {0, 255}
