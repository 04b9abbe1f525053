"""Camera models: round trips, agreement with OpenCV, validity limits, files and their errors."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from genie.geometry.camera import (
    CalibrationError,
    CameraModel,
    FisheyeCamera,
    PinholeCamera,
    RayTableCamera,
    load_camera,
)
from genie.geometry.mount import CameraMount

RNG = np.random.default_rng(1234)


def pinhole() -> PinholeCamera:
    return PinholeCamera(640, 480, 500.0, 505.0, 321.3, 238.7, (-0.28, 0.09, 0.0012, -0.0008, -0.01))


def fisheye_wide() -> FisheyeCamera:
    """~216° diagonal (corners 108° off-axis), KB increasing up to 180°."""
    return FisheyeCamera(800, 600, 250.0, 251.0, 401.2, 298.4, (0.03, -0.006, 0.0008, -0.00005))


def ray_table_from(cam: CameraModel) -> RayTableCamera:
    return RayTableCamera(np.array(cam.rays()))


def random_pixels(cam: CameraModel, n: int = 4000) -> np.ndarray:
    w, h = cam.image_size
    return np.stack([RNG.uniform(-0.5, w - 0.5, n), RNG.uniform(-0.5, h - 0.5, n)], axis=-1)


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between unit vectors, precise near 0 (arccos of a dot product is not)."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))


# --------------------------------------------------------------------------------------------------
# round trips and basic geometry


@pytest.mark.parametrize("make", [pinhole, fisheye_wide], ids=["pinhole", "fisheye"])
def test_round_trip_exact(make):
    cam = make()
    px = random_pixels(cam)
    rays = cam.unproject(px)
    assert np.isfinite(rays).all()
    back, valid = cam.project(rays * RNG.uniform(0.5, 20.0, (len(px), 1)))
    assert valid.all()
    assert np.abs(back - px).max() < 1e-6


def test_fisheye_round_trip_covers_wide_angles():
    cam = fisheye_wide()
    px = random_pixels(cam, 20000)
    theta = np.degrees(np.arccos(cam.unproject(px)[:, 2]))
    assert (theta > 60).sum() > 1000 and theta.max() > 95  # really exercises > 60° and > 90°
    wide = px[theta > 60]
    back, valid = cam.project(cam.unproject(wide))
    assert valid.all()
    assert np.abs(back - wide).max() < 1e-6


def test_ray_table_round_trip_and_matches_its_source():
    src = FisheyeCamera(160, 120, 70.0, 70.5, 80.3, 59.6, (0.02, -0.01, 0.002, 0.0))
    table = ray_table_from(src)
    px = random_pixels(table, 3000)
    back, valid = table.project(table.unproject(px))
    assert valid.all()
    assert np.abs(back - px).max() < 0.5
    assert np.abs(back - px).max() < 1e-3  # the inverse of the bilinear table is exact in practice
    # a smooth table reproduces the analytic model it was sampled from
    pts = src.unproject(px) * 3.0
    ref, _ = src.project(pts)
    got, ok = table.project(pts)
    assert ok.all()
    assert np.abs(got - ref).max() < 0.5


@pytest.mark.parametrize(
    "make",
    [pinhole, fisheye_wide, lambda: ray_table_from(fisheye_wide())],
    ids=["pinhole", "fisheye", "table"],
)
def test_rays_unit_cached_readonly_and_centre_forward(make):
    cam = make()
    rays = cam.rays()
    assert rays.shape == (cam.height, cam.width, 3) and rays.dtype == np.float64
    assert np.allclose(np.linalg.norm(rays, axis=-1), 1.0, atol=1e-12)
    assert cam.rays() is rays
    with pytest.raises(ValueError):
        rays[0, 0, 0] = 1.0
    centre = rays[cam.height // 2, cam.width // 2]
    assert centre[2] > 0.999


@pytest.mark.parametrize("make", [pinhole, fisheye_wide], ids=["pinhole", "fisheye"])
def test_principal_point_is_optical_axis(make):
    cam = make()
    ray = cam.unproject(np.array([cam.cx, cam.cy]))
    assert np.allclose(ray, [0.0, 0.0, 1.0], atol=1e-12)
    px, valid = cam.project(np.array([0.0, 0.0, 5.0]))
    assert valid and np.allclose(px, [cam.cx, cam.cy], atol=1e-12)


def test_axes_follow_the_image():
    cam = PinholeCamera(100, 80, 50.0, 50.0, 49.5, 39.5)
    (right, below), _ = cam.project(np.array([[1.0, 0.0, 5.0], [0.0, 1.0, 5.0]]))
    assert right[0] > 49.5 and np.isclose(right[1], 39.5)  # +x is image right
    assert below[1] > 39.5 and np.isclose(below[0], 49.5)  # +y is image down


def test_rays_fast_for_stream_size():
    best = math.inf
    for _ in range(2):
        cam = FisheyeCamera(1024, 576, 505.5, 505.5, 511.5, 287.5, (-0.079, 0.011, 0.0, 0.0))
        t0 = time.perf_counter()
        cam.rays()
        best = min(best, time.perf_counter() - t0)
    assert best < 1.0


# --------------------------------------------------------------------------------------------------
# agreement with OpenCV


def test_fisheye_project_matches_opencv():
    cam = fisheye_wide()
    pts = np.stack([RNG.uniform(-3, 3, 5000), RNG.uniform(-3, 3, 5000), RNG.uniform(0.05, 4, 5000)], axis=-1)
    ours, _ = cam.project(pts)
    ref, _ = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cam.K, np.array(cam.k))
    assert np.abs(ours - ref.reshape(-1, 2)).max() < 1e-6


def test_fisheye_unproject_matches_opencv():
    cam = fisheye_wide()
    px = random_pixels(cam, 5000)
    ours = cam.unproject(px)
    keep = ours[:, 2] > math.cos(math.radians(80))  # cv2 returns z = 1 normalized points: < 90° only
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-14)
    und = cv2.fisheye.undistortPoints(px[keep].reshape(-1, 1, 2), cam.K, np.array(cam.k), criteria=crit)
    ref = np.concatenate([und.reshape(-1, 2), np.ones((keep.sum(), 1))], axis=1)
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    assert keep.sum() > 1000
    assert angle_deg(ours[keep], ref).max() < 1e-5


def test_pinhole_matches_opencv_with_distortion():
    cam = pinhole()
    rays = cam.unproject(random_pixels(cam))
    pts = rays * 4.0
    ours, valid = cam.project(pts)
    ref, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), cam.K, np.array(cam.dist))
    assert valid.all()
    assert np.abs(ours - ref.reshape(-1, 2)).max() < 1e-9
    # and unproject agrees with OpenCV's own (iterated) undistortion
    px = random_pixels(cam, 2000)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-15)
    und = cv2.undistortPointsIter(px.reshape(-1, 1, 2), cam.K, np.array(cam.dist), None, None, crit)
    ref_rays = np.concatenate([und.reshape(-1, 2), np.ones((len(px), 1))], axis=1)
    ref_rays /= np.linalg.norm(ref_rays, axis=1, keepdims=True)
    assert angle_deg(cam.unproject(px), ref_rays).max() < 1e-4


# --------------------------------------------------------------------------------------------------
# validity


def test_pinhole_behind_and_outside_are_invalid():
    cam = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5)
    _, valid = cam.project(np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 0.0], [10.0, 0.0, 1.0], [0.1, 0.1, 1.0]]))
    assert valid.tolist() == [False, False, False, True]
    _, valid = cam.project(np.array([[-320.0, 0.0, 500.0], [319.9, 0.0, 500.0], [320.0, 0.0, 500.0]]))
    assert valid.tolist() == [True, True, False]  # u = -0.5 is inside, u = W - 0.5 is not


def test_pinhole_folding_distortion_does_not_create_ghost_points():
    cam = PinholeCamera(640, 480, 300.0, 300.0, 319.5, 239.5, (-0.5, 0.0, 0.0, 0.0, 0.0))
    # r = 1.2 is past the fold (r_max = sqrt(2/3)); the polynomial maps it back to r_d = 0.34 — inside
    px, valid = cam.project(np.array([1.2, 0.0, 1.0]))
    assert 0 <= px[0] < 640 and not valid
    assert cam.project(np.array([0.5, 0.0, 1.0]))[1]


def test_fisheye_beyond_monotonic_limit_is_invalid():
    cam = FisheyeCamera(640, 480, 200.0, 200.0, 319.5, 239.5, (-0.2, 0.0, 0.0, 0.0))
    assert math.isclose(cam.max_theta_rad, math.sqrt(1 / 0.6), rel_tol=1e-9)  # 1 - 0.6θ² = 0
    t = math.radians(85.0)  # past the fold at 74.5°, lands back inside the image
    px, valid = cam.project(np.array([math.sin(t), 0.0, math.cos(t)]))
    assert 0 <= px[0] < 640 and not valid
    # pixels whose radius exceeds the largest reachable θ_d have no ray
    far = cam.unproject(np.array([[319.5 + 200 * cam.max_theta_d + 1.0, 239.5], [np.nan, 3.0]]))
    assert np.isnan(far).all()


def test_fisheye_behind_camera():
    cam = fisheye_wide()
    corner_ray = cam.unproject(np.array([20.0, 20.0]))
    assert corner_ray[2] < -0.2  # > 100° off-axis, seen by a ~216° lens
    pts = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 0.0], 2.0 * corner_ray, [1.0, 0.0, -0.2]])
    px, valid = cam.project(pts)
    assert valid.tolist() == [False, False, True, False]  # the last one is past the side edge (88°)
    assert np.allclose(px[2], [20.0, 20.0], atol=1e-6)
    assert cam.max_theta_rad == pytest.approx(math.pi)


def test_ray_table_outside_fov_and_missing_rays():
    src = PinholeCamera(64, 48, 40.0, 40.0, 31.5, 23.5)
    rays = np.array(src.rays())
    rays[10, 10] = np.nan
    table = RayTableCamera(rays)
    _, valid = table.project(np.array([[0.0, 0.0, -1.0], [5.0, 0.0, 1.0], [0.0, 0.0, 1.0]]))
    assert valid.tolist() == [False, False, True]
    assert np.isnan(table.unproject(np.array([[10.2, 10.3], [-1.0, 5.0]]))).all()
    assert np.isfinite(table.unproject(np.array([[20.0, 20.0]]))).all()


def test_shapes_are_kept():
    cam = pinhole()
    px = random_pixels(cam, 12).reshape(3, 4, 2)
    rays = cam.unproject(px)
    assert rays.shape == (3, 4, 3)
    back, valid = cam.project(rays)
    assert back.shape == (3, 4, 2) and valid.shape == (3, 4)
    assert cam.unproject(np.array([320.0, 240.0])).shape == (3,)


@pytest.mark.parametrize(
    "make",
    [pinhole, fisheye_wide, lambda: ray_table_from(FisheyeCamera(200, 150, 90.0, 90.0, 99.5, 74.5))],
    ids=["pinhole", "fisheye", "table"],
)
def test_scaled_keeps_the_optics(make):
    cam = make()
    half = cam.scaled(cam.width // 2, cam.height // 2)
    assert half.image_size == (cam.width // 2, cam.height // 2)
    px = random_pixels(half, 500)
    px = px[(px[:, 0] > 1) & (px[:, 1] > 1) & (px[:, 0] < half.width - 2) & (px[:, 1] < half.height - 2)]
    original = (px + 0.5) * 2.0 - 0.5
    tol = 0.05 if isinstance(cam, RayTableCamera) else 1e-9  # the table is resampled bilinearly
    assert angle_deg(half.unproject(px), cam.unproject(original)).max() < tol


# --------------------------------------------------------------------------------------------------
# files


def all_models() -> list[CameraModel]:
    cams: list[CameraModel] = [pinhole(), fisheye_wide()]
    cams.append(RayTableCamera(np.array(FisheyeCamera(40, 30, 20.0, 20.0, 19.5, 14.5).rays())))
    cams[0].mount = CameraMount(height_m=0.3, pitch_rad=math.radians(7.0), x_m=0.1)
    cams[0].reprojection_error_px = 0.21
    cams[1].notes = "test lens"
    return cams


@pytest.mark.parametrize("suffix", [".yaml", ".yml", ".json"])
@pytest.mark.parametrize("index", [0, 1, 2], ids=["pinhole", "fisheye", "ray_table"])
def test_save_load_round_trip(tmp_path: Path, suffix: str, index: int):
    cam = all_models()[index]
    path = tmp_path / "sub" / f"cam{suffix}"
    cam.save(path)
    data = json.loads(path.read_text()) if suffix == ".json" else yaml.safe_load(path.read_text())
    assert data["format"] == "genie-camera" and data["version"] == 1 and data["model"] == cam.model_name
    loaded = load_camera(path)
    assert type(loaded) is type(cam) and loaded.image_size == cam.image_size
    assert angle_deg(loaded.rays(), cam.rays()).max() < 1e-4
    assert loaded.to_dict() == cam.to_dict()
    if isinstance(cam, RayTableCamera):
        assert (path.parent / data["rays_file"]).exists() and not Path(data["rays_file"]).is_absolute()
    if cam.mount is not None:
        assert loaded.mount == cam.mount
        assert data["mount"]["pitch_deg"] == pytest.approx(7.0)


def test_ray_table_file_moves_with_its_folder(tmp_path: Path):
    cam = all_models()[2]
    cam.save(tmp_path / "a" / "cam.yaml")
    (tmp_path / "a").rename(tmp_path / "b")
    assert isinstance(load_camera(tmp_path / "b" / "cam.yaml"), RayTableCamera)


def test_save_rejects_unknown_suffix(tmp_path: Path):
    with pytest.raises(ValueError, match=r"\.txt"):
        pinhole().save(tmp_path / "cam.txt")


def _base(model: str = "pinhole") -> dict:
    d = {"format": "genie-camera", "version": 1, "model": model, "width": 640, "height": 480}
    d.update({"fx": 500.0, "fy": 500.0, "cx": 319.5, "cy": 239.5})
    if model == "pinhole":
        d["dist"] = [0.0] * 5
    elif model == "fisheye":
        d["k"] = [0.0] * 4
    return d


def _without(d: dict, key: str) -> dict:
    return {k: v for k, v in d.items() if k != key}


BAD_FILES = {
    "missing fx": (_without(_base(), "fx"), "'fx' is missing"),
    "missing width": (_without(_base(), "width"), "'width' is missing"),
    "missing dist": (_without(_base(), "dist"), "'dist'"),
    "missing k": (_without(_base("fisheye"), "k"), "'k' is missing"),
    "k length": ({**_base("fisheye"), "k": [0.1, 0.0, 0.0]}, "field 'k' must be 4 numbers, got 3"),
    "dist length": ({**_base(), "dist": [0.0] * 4}, "field 'dist' must be 5 numbers, got 4"),
    "fx type": ({**_base(), "fx": "five hundred"}, "'fx' must be a number"),
    "width type": ({**_base(), "width": 640.5}, "'width' must be an integer"),
    "bool is no number": ({**_base(), "cy": True}, "'cy'"),
    "k item type": ({**_base("fisheye"), "k": [0.0, "x", 0.0, 0.0]}, "'k'"),
    "negative fx": ({**_base(), "fx": -1.0}, "'fx' must be > 0"),
    "unknown model": ({**_base(), "model": "orthographic"}, "'model'"),
    "unknown version": ({**_base(), "version": 2}, "'version'"),
    "missing version": (_without(_base(), "version"), "'version' is missing"),
    "wrong format": ({**_base(), "format": "kalibr"}, "'format'"),
    "mount height": ({**_base(), "mount": {"pitch_deg": 3.0}}, "'mount.height_m' is missing"),
    "mount type": ({**_base(), "mount": {"height_m": "tall"}}, "'mount.height_m' must be a number"),
    "missing rays_file": (
        {"format": "genie-camera", "version": 1, "model": "ray_table", "width": 4, "height": 3},
        "'rays_file' is missing",
    ),
    "absent rays_file": (
        {
            "format": "genie-camera",
            "version": 1,
            "model": "ray_table",
            "width": 4,
            "height": 3,
            "rays_file": "x.npy",
        },
        "'rays_file'",
    ),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_bad_files_name_the_field(tmp_path: Path, case: str, suffix: str):
    data, expected = BAD_FILES[case]
    path = tmp_path / f"cam{suffix}"
    path.write_text(json.dumps(data) if suffix == ".json" else yaml.safe_dump(data))
    with pytest.raises(CalibrationError) as info:
        load_camera(path)
    message = str(info.value)
    assert expected in message
    assert f"camera calibration '{path}'" in message


def test_ray_table_shape_must_match(tmp_path: Path):
    np.save(tmp_path / "r.npy", np.zeros((3, 5, 3)))
    d = {
        "format": "genie-camera",
        "version": 1,
        "model": "ray_table",
        "width": 4,
        "height": 3,
        "rays_file": "r.npy",
    }
    with pytest.raises(CalibrationError, match=r"'rays_file'.*shape"):
        CameraModel.from_dict(d, base_dir=tmp_path)


def test_from_dict_on_a_subclass_checks_the_model():
    assert isinstance(CameraModel.from_dict(_base("fisheye")), FisheyeCamera)
    with pytest.raises(CalibrationError, match="'model'"):
        PinholeCamera.from_dict(_base("fisheye"))


def test_not_a_mapping_and_not_yaml(tmp_path: Path):
    path = tmp_path / "cam.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(CalibrationError, match="mapping"):
        load_camera(path)
    path.write_text("fx: [1, 2\n")
    with pytest.raises(CalibrationError, match="YAML"):
        load_camera(path)


def test_fisheye_max_theta_in_file_and_checked(tmp_path: Path):
    cam = FisheyeCamera(64, 48, 20.0, 20.0, 31.5, 23.5, max_theta_rad=math.radians(80))
    cam.save(tmp_path / "c.json")
    assert load_camera(tmp_path / "c.json").max_theta_rad == pytest.approx(math.radians(80))
    with pytest.raises(ValueError, match="max_theta_rad"):
        FisheyeCamera(64, 48, 20.0, 20.0, 31.5, 23.5, (-0.2, 0, 0, 0), max_theta_rad=math.radians(80))


def test_ray_table_agrees_with_its_source_in_every_direction():
    """Directions all around the sphere: same validity as the analytic lens (bar a few at the border)."""
    src = FisheyeCamera(160, 120, 60.0, 60.0, 79.5, 59.5, (0.02, -0.01, 0.002, 0.0))
    table = ray_table_from(src)
    pts = RNG.normal(size=(20000, 3))
    ref, ref_ok = src.project(pts)
    got, ok = table.project(pts)
    assert 0.2 < ref_ok.mean() < 0.8
    assert (ok != ref_ok).mean() < 0.005
    both = ok & ref_ok
    assert np.abs(got[both] - ref[both]).max() < 0.5
