"""The ground model (the default perception): features, the shipped classifier, reachability, horizon,
and the training pipeline end to end on frames the test makes."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from genie.cli import main
from genie.geometry.bev import BevProjector
from genie.geometry.grid import GridSpec
from genie.geometry.mount import CameraMount
from genie.geometry.pinhole import PinholeCamera
from genie.navigation.config import GuardConfig
from genie.navigation.guard import CollisionGuard
from genie.perception.data import split_samples
from genie.perception.ground import GroundModel, PixelClassifier
from genie.perception.ground.features import NAMES, frame_features
from genie.perception.ground.fit import FitConfig, fit_classifier, pixel_set, randomise_appearance
from genie.perception.ground.model import ZEBRA
from genie.perception.metrics import iou
from genie.perception.prior import TrapezoidPrior
from genie.sim.scenarios import bundled, load_scenario
from genie.sim.simulator import Simulator
from tests.samtp_helpers import road_scene, write_dataset
from tests.sim_helpers import sim_frames

BEV_SIZE = (256, 144)  #: the navigator's BEV image size


def test_features_are_finite_and_named():
    rgb, _ = road_scene(120, 160, seed=1)
    f = frame_features(rgb)
    assert f.shape == (72, 96, len(NAMES)) and np.isfinite(f).all()
    # the seed patch looks like itself: its distance features are small, the sky's large
    d = f[..., NAMES.index("da_seed_coarse")] + f[..., NAMES.index("db_seed_coarse")]
    assert d[-3:, 40:56].mean() < 0.3 < d[:5].mean()


def test_shipped_model_finds_a_road_better_than_the_prior():
    scenes = [road_scene(144, 192, seed=s) for s in range(6)]
    model, prior = GroundModel(), TrapezoidPrior()
    ours = np.mean([iou(model.predict(rgb) > 0.5, gt) for rgb, gt in scenes])
    base = np.mean([iou(prior.predict(rgb) > 0.5, gt) for rgb, gt in scenes])
    assert ours > 0.75 and ours > base + 0.05


def test_ground_cut_off_from_the_robot_scores_low():
    rgb, gt = road_scene(144, 192, seed=3)
    patch = rgb.copy()
    patch[20:40, 10:50] = rgb[-20:, 76:116]  # a piece of the road in the sky: road-like, unreachable
    out = GroundModel().predict(patch)
    assert out[25:35, 15:45].mean() < 0.35 and out[gt].mean() > 0.6


def test_nothing_above_the_horizon_is_ground():
    rgb, _ = road_scene(144, 192, seed=4)
    rgb[:] = rgb[-1:, :, :]  # the whole frame looks like the road under the robot
    w, h = 192, 144
    f = (w / 2) / math.tan(math.radians(45))
    cam = PinholeCamera(w, h, f, f, w / 2, h / 2)
    mount = CameraMount(height_m=0.4, pitch_rad=math.radians(0.0))
    # the horizon alone (the wall cue would take a frame that is all road, sky included, for a wall)
    out = GroundModel(camera=cam, mount=mount, wall_cue=None).predict(rgb)
    assert out[: h // 2 - 3].max() < 0.05 and out[-10:].mean() > 0.6
    with pytest.raises(ValueError, match="both camera and mount"):
        GroundModel(camera=cam)


def test_weights_round_trip_and_refuse_other_features(tmp_path):
    clf = GroundModel().classifier
    x = np.random.default_rng(0).normal(size=(50, len(NAMES))).astype(np.float32)
    back = PixelClassifier.load(clf.save(tmp_path / "w.npz"))
    assert np.allclose(back.logits(x), clf.logits(x))
    other = PixelClassifier(clf.mean, clf.scale, clf.weights, clf.biases, ("row", "col"), {})
    with pytest.raises(ValueError, match="retrain"):
        GroundModel(other)


def test_appearance_randomisation_is_seeded_and_changes_colour():
    rgb, _ = road_scene(64, 96, seed=0)
    a = randomise_appearance(rgb, np.random.default_rng(1))
    assert np.array_equal(a, randomise_appearance(rgb, np.random.default_rng(1)))
    assert a.shape == rgb.shape and np.abs(a.astype(int) - rgb).mean() > 3


def test_fitted_classifier_learns_the_labels(tmp_path):
    root = write_dataset(tmp_path / "ds", n=8, size=(96, 128))
    samples = split_samples(root, "all")
    cfg = FitConfig(pixels_per_frame=400, max_iter=40, sim_copies=1)
    x, y, w, groups = pixel_set(samples[:6], samples[6:], cfg)
    assert len(x) == len(y) == len(w) and 0.3 < y.mean() < 0.7 and set(groups) == {"sim"}
    clf = fit_classifier(x, y, w, cfg)
    rgb, gt = road_scene(96, 128, seed=40)
    assert iou(GroundModel(clf).predict(rgb) > 0.5, gt) > 0.8


def test_train_ground_command(tmp_path):
    real = write_dataset(tmp_path / "real", n=6, size=(72, 96))
    meta = [json.loads(line) for line in (real / "metadata.jsonl").read_text().splitlines()]
    with open(real / "metadata.jsonl", "w") as f:
        for i, m in enumerate(meta):
            f.write(json.dumps(m | {"source": "a" if i < 3 else "b"}) + "\n")
    (real / "splits").mkdir()
    (real / "splits" / "dev.txt").write_text("".join(m["id"] + "\n" for m in meta))
    out = tmp_path / "w.npz"
    args = ["train-ground", "--data", str(real), "--out", str(out), "--pixels-per-frame", "300", "--cross-validate"]
    assert main(args) == 0
    report = json.loads(out.with_suffix(".json").read_text())
    assert {"source:a", "source:b"} <= set(report["leave_one_source_out"]["summary"])
    assert (out.with_suffix(".md")).read_text().count("source:") == 2
    assert PixelClassifier.load(out).info["frames"] == {"real": 6, "sim": 0}
    with pytest.raises(SystemExit, match="test split"):
        main(["train-ground", "--data", str(real), "--split", "test", "--out", str(out)])


def test_bench_ground_times_the_models_side_by_side(tmp_path):
    assert main(["bench", "ground", "--repeats", "1", "--out", str(tmp_path)]) == 0
    r = json.loads((tmp_path / "bench_ground.json").read_text())
    assert set(r["cases"]) == {"512x288", "1024x576"}
    for c in r["cases"].values():
        assert c["ground"]["n"] == r["frames"] and c["ground"]["median_ms"] > c["trapezoid"]["median_ms"]
    assert (tmp_path / "bench_ground.png").stat().st_size > 1000


def test_distill_a_seeded_random_teacher_into_the_ground_model(tmp_path, monkeypatch):
    """The pipeline end to end: a random SAM-TP labels frames, the labels are a dataset, the student
    learns them, and the command installs nothing unless asked; GENIE_GROUND_WEIGHTS selects the result."""
    from PIL import Image

    from genie.perception.checkpoint import save_checkpoint
    from genie.perception.data import check_dataset
    from genie.perception.samtp import SamTP
    from tests.samtp_helpers import randomize_

    frames = tmp_path / "frames"
    frames.mkdir()
    for s in range(2):
        Image.fromarray(road_scene(96, 128, seed=s)[0]).save(frames / f"f{s}.png")
    import torch

    torch.manual_seed(1)  # SamTP()'s own initialisation draws too; this draw labels ~60 % of the frames ground
    ckpt = save_checkpoint(randomize_(SamTP(), seed=11).eval(), tmp_path / "random.pt")
    before = GroundModel().classifier.logits(np.zeros((1, len(NAMES)), np.float32))
    out = tmp_path / "out"
    rc = main(["distill", str(frames), "--checkpoint", str(ckpt), "--out", str(out), "--pixels-per-frame", "300"])
    assert rc == 0
    assert check_dataset(out / "labels")["ok"] and check_dataset(out / "labels")["frames"] == 2
    student = PixelClassifier.load(out / "weights.npz")
    assert student.info["distilled_from"] == "random.pt"
    assert np.allclose(GroundModel().classifier.logits(np.zeros((1, len(NAMES)), np.float32)), before)
    monkeypatch.setenv("GENIE_GROUND_WEIGHTS", str(out / "weights.npz"))
    assert GroundModel().classifier.info["distilled_from"] == "random.pt"
    monkeypatch.setenv("GENIE_GROUND_WEIGHTS", str(tmp_path / "missing.npz"))
    with pytest.raises(FileNotFoundError, match="GENIE_GROUND_WEIGHTS"):
        GroundModel()
    with pytest.raises(SystemExit, match="teacher"):
        monkeypatch.delenv("GENIE_SAMTP_CHECKPOINT", raising=False)
        main(["distill", str(frames), "--out", str(out)])


def test_clipped_and_dark_pixels_off_the_path_are_unknown_not_walls():
    rgb, gt = road_scene(144, 192, seed=1)
    rgb[:30, :60] = 255  # a clipped sun in the sky
    rgb[60:80, 150:190] = 3  # a black shadow off the path
    out = GroundModel().predict(rgb)
    assert np.isnan(out[:30, :60]).all() and np.isnan(out[65:75, 160:185]).all()
    assert not np.isnan(out[gt]).any()  # the reachable path is judged, never unknown
    plain = GroundModel(unknown_unexposed=False).predict(rgb)
    assert not np.isnan(plain).any()


def _bev_parts(name: str) -> tuple[Simulator, BevProjector]:
    sim = Simulator(load_scenario(bundled()[name]))
    cam = sim.profile.camera.scaled(*BEV_SIZE)
    return sim, BevProjector(cam, sim.profile.mount, GridSpec(120, 120, 8.0 / 120))


def _bev(proj: BevProjector, trav: np.ndarray) -> np.ndarray:
    small = cv2.resize(np.nan_to_num(trav, nan=0.5), BEV_SIZE, interpolation=cv2.INTER_AREA)
    return proj.project(small).values


def test_a_facade_the_classifier_takes_for_pavement_blocks_the_robot_in_front_of_it():
    """mini_city: the Mini's nose 0.3 m from a grey facade. The classifier calls the wall ground and its
    ground goes on above the horizon; the horizon cut alone hides that, the BEV in front of the robot
    reads open and the navigator drove into the wall again and again."""
    sim, proj = _bev_parts("07_mini_city")
    prof = sim.profile
    x = -66.9 - prof.footprint_length_m / 2 - 0.3  # the building's west face stands at x = -66.9
    rgb = sim.renderer("front").render(x, -95.0, 0.0, 10.0, lamp=False).rgb
    guard = CollisionGuard(GridSpec(120, 120, 8.0 / 120), prof, GuardConfig())

    def guard_trips(model: GroundModel) -> bool:
        return guard.blocked(np.clip(_bev(proj, model.predict(rgb)), 0.0, 1.0))

    assert not guard_trips(GroundModel(camera=prof.camera, mount=prof.mount, wall_cue=None))  # the failure
    assert guard_trips(GroundModel(camera=prof.camera, mount=prof.mount))


@pytest.mark.parametrize("name", ["03_city_junctions", "06_glare_park", "07_mini_city"])
def test_the_wall_cue_leaves_open_ground_open(name):
    sim, proj = _bev_parts(name)
    prof = sim.profile
    with_cue = GroundModel(camera=prof.camera, mount=prof.mount)
    without = GroundModel(camera=prof.camera, mount=prof.mount, wall_cue=None)
    lost = ground = 0
    for rgb, gt in sim_frames(name, 4, seed=5):
        truth = _bev(proj, gt.astype(np.float32)) >= 0.5
        was_open = (_bev(proj, without.predict(rgb)) >= 0.5) & truth
        lost += int((was_open & (_bev(proj, with_cue.predict(rgb)) < 0.5)).sum())
        ground += int(truth.sum())
    assert lost <= 0.01 * ground


def test_a_zebra_crossing_is_the_way_across():
    """mini_city: the Mini on the kerb end of a crossing, facing along it. Its dark stripes look nothing
    like the pavement under the robot, and without the stripe test the model reads half the crossing
    blocked (the robot then never crosses the road where it is meant to). The test is opt-in
    (``crossings=ZEBRA``): on the real corridor frames it fires on tiled floors."""
    from genie.sim import materials as M
    from genie.sim.groundtruth import traversability_mask
    from tests.sim_helpers import pixel_materials

    sim = Simulator(load_scenario(bundled()["07_mini_city"]))
    prof = sim.profile
    frame = sim.renderer("front").render(-58.7, -62.0, math.pi / 2, 10.0, lamp=False)
    crossing = (traversability_mask(sim.world, frame) > 0) & np.isin(
        pixel_materials(sim.world, frame), [M.CROSSWALK, M.PAINT]
    )

    def blocked_share(model: GroundModel) -> float:
        return float((np.nan_to_num(model.predict(frame.rgb), nan=0.5)[crossing] < 0.5).mean())

    assert crossing.sum() > 100_000
    assert blocked_share(GroundModel(camera=prof.camera, mount=prof.mount, crossings=None)) > 0.4  # the failure
    assert blocked_share(GroundModel(camera=prof.camera, mount=prof.mount, crossings=ZEBRA)) < 0.15
