"""Classical model, IoU maths, dataset format/loader, augmentations and `genie eval perception` / `genie dataset`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from genie.cli import main
from genie.perception import ClassicalTraversability, TraversabilityModel, default_model
from genie.perception.augment import Augment, AugmentConfig, adjust_color, jpeg
from genie.perception.classical import ClassicalConfig
from genie.perception.data import TraversabilityDataset, check_dataset, make_splits, read_split, split_samples
from genie.perception.metrics import intersection_union, iou, mean_iou, pooled_iou
from tests.real_data import corridor_logits, corridor_rgb
from tests.samtp_helpers import road_scene, write_dataset
from tests.sim_helpers import pixel_materials, sim_frames


def test_iou_against_hand_computed_cases():
    a = np.zeros((4, 4), bool)
    b = np.zeros((4, 4), bool)
    assert iou(a, b) == 1.0  # both empty
    a[0, :2] = True
    assert iou(a, b) == 0.0
    b[0, 1:3] = True  # overlap 1, union 3
    assert intersection_union(a, b) == (1, 3) and iou(a, b) == pytest.approx(1 / 3)
    b[:] = a
    assert iou(a, b) == 1.0
    assert pooled_iou([(1, 3), (4, 5)]) == pytest.approx(5 / 8)
    assert mean_iou([1 / 3, 0.8]) == pytest.approx((1 / 3 + 0.8) / 2)
    with pytest.raises(ValueError):
        iou(np.zeros((2, 2)), np.zeros((3, 3)))


def test_classical_finds_the_road_in_a_synthetic_scene():
    rgb, mask = road_scene(240, 320, seed=11)
    m = ClassicalTraversability()
    assert isinstance(m, TraversabilityModel)
    t = m.predict(rgb)
    assert t.shape == (240, 320) and t.dtype == np.float32 and t.min() >= 0 and t.max() <= 1
    assert iou(t > 0.5, mask) > 0.85
    with pytest.raises(ValueError):
        m.predict(rgb.astype(np.float32))


def test_classical_calls_sun_clipped_ground_unknown_not_blocked():
    """Toward a low sun the far path clips to white: no colour is left to judge it by. It used to come out
    as an obstacle, so the map walled the path off; it must be unknown. Clipped ground inside the region
    is still ground."""
    rgb, mask = road_scene(240, 320, seed=11)
    rgb = rgb.copy()
    rows = slice(120, 150)  # road ahead, above the seed
    clipped = np.zeros(mask.shape, bool)
    clipped[rows] = mask[rows]
    assert clipped.sum() > 1000
    rgb[clipped] = 255
    got = ClassicalTraversability().predict(rgb)
    assert np.isnan(got[clipped]).mean() > 0.8
    assert np.isfinite(got[~clipped & ~mask]).mean() > 0.9  # the rest of the scene is judged as before
    before = ClassicalTraversability(ClassicalConfig(glare_l=0)).predict(rgb)
    assert np.mean(np.nan_to_num(before[clipped], nan=1.0) < 0.5) > 0.8  # the old rule: an obstacle
    # a clipped patch with road all round it (the robot's lamp on a pale sidewalk) is road
    lamp, _ = road_scene(240, 320, seed=11)
    lamp = lamp.copy()
    yy, xx = np.mgrid[0:240, 0:320]
    blob = ((yy - 175) / 14.0) ** 2 + ((xx - 150) / 30.0) ** 2 < 1.0
    assert mask[blob].all()
    lamp[blob] = 255
    lit = ClassicalTraversability().predict(lamp)
    assert np.mean(np.nan_to_num(lit[blob], nan=0.0) >= 0.5) > 0.9


def test_classical_calls_the_path_under_a_low_sun_unknown_not_blocked():
    """glare_park at its first junction, facing the low morning sun: the bloom's yellow haze makes the
    path ahead unlike the path under the robot, and it read as a wall (the route then had no way on).
    Near a clipped sun, ground much brighter than the seed is unknown; nothing new reads drivable."""
    import math

    from genie.sim.effects import FrameMotion
    from genie.sim.groundtruth import traversability_mask
    from genie.sim.scenarios import bundled, load_scenario
    from genie.sim.simulator import Simulator

    sim = Simulator(load_scenario(bundled()["06_glare_park"]))
    r = sim.renderer("front")
    yaw = math.radians(4.0)
    frame = r.render(-18.1, -39.5, yaw, 0.0, lamp=False)
    assert r.sun_pixel(yaw) is not None  # the sun is in view
    rgb = sim.cameras["front"].effects.apply(frame.rgb, 1, FrameMotion(0.6, 0.0), r.sun_pixel(yaw))
    gt = traversability_mask(sim.world, frame) > 0

    def false_walls_and_false_ground(config: ClassicalConfig) -> tuple[float, float]:
        p = ClassicalTraversability(config).predict(rgb)
        drivable = np.nan_to_num(p, nan=0.0) >= 0.5
        walls = np.isfinite(p) & (np.nan_to_num(p, nan=1.0) < 0.5) & gt
        return float(walls.sum() / gt.sum()), float((drivable & ~gt).sum() / max(drivable.sum(), 1))

    walls, false_ground = false_walls_and_false_ground(ClassicalConfig())
    walls_before, false_ground_before = false_walls_and_false_ground(ClassicalConfig(sun_radius=0.0))
    assert walls < 0.75 * walls_before  # measured 0.19 vs 0.29
    assert false_ground <= false_ground_before + 0.01


def test_classical_on_the_real_corridor_agrees_with_samtp():
    rgb = corridor_rgb()
    samtp = corridor_logits() > 0
    t = ClassicalTraversability().predict(rgb)
    assert iou(t > 0.5, samtp) > 0.75
    assert not (t[:200] > 0.5).any()  # ceiling and walls far up are not ground


@pytest.mark.parametrize(
    ("scenario", "min_iou"),
    # measured mean IoU over 30 frames (two seeds): campus 0.95, park 0.92-0.94, city 0.73, dusk lamp 0.67-0.69;
    # the model before the fix scored 0.58, 0.60-0.62, 0.58-0.61, 0.23-0.24
    [("01_campus_loop", 0.85), ("02_park_dead_end", 0.8), ("03_city_junctions", 0.6), ("04_dusk_lamp", 0.45)],
)
def test_classical_matches_simulator_ground_truth(scenario, min_iou):
    m = ClassicalTraversability()
    frames = sim_frames(scenario, 6, seed=3)
    ious = [iou(m.predict(rgb) > 0.5, gt) for rgb, gt in frames]
    assert float(np.mean(ious)) > min_iou, ious
    if scenario == "01_campus_loop":  # plain pavement ahead is confidently drivable, not just above threshold
        vals = np.concatenate([m.predict(rgb)[gt] for rgb, gt in frames])
        assert float(np.median(vals)) > 0.8


def test_default_model_is_classical_without_a_checkpoint(monkeypatch, tmp_path):
    monkeypatch.delenv("GENIE_SAMTP_CHECKPOINT", raising=False)
    assert isinstance(default_model(), ClassicalTraversability)
    monkeypatch.setenv("GENIE_SAMTP_CHECKPOINT", str(tmp_path / "missing.pt"))
    with pytest.raises(FileNotFoundError):
        default_model()


def test_dataset_check_split_and_loader(tmp_path):
    root = write_dataset(tmp_path / "ds", n=9)
    r = check_dataset(root)
    assert r["ok"] and r["frames"] == 9 and r["tags"] == {"normal": 3, "difficult": 3, "cross_embodiment": 3}
    s1 = make_splits(root, {"train": 2 / 3, "test": 1 / 3}, seed=1)
    assert sorted(s1["train"] + s1["test"]) == [f"f{i:03d}" for i in range(9)] and len(s1["test"]) == 3
    assert {split_samples(root, "test")[i].tag for i in range(3)} == {"normal", "difficult", "cross_embodiment"}
    with pytest.raises(FileExistsError):
        make_splits(root, seed=1)
    assert make_splits(root, {"train": 2 / 3, "test": 1 / 3}, seed=1, overwrite=True) == s1  # seeded
    assert read_split(root, "train") == sorted(s1["train"])
    ds = TraversabilityDataset(root, "train", image_size=64)
    item = ds[0]
    assert item["image"].shape == (3, 64, 64) and item["mask"].shape == (1, 64, 64)
    assert 0 < float(item["mask"].mean()) < 1
    # broken datasets are reported
    (root / "masks" / "f000.png").unlink()
    (root / "splits" / "test.txt").write_text("nope\n")
    r = check_dataset(root)
    assert not r["ok"]
    assert any("f000" in e and "no masks" in e for e in r["errors"]) and any(
        "unknown id nope" in e for e in r["errors"]
    )


def test_augmentations_are_seeded_and_flip_image_and_mask_together():
    rgb, mask = road_scene(64, 96, seed=2)
    mask[:, :10] = True  # asymmetric so a flip shows
    aug = Augment(AugmentConfig(p_flip=1.0, p_color=1.0, p_blur=1.0, p_jpeg=1.0, p_rain=1.0, p_glare=1.0))
    a1 = aug(rgb, mask, np.random.default_rng(5))
    a2 = aug(rgb, mask, np.random.default_rng(5))
    assert np.array_equal(a1[0], a2[0]) and np.array_equal(a1[1], a2[1])
    assert np.array_equal(a1[1], mask[:, ::-1]) and a1[0].dtype == np.uint8 and a1[0].shape == rgb.shape
    assert not np.array_equal(aug(rgb, mask, np.random.default_rng(6))[0], a1[0])
    dark = adjust_color(rgb, -0.2, 1.0, 1.5)
    assert dark.mean() < rgb.mean() - 20
    assert np.abs(jpeg(rgb, 10).astype(int) - rgb).mean() > 1


def test_genie_dataset_and_eval_perception_commands(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("GENIE_SAMTP_CHECKPOINT", raising=False)
    root = write_dataset(tmp_path / "ds", n=6, size=(96, 128))
    assert main(["dataset", "split", str(root), "--ratios", "train=0.5,test=0.5"]) == 0
    assert main(["dataset", "check", str(root)]) == 0
    out = tmp_path / "eval"
    args = ["eval", "perception", "--data", str(root), "--split", "test", "--out", str(out), "--worst", "2"]
    assert main([*args, "--models", "classical"]) == 0
    rep = json.loads((out / "eval_perception.json").read_text())
    assert rep["models"] == ["classical"] and len(rep["images"]) == 3
    assert rep["summary"]["all"]["classical"]["mean_iou"] > 0.7
    assert set(rep["summary"]) == {"all", "normal", "difficult", "cross_embodiment", "source:sim", "condition:unknown"}
    assert (out / "eval_perception_worst.png").stat().st_size > 1000
    assert (out / "eval_perception.png").stat().st_size > 1000
    (root / "masks" / "f001.png").unlink()
    assert main(["dataset", "check", str(root)]) == 1


def test_classical_crosses_at_a_zebra_crossing_but_not_onto_the_road():
    """From the kerb of a simulated city crossing: the crossing's paint *and* asphalt count as drivable
    (ground truth agrees), the plain road beside it does not; without the zebra cue the crossing is lost."""
    import math

    from genie.sim import materials as M
    from genie.sim.groundtruth import traversability_mask
    from genie.sim.scenarios import bundled, load_scenario
    from genie.sim.simulator import Simulator

    sim = Simulator(load_scenario(bundled()["03_city_junctions"]))
    frame = sim.renderer("front").render(-58.0, -102.1, math.radians(4), 10.0, lamp=False)
    mat = pixel_materials(sim.world, frame)
    crossing = np.isin(mat, (M.CROSSWALK, M.PAINT))
    road = mat == M.ROAD
    assert crossing.sum() > 5000 and road.sum() > 5000  # the frame really shows both
    gt = traversability_mask(sim.world, frame) > 0
    assert gt[crossing].mean() > 0.9
    with_zebra = ClassicalTraversability().predict(frame.rgb) > 0.5
    assert with_zebra[crossing].mean() > 0.7
    assert with_zebra[road].mean() < 0.15
    without = ClassicalTraversability(ClassicalConfig(zebra=False)).predict(frame.rgb) > 0.5
    assert without[crossing].mean() < 0.2


@pytest.mark.parametrize(
    "pose",
    [
        (-57.6, -102.4, 15.0),  # on the crossing, angled: the asphalt between stripes runs out of the image
        (-58.0, -102.4, 0.0),  # at the kerb gap: asphalt between the kerb cut and the first stripe
    ],
)
def test_classical_keeps_the_whole_crossing_under_the_robot(pose):
    """Standing at or on a crossing, the ground just ahead (the bottom third of the frame) is crossing
    paint and asphalt, all drivable: the classical model must say so, or the planner sees a wall at its
    wheels. The road beside the crossing stays out."""
    import math

    from genie.sim import materials as M
    from genie.sim.effects import FrameMotion
    from genie.sim.groundtruth import traversability_mask
    from genie.sim.scenarios import bundled, load_scenario
    from genie.sim.simulator import Simulator

    sim = Simulator(load_scenario(bundled()["03_city_junctions"]))
    x, y, yaw_deg = pose
    r = sim.renderer("front")
    frame = r.render(x, y, math.radians(yaw_deg), 10.0, lamp=False)
    rgb = sim.cameras["front"].effects.apply(frame.rgb, 3, FrameMotion(0.6, 0.0), None)  # noise and blur of a drive
    mat = pixel_materials(sim.world, frame)
    h = mat.shape[0]
    near = np.zeros(mat.shape, bool)
    near[int(h * 0.7) :] = True
    crossing = np.isin(mat, (M.CROSSWALK, M.PAINT, M.SIDEWALK)) & near
    gt = traversability_mask(sim.world, frame) > 0
    assert crossing.sum() > 0.5 * near.sum() and gt[crossing].mean() > 0.95
    pred = ClassicalTraversability().predict(rgb) > 0.5
    assert pred[crossing].mean() > 0.85  # before the kerb-gap bridge and the border rule: 0.66, 0.61
    road = mat == M.ROAD
    if road.sum() > 1000:
        assert pred[road].mean() < 0.15


def test_classical_remembers_the_walkway_to_leave_a_crossing():
    """At the far end of a crossing the seed is paint and asphalt, and the sidewalk ahead looks like
    neither: a model with no memory stops the robot on the crossing. Having driven up the sidewalk onto
    the crossing, the model remembers the walkway and the sidewalk ahead counts; reset() forgets it."""
    import math

    from genie.sim import materials as M
    from genie.sim.scenarios import bundled, load_scenario
    from genie.sim.simulator import Simulator

    sim = Simulator(load_scenario(bundled()["03_city_junctions"]))
    r = sim.renderer("front")
    far = r.render(-51.5, -102.1, math.radians(21), 10.0, lamp=False)  # on the last stripe, facing the kerb
    sidewalk = pixel_materials(sim.world, far) == M.SIDEWALK
    assert sidewalk.sum() > 50_000
    model = ClassicalTraversability()
    assert (model.predict(far.rgb) > 0.5)[sidewalk].mean() < 0.3  # no memory yet
    for x in np.arange(-62.0, -51.9, 0.5):  # up the sidewalk and over the crossing
        model.predict(r.render(float(x), -102.3, 0.0, 10.0, lamp=False).rgb)
    assert (model.predict(far.rgb) > 0.5)[sidewalk].mean() > 0.9
    model.reset()
    assert (model.predict(far.rgb) > 0.5)[sidewalk].mean() < 0.3


@pytest.mark.parametrize("yaw_deg", [0.0, 30.0, -60.0])
def test_classical_on_a_crossing_does_not_take_the_road_beside_it_for_the_way_on(yaw_deg):
    """On a crossing the seed is paint and asphalt, so the road beside the crossing looks like the seed:
    a robot that turned there saw the road as open and its route went along it (city_junctions, stuck
    on the road). While the stripes are under the robot, ground like the seed but neither like the
    remembered walkway nor crossing, and much darker than the walkway, is road: blocked. Before: 0.88
    and 1.0 of the road drivable at 30 and -60 degrees; now 0.07 and 0.08. (Looking along the stripes,
    at 60-90 degrees, they are not seen under the robot and the rule does not apply.)"""
    import math

    from genie.sim import materials as M
    from genie.sim.scenarios import bundled, load_scenario
    from genie.sim.simulator import Simulator

    sim = Simulator(load_scenario(bundled()["03_city_junctions"]))
    r = sim.renderer("front")
    # up the sidewalk and onto the crossing (it runs east)
    approach = [r.render(float(x), -102.3, 0.0, 10.0, lamp=False).rgb for x in np.arange(-62.0, -55.4, 0.5)]
    model = ClassicalTraversability(ClassicalConfig(crossing_road_value=0.4))  # the rule is off by default
    for rgb in approach:
        model.predict(rgb)
    frame = r.render(-55.0, -102.3, math.radians(yaw_deg), 10.0, lamp=False)
    mat = pixel_materials(sim.world, frame)
    road, crossing = mat == M.ROAD, np.isin(mat, (M.CROSSWALK, M.PAINT))
    assert road.sum() > 20_000 and crossing.sum() > 100_000
    drivable = model.predict(frame.rgb) > 0.5
    assert drivable[road].mean() < 0.15
    assert drivable[crossing].mean() > (0.9 if abs(yaw_deg) <= 30.0 else 0.8)  # the crossing stays open
    off = ClassicalTraversability()  # the default, the rule off: the road is open
    for rgb in approach:
        off.predict(rgb)
    if yaw_deg != 0.0:
        assert (off.predict(frame.rgb) > 0.5)[road].mean() > 0.5


def test_classical_night_beam_rim_is_unknown_so_the_path_ahead_stays_open():
    """dusk_lamp's start: a 2 m path lit by the robot's lamp. Where the beam's light falls off, at the
    lamp's edge and beside the robot below the beam, the path read as a wall; the planner's footprint
    caught it in the first half-metre and almost every candidate path was cut there (the robot turned
    on the spot for a minute). The rim is unknown now, so most candidates along the lit path survive."""
    import math

    import cv2

    from genie.geometry.robots import get_profile
    from genie.navigation import NavigatorConfig
    from genie.planning import Planner
    from genie.sim.effects import FrameMotion
    from genie.sim.scenarios import bundled, load_scenario
    from genie.sim.simulator import Simulator

    sim = Simulator(load_scenario(bundled()["04_dusk_lamp"]))
    r = sim.renderer("front")
    (sx, sy), yaw = sim.world.start_xy, sim.world.start_yaw
    frame = r.render(sx + 1.9 * math.cos(yaw), sy + 1.9 * math.sin(yaw), yaw + math.radians(1.0), 0.0, lamp=True)
    rgb = sim.cameras["front"].effects.apply(frame.rgb, 1, FrameMotion(0.6, 0.0), None)
    cfg = NavigatorConfig()
    projector = cfg.bev_projector(get_profile("earth_rover_zero"))

    def survivors(config: ClassicalConfig) -> int:
        p = ClassicalTraversability(config).predict(rgb)
        bev = projector.project(cv2.resize(p, cfg.bev_image_size, interpolation=cv2.INTER_AREA)).values
        plan = Planner().plan(np.clip(bev, 0.0, 1.0), (0.0, 6.0), cfg.bev_grid.resolution_m)
        return len(plan.survivors) if plan.ok else 0

    with_rim, without = survivors(ClassicalConfig()), survivors(ClassicalConfig(night_rim=0.0))
    # measured 589 vs 338 (the planner rejects with the robot's 0.45 m footprint; with a 0.6 m one, 560 vs 58)
    assert with_rim > 200 and with_rim > 1.5 * without


def _night_rain_start(ahead_m: float, speed_mps: float):
    """night_rain_mini's front frame ``ahead_m`` along the start heading, lamp on, with the camera's
    effects (rain, noise) at ``speed_mps``: (frame, rgb, ground-truth drivable mask)."""
    import math

    from genie.sim.effects import FrameMotion
    from genie.sim.groundtruth import traversability_mask
    from genie.sim.scenarios import bundled, load_scenario
    from genie.sim.simulator import Simulator

    sim = Simulator(load_scenario(bundled()["08_night_rain_mini"]))
    (sx, sy), yaw = sim.world.start_xy, sim.world.start_yaw
    x, y = sx + ahead_m * math.cos(yaw), sy + ahead_m * math.sin(yaw)
    frame = sim.renderer("front").render(x, y, yaw, 0.0, lamp=True)
    rgb = sim.cameras["front"].effects.apply(frame.rgb, 1, FrameMotion(speed_mps, 0.0), None)
    return frame, rgb, traversability_mask(sim.world, frame) > 0


def _false_walls(pred: np.ndarray, gt: np.ndarray) -> float:
    """Share of the drivable ground that a prediction calls a seen obstacle (NaN = unknown, not a wall)."""
    return float((np.isfinite(pred) & (np.nan_to_num(pred, nan=1.0) < 0.5) & gt).sum() / gt.sum())


def test_classical_night_frame_leaves_the_dark_unknown_but_not_a_lit_obstacle():
    """At night in the rain, ground beyond the lamp's cone is noise-lifted darkness: it must come out
    unknown (NaN), not as a wall (the robot used to stand at the start with no path). A pole a metre
    ahead, lit by the lamp, must still read as an obstacle."""
    from genie.sim.render import OBSTACLE

    frame, rgb, gt = _night_rain_start(4.0, 0.6)
    pred = ClassicalTraversability().predict(rgb)
    before = _false_walls(ClassicalTraversability(ClassicalConfig(night_l=0)).predict(rgb), gt)
    assert _false_walls(pred, gt) < 0.7 * before  # measured 0.011 vs 0.14 (0.075 before the hot spot was unknown)
    near = (frame.kind == OBSTACLE) & (frame.depth < 5.0)
    base = np.zeros_like(near)
    for c in np.where(near.any(0))[0]:  # the bottom rows of the obstacle in each column: where it meets the ground
        b = np.where(near[:, c])[0].max()
        base[max(0, b - 10) : b + 1, c] = near[max(0, b - 10) : b + 1, c]
    assert base.sum() > 1000
    # measured 0.72: the rest of it is unknown, in the beam's dim rim (0.95 without the night rule); the
    # known part votes blocked in the BEV, so the collision guard still stops at it
    assert np.mean(np.nan_to_num(pred[base], nan=1.0) < 0.5) > 0.65
    assert np.mean(np.nan_to_num(pred[base], nan=0.0) > 0.5) < 0.02  # none of it reads drivable


def test_classical_night_lamp_glint_on_wet_ground_is_unknown_not_a_wall():
    """night_rain_mini's start: the lamp's reflection on the wet path is a white, lamp-tinted blob
    half a metre ahead, inside the lit ground. It read as an obstacle on every frame, so the straight
    path was always cut and the robot turned on the spot until recovery gave up. It is unknown now."""
    _frame, rgb, gt = _night_rain_start(0.5, 0.3)
    with_glint = _false_walls(ClassicalTraversability().predict(rgb), gt)
    without = _false_walls(ClassicalTraversability(ClassicalConfig(night_glint_dl=0.0)).predict(rgb), gt)
    assert without > 0.02 and with_glint < 0.5 * without, (with_glint, without)  # measured 0.006 vs 0.067
    # two metres on, the beam's hot spot is no hole: it reaches into the lit path from its far edge
    _frame, rgb, gt = _night_rain_start(2.0, 0.6)
    with_glint = _false_walls(ClassicalTraversability().predict(rgb), gt)
    without = _false_walls(ClassicalTraversability(ClassicalConfig(night_glint_dl=0.0)).predict(rgb), gt)
    assert with_glint < 0.3 * without, (with_glint, without)  # measured 0.007 vs 0.093 (holes only: 0.093)


def _verge_frame(path_centre: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A grey path on grass seen from a low camera, its centre at ``path_centre`` (share of the width) at
    the bottom row, narrowing toward the horizon: (rgb, path mask)."""
    h, w = 144, 256
    rgb = np.empty((h, w, 3), np.float32)
    rgb[:] = (150, 170, 200)  # sky
    horizon = 50
    rows = np.arange(h)[:, None] - horizon
    cols = np.arange(w)[None, :]
    depth = np.clip(rows / (h - horizon), 0.0, 1.0)
    centre = w / 2 + (path_centre * w - w / 2) * depth
    path = (rows > 0) & (np.abs(cols - centre) < 10 + 70 * depth)
    ground = np.broadcast_to(rows > 0, (h, w))
    rgb[ground] = (74, 116, 50)  # grass
    rgb[path] = (130, 128, 124)  # paving
    rgb += rng.normal(0.0, 4.0, rgb.shape)
    return np.clip(rgb, 0, 255).astype(np.uint8), path


def test_classical_off_the_walkway_prefers_the_remembered_path_over_the_grass_under_the_seed():
    """A wheel on the verge puts the seed on grass: grass is then "the ground" and the path an obstacle,
    and the robot drove on through the park on grass (dusk_lamp: 330 s at once). With the walkway
    remembered, the grass stays drivable but the path is preferred, and the grass is not remembered."""
    rng = np.random.default_rng(3)

    def run(config: ClassicalConfig) -> tuple[float, float, int]:
        model = ClassicalTraversability(config)
        for _ in range(12):  # on the path
            model.predict(_verge_frame(0.5, rng)[0])
        remembered = len(model._walkways)
        rgb, path = _verge_frame(0.08, rng)  # drifted right: the seed is on grass, the path on the left
        pred = model.predict(rgb)
        ground = np.zeros_like(path)
        ground[60:] = True
        grass = ground & ~path
        return float(np.nanmean(pred[path & ground])), float(np.nanmean(pred[grass])), len(model._walkways) - remembered

    on_path, on_grass, added = run(ClassicalConfig())
    assert on_path > 0.8 and 0.5 <= on_grass <= 0.7 and on_path - on_grass > 0.15, (on_path, on_grass)
    assert added == 0  # the grass seed did not join the walkway memory
    # without the memory's verdict the grass is the ground and the path beside it is not
    plain_path, plain_grass, _ = run(ClassicalConfig(off_walkway_d=0.0))
    assert plain_grass > 0.8 and plain_path < 0.5, (plain_path, plain_grass)


def _plain_ground(colour: tuple[int, int, int], rng: np.random.Generator) -> np.ndarray:
    """Sky over one surface that fills the ground: what a low camera sees once the path is out of view."""
    rgb, _path = _verge_frame(0.5, rng)
    ground = np.zeros(rgb.shape[:2], bool)
    ground[51:] = True
    noisy = np.asarray(colour, np.float32) + rng.normal(0.0, 4.0, (int(ground.sum()), 3))
    rgb[ground] = np.clip(noisy, 0, 255).astype(np.uint8)
    return rgb


@pytest.mark.parametrize(
    ("path", "surface", "adopted_after"),
    [
        ((130, 128, 124), (124, 98, 72), 40),  # paving → dirt: a real change of surface, taken after 40 frames
        ((130, 128, 124), (74, 116, 50), None),  # paving → grass: vegetation is never the walkway
        ((168, 163, 152), (62, 62, 66), None),  # sidewalk → road asphalt: far darker, never the walkway
    ],
)
def test_classical_walkway_memory_adopts_a_new_surface_only_after_a_while_and_never_grass_or_road(
    path, surface, adopted_after
):
    """glare_park and mini_city (second world): the robot left the path with the path out of view (sun
    ahead; turned south off a crossing), the seed's grass or road was remembered as the walkway at
    once, and the robot drove on over grass or along the road for 20 minutes. Now a new surface joins
    the memory only after ``off_adopt`` frames on it, and grass and far darker ground never do."""
    rng = np.random.default_rng(5)
    model = ClassicalTraversability()
    for _ in range(12):
        rgb, mask = _verge_frame(0.5, rng)
        rgb[mask] = np.clip(np.asarray(path, np.float32) + rng.normal(0, 4.0, (int(mask.sum()), 3)), 0, 255)
        model.predict(rgb)
    remembered = len(model._walkways)
    added = []
    for _ in range(60):
        model.predict(_plain_ground(surface, rng))
        added.append(len(model._walkways) - remembered)
    if adopted_after is None:
        assert added[-1] == 0, added
    else:
        assert added[adopted_after - 1] == 0 and added[-1] > 0, added
