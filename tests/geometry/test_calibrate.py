"""Checkerboard calibration on images rendered with a known camera, library and CLI."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from genie import cli
from genie.geometry.calibration import MIN_IMAGES, calibrate_checkerboard
from genie.geometry.camera import CameraModel, FisheyeCamera, PinholeCamera, load_camera

BOARD = (9, 6)  # inner corners
SQUARE_M = 0.03
TRUE_PINHOLE = PinholeCamera(640, 480, 520.0, 515.0, 322.0, 238.0, (-0.25, 0.08, 0.001, -0.0005, 0.0))
TRUE_FISHEYE = FisheyeCamera(640, 480, 230.0, 228.0, 318.0, 242.0, (0.03, -0.01, 0.002, -0.0003))
SPREAD = 2.5


def render_board(fine: CameraModel, rot: np.ndarray, t: np.ndarray, supersample: int = 2) -> np.ndarray:
    """Ray-trace a checkerboard (one white square of margin, grey background).

    ``fine`` is the camera to simulate scaled up ``supersample`` times (same optics, finer
    pixels); each output pixel averages its ``supersample``² rays, which antialiases the edges.
    """
    d = fine.rays()
    normal = rot[:, 2]
    with np.errstate(all="ignore"):
        s = (normal @ t) / (d @ normal)
        local = (s[..., None] * d - t) @ rot  # board coordinates (x, y, ~0)
    cols, rows = BOARD
    x, y = local[..., 0] / SQUARE_M, local[..., 1] / SQUARE_M
    ix, iy = np.floor(x), np.floor(y)
    hit = np.isfinite(s) & (s > 0)
    img = np.full(x.shape, 0.55)
    img[hit & (x >= -1) & (x < cols + 2) & (y >= -1) & (y < rows + 2)] = 1.0
    squares = hit & (ix >= 0) & (ix <= cols) & (iy >= 0) & (iy <= rows)
    img[squares & ((ix + iy) % 2 == 0)] = 0.05
    h, w = fine.height // supersample, fine.width // supersample
    img = img.reshape(h, supersample, w, supersample).mean(axis=(1, 3))
    return np.round(img * 255).astype(np.uint8)


def board_poses(distance: float, spread: float = 1.0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Ten tilted views spread over the image (centre, corners, edges); ``spread`` pushes them out."""
    rng = np.random.default_rng(7)
    centre = np.array([(BOARD[0] + 1) / 2 * SQUARE_M, (BOARD[1] + 1) / 2 * SQUARE_M, 0.0])
    layout = [
        (0.0, 0.0, 0.0, 0.0),
        (-0.25, -0.2, 0.5, -0.4),
        (0.25, -0.2, 0.5, 0.4),
        (-0.25, 0.2, -0.5, -0.4),
        (0.25, 0.2, -0.5, 0.4),
        (0.0, 0.0, 0.7, 0.0),
        (0.0, 0.0, 0.0, 0.7),
        (-0.3, 0.0, 0.0, -0.6),
        (0.3, 0.0, 0.0, 0.6),
        (0.0, 0.22, -0.6, 0.0),
    ]
    poses = []
    for ox, oy, ax, ay in layout:
        rot, _ = cv2.Rodrigues(np.array([ax, ay, rng.uniform(-0.25, 0.25)]))
        pos = np.array([ox * spread * distance, oy * spread * distance, distance])
        poses.append((rot, pos - rot @ centre))
    return poses


@pytest.fixture(scope="module")
def pinhole_views() -> list[np.ndarray]:
    fine = TRUE_PINHOLE.scaled(2 * TRUE_PINHOLE.width, 2 * TRUE_PINHOLE.height)
    return [render_board(fine, r, t) for r, t in board_poses(0.55)]


@pytest.fixture(scope="module")
def fisheye_views() -> list[np.ndarray]:
    fine = TRUE_FISHEYE.scaled(2 * TRUE_FISHEYE.width, 2 * TRUE_FISHEYE.height)
    return [render_board(fine, r, t) for r, t in board_poses(0.22, spread=SPREAD)]


def assert_intrinsics_close(got, true, rel: float = 0.01) -> None:
    for name in ("fx", "fy", "cx", "cy"):
        assert getattr(got, name) == pytest.approx(getattr(true, name), rel=rel), name


def max_ray_error_deg(got: CameraModel, true: CameraModel, margin: int = 60) -> float:
    u, v = np.meshgrid(np.arange(margin, true.width - margin, 7.0), np.arange(margin, true.height - margin, 7.0))
    px = np.stack([u, v], axis=-1)
    a, b = got.unproject(px), true.unproject(px)
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), (a * b).sum(-1))).max())


def test_pinhole_recovers_the_rendering_camera(pinhole_views):
    blank = np.full((480, 640), 140, np.uint8)
    res = calibrate_checkerboard([*pinhole_views, blank], BOARD, SQUARE_M, "pinhole")
    assert isinstance(res.camera, PinholeCamera)
    assert res.rejected == [len(pinhole_views)]
    assert res.used_images == len(pinhole_views)
    assert_intrinsics_close(res.camera, TRUE_PINHOLE)
    assert res.rms_px < 0.5
    assert len(res.per_image_rms_px) == res.used_images and max(res.per_image_rms_px) < 0.5
    assert res.camera.reprojection_error_px == pytest.approx(res.rms_px)
    assert max_ray_error_deg(res.camera, TRUE_PINHOLE) < 0.2


def test_fisheye_recovers_the_rendering_camera(fisheye_views):
    res = calibrate_checkerboard(fisheye_views, BOARD, SQUARE_M, "fisheye")
    assert isinstance(res.camera, FisheyeCamera)
    assert res.used_images >= 8
    assert_intrinsics_close(res.camera, TRUE_FISHEYE)
    assert res.rms_px < 0.5
    assert max_ray_error_deg(res.camera, TRUE_FISHEYE) < 0.2


def test_too_few_views_says_how_many(pinhole_views):
    blank = np.full((480, 640), 140, np.uint8)
    with pytest.raises(ValueError, match=rf"in 2 of 4 images; need at least {MIN_IMAGES}"):
        calibrate_checkerboard([pinhole_views[0], blank, pinhole_views[1], blank], BOARD, SQUARE_M, "pinhole")


def test_bad_arguments(pinhole_views):
    with pytest.raises(ValueError, match="model"):
        calibrate_checkerboard(pinhole_views, BOARD, SQUARE_M, "omni")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="same size"):
        calibrate_checkerboard([pinhole_views[0], pinhole_views[1][:400]], BOARD, SQUARE_M)
    with pytest.raises(ValueError, match="square_m"):
        calibrate_checkerboard(pinhole_views, BOARD, 0.0)


@pytest.fixture()
def only_calibrate(monkeypatch):
    """Build the CLI with just this command, so other commands' imports cannot break this test."""
    monkeypatch.setattr(cli, "COMMANDS", {"calibrate": cli.COMMANDS["calibrate"]})


def write_views(folder: Path, views: list[np.ndarray]) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, img in enumerate(views):
        path = folder / f"view_{i:02d}.png"
        cv2.imwrite(str(path), img)
        paths.append(path)
    return paths


def test_cli_pinhole_from_a_folder(tmp_path, pinhole_views, capsys, only_calibrate):
    write_views(tmp_path / "imgs", pinhole_views)
    cv2.imwrite(str(tmp_path / "imgs" / "zz_blank.png"), np.full((480, 640), 140, np.uint8))
    out = tmp_path / "cal" / "cam.yaml"
    argv = ["calibrate", "--model", "pinhole", "--board", "9x6", "--square-mm", "30", "--out", str(out)]
    rc = cli.main([*argv, str(tmp_path / "imgs")])
    assert rc == 0
    text = capsys.readouterr().out
    assert "RMS reprojection" in text and "fx, fy" in text and "zz_blank.png" in text
    cam = load_camera(out)
    assert isinstance(cam, PinholeCamera)
    assert_intrinsics_close(cam, TRUE_PINHOLE)
    assert cam.reprojection_error_px is not None and cam.reprojection_error_px < 0.5
    assert f"{cam.reprojection_error_px:.4f}" in text


def test_cli_fisheye_with_mount_to_json(tmp_path, fisheye_views, only_calibrate):
    files = write_views(tmp_path, fisheye_views)
    out = tmp_path / "fish.json"
    argv = ["calibrate", "--model", "fisheye", "--board", "9x6", "--square-mm", "30", "--out", str(out)]
    rc = cli.main([*argv, "--height-m", "0.3", "--pitch-deg", "6", *map(str, files)])
    assert rc == 0
    cam = load_camera(out)
    assert isinstance(cam, FisheyeCamera)
    assert_intrinsics_close(cam, TRUE_FISHEYE)
    assert cam.mount is not None and cam.mount.height_m == 0.3
    assert cam.mount.pitch_rad == pytest.approx(math.radians(6))


@pytest.mark.parametrize(
    "bad",
    [
        ["--board", "9by6"],
        ["--board", "1x6"],
        ["--square-mm", "-3"],
        ["--out", "cam.txt"],
        ["--model", "omni"],
    ],
)
def test_cli_bad_arguments_exit_2(tmp_path, bad, capsys, only_calibrate):
    args = {"--model": "pinhole", "--board": "9x6", "--square-mm": "25", "--out": str(tmp_path / "c.yaml")}
    args[bad[0]] = bad[1]
    argv = ["calibrate", *[x for kv in args.items() for x in kv], str(tmp_path)]
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 2
    assert bad[0].lstrip("-").split("-")[0] in capsys.readouterr().err


def test_cli_missing_inputs_exit_2(tmp_path, capsys, only_calibrate):
    argv = [
        "calibrate",
        "--model",
        "pinhole",
        "--board",
        "9x6",
        "--square-mm",
        "25",
        "--out",
        str(tmp_path / "c.yaml"),
    ]
    assert cli.main([*argv, str(tmp_path / "nope")]) == 2
    assert "does not exist" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert cli.main([*argv, str(tmp_path / "empty")]) == 2
    assert "no images" in capsys.readouterr().err
    assert cli.main([*argv, "--pitch-deg", "5", str(tmp_path / "empty")]) == 2
    assert "--height-m" in capsys.readouterr().err
    assert not (tmp_path / "c.yaml").exists()


def test_cli_too_few_boards_exit_1(tmp_path, capsys, only_calibrate):
    cv2.imwrite(str(tmp_path / "blank.png"), np.full((480, 640), 140, np.uint8))
    argv = [
        "calibrate",
        "--model",
        "pinhole",
        "--board",
        "9x6",
        "--square-mm",
        "25",
        "--out",
        str(tmp_path / "c.yaml"),
    ]
    assert cli.main([*argv, str(tmp_path / "blank.png")]) == 1
    assert "in 0 of 1 images" in capsys.readouterr().err
