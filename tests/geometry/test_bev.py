"""BEV projection on flat-ground scenes with known geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.ndimage import binary_dilation

from genie.geometry.bev import BevProjector, ground_points
from genie.geometry.camera import FisheyeCamera, PinholeCamera
from genie.geometry.grid import GridSpec
from genie.geometry.mount import CameraMount

MOUNT = CameraMount(height_m=0.5, pitch_rad=math.radians(20))
PINHOLE = PinholeCamera(640, 480, fx=320.0, fy=320.0, cx=319.5, cy=239.5)
FISHEYE = FisheyeCamera(1024, 576, fx=470.0, fy=470.0, cx=511.5, cy=287.5, k=(0.02, -0.01, 0.0, 0.0))


def ground_hits_independently(camera, mount) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ray–plane intersection written out again, not through genie.geometry.bev: (x_right, y_forward, hit)."""
    rays = camera.rays()
    R = mount.rotation_robot_from_camera()
    d = np.einsum("ij,hwj->hwi", R, np.nan_to_num(rays))
    down = (d[..., 2] < -1e-6) & np.isfinite(rays).all(axis=-1)
    s = np.where(down, mount.height_m / np.where(down, -d[..., 2], 1.0), np.nan)
    x_fwd = mount.x_m + s * d[..., 0]
    y_left = mount.y_m + s * d[..., 1]
    return -y_left, x_fwd, down


def patch_image(camera, mount, x0, x1, y0, y1) -> np.ndarray:
    x, y, hit = ground_hits_independently(camera, mount)
    inside = hit & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
    return inside.astype(np.float32)


@pytest.mark.parametrize("camera", [PINHOLE, FISHEYE], ids=["pinhole", "fisheye"])
def test_patch_lands_in_the_right_cells(camera):
    grid = GridSpec()
    proj = BevProjector(camera, MOUNT, grid)
    x0, x1, y0, y1 = -0.5, 0.7, 2.0, 3.2
    bev = proj.project(patch_image(camera, MOUNT, x0, x1, y0, y1)).values
    rows, cols = np.mgrid[0 : grid.rows, 0 : grid.cols]
    x, y = grid.cell_to_xy(rows, cols)
    r = grid.resolution_m
    core = (x > x0 + r) & (x < x1 - r) & (y > y0 + r) & (y < y1 - r)
    away = ((x < x0 - r) | (x > x1 + r) | (y < y0 - r) | (y > y1 + r)) & np.isfinite(bev)
    assert np.isfinite(bev[core]).all()
    assert bev[core].min() > 0.99  # every cell of the patch (within one cell of its edge) is drivable
    assert bev[away].max() < 0.01  # nothing outside it (one cell of tolerance) is


@pytest.mark.parametrize("camera", [PINHOLE, FISHEYE], ids=["pinhole", "fisheye"])
def test_unseen_cells_stay_nan(camera):
    grid = GridSpec()
    proj = BevProjector(camera, MOUNT, grid)
    bev = proj.project(np.ones((camera.height, camera.width), np.float32)).values
    rows, cols = np.mgrid[0 : grid.rows, 0 : grid.cols]
    x, y = grid.cell_to_xy(rows, cols)
    # the ground right under the camera is below its view (pitch 20°, vertical half-FOV < 70°)
    assert np.isnan(bev[(y < 0.05) & (np.abs(x) < 0.1)]).all()
    # every observed cell is really inside the field of view: its centre projects into the image
    ground = np.stack([y, -x, np.zeros_like(x)], axis=-1)
    _, valid = camera.project(MOUNT.robot_to_camera(ground))
    # (a border pixel may land in a cell whose centre is just outside: one cell of tolerance)
    assert not (np.isfinite(bev) & ~binary_dilation(valid)).any()
    # and cells the camera sees are filled, with no holes between pixel footprints far away
    assert np.isfinite(bev[valid & (y > 0.5)]).mean() > 0.995
    assert np.nanmin(bev) == pytest.approx(1.0, abs=1e-4)


def test_pinhole_field_of_view_edges_match_geometry():
    grid = GridSpec()
    bev = BevProjector(PINHOLE, MOUNT, grid).project(np.ones((480, 640), np.float32)).values
    # a level-ish camera with fx = W/2 sees ±45° horizontally: at 4 m ahead about ±4 m·cos-ish
    row = int(round(grid.xy_to_cell(0.0, 4.0)[0]))
    seen = np.flatnonzero(np.isfinite(bev[row]))
    half_width_m = (seen.max() - seen.min()) * grid.resolution_m / 2
    x, y, hit = ground_hits_independently(PINHOLE, MOUNT)
    near_4m = hit & (np.abs(y - 4.0) < 0.1)
    expected = min(np.abs(x[near_4m]).max(), 4.0)
    assert half_width_m == pytest.approx(expected, abs=0.15)


def test_several_pixels_per_cell_are_averaged_not_overwritten():
    grid = GridSpec()
    proj = BevProjector(PINHOLE, MOUNT, grid)
    checker = (np.indices((480, 640)).sum(axis=0) % 2).astype(np.float32)  # pixel-level 0/1
    bev = proj.project(checker).values
    rows, cols = np.mgrid[0 : grid.rows, 0 : grid.cols]
    x, y = grid.cell_to_xy(rows, cols)
    near = (y > 0.9) & (y < 1.5) & (np.abs(x) < 0.3)  # many pixels per cell here
    assert np.abs(bev[near] - 0.5).max() < 0.2


def test_nan_pixels_do_not_vote():
    proj = BevProjector(PINHOLE, MOUNT)
    img = np.ones((480, 640), np.float32)
    img[:, :320] = np.nan  # left half unknown
    bev = proj.project(img).values
    assert np.nanmin(bev) == pytest.approx(1.0, abs=1e-4)
    left = bev[:, : proj.spec.cols // 2 - 10]
    assert np.isnan(left).mean() > 0.95


@pytest.mark.parametrize("camera", [PINHOLE, FISHEYE], ids=["pinhole", "fisheye"])
def test_a_saturated_mask_stays_in_range_and_plans(camera):
    """Thousands of pixels per cell must not sum past 1.0 (the planner rejects values above 1)."""
    from genie.planning import Planner

    bev = BevProjector(camera, MOUNT).project(np.ones((camera.height, camera.width), np.float32))
    assert np.nanmax(bev.values) <= 1.0
    assert Planner().plan(bev.values, (0.0, 20.0), bev.resolution_m).ok


def test_wrong_image_shape_is_a_clear_error():
    proj = BevProjector(PINHOLE, MOUNT)
    with pytest.raises(ValueError, match="traversability_image has shape"):
        proj.project(np.ones((100, 100), np.float32))


def test_path_back_into_the_image_round_trips():
    proj = BevProjector(FISHEYE, MOUNT)
    path = np.stack([np.linspace(-0.5, 1.0, 20), np.linspace(1.0, 6.0, 20)], axis=1)
    uv, valid = proj.image_points(path)
    assert valid.all()
    rays = FISHEYE.unproject(uv)
    xy, hit = ground_points(rays, MOUNT)
    assert hit.all()
    assert np.abs(xy - path).max() < 1e-6
    lines = proj.image_polylines(np.concatenate([[[0.0, -2.0]], path]))  # first point is behind
    assert len(lines) == 1 and lines[0].shape == (20, 2) and lines[0].dtype == np.int32


def test_higher_camera_sees_farther_per_pixel():
    """The known camera height sets the scale: the same pixel lands twice as far for twice the height."""
    rays = PINHOLE.rays()[400:401, 320:321]
    low, _ = ground_points(rays, CameraMount(height_m=0.3, pitch_rad=MOUNT.pitch_rad))
    high, _ = ground_points(rays, CameraMount(height_m=0.6, pitch_rad=MOUNT.pitch_rad))
    assert high[0, 0, 1] == pytest.approx(2 * low[0, 0, 1])
