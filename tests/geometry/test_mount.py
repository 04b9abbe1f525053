"""Camera mount: axis conventions, ground and horizon pixels, inverse transforms, file form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from genie.geometry.camera import CalibrationError, PinholeCamera
from genie.geometry.mount import CameraMount

CAM = PinholeCamera(640, 480, 500.0, 500.0, 319.5, 239.5)


def pixel_of(mount: CameraMount, point_robot) -> tuple[np.ndarray, bool]:
    px, valid = CAM.project(mount.robot_to_camera(np.asarray(point_robot, dtype=float)))
    return px, bool(valid)


def test_level_axes():
    r = CameraMount(height_m=0.3).rotation_robot_from_camera()
    assert np.allclose(r @ [0, 0, 1], [1, 0, 0])  # optical axis → forward
    assert np.allclose(r @ [1, 0, 0], [0, -1, 0])  # image right → robot right (−y)
    assert np.allclose(r @ [0, 1, 0], [0, 0, -1])  # image down → down
    assert np.allclose(CameraMount(0.3, x_m=0.2, y_m=-0.1).translation_m(), [0.2, -0.1, 0.3])


@pytest.mark.parametrize("angles", [(0.1, 0.0, 0.0), (0.0, 0.2, 0.0), (0.0, 0.0, 0.3), (0.3, -0.2, 1.1)])
def test_rotation_is_proper(angles):
    r = CameraMount(0.3, *angles).rotation_robot_from_camera()
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(r), 1.0)


def test_level_camera_sees_ground_point_below_horizon():
    h = 0.3
    mount = CameraMount(height_m=h)
    px, valid = pixel_of(mount, [2.0, 0.0, 0.0])
    assert valid
    assert np.allclose(px, [319.5, 239.5 + 500.0 * h / 2.0])  # below the centre by f·h/d
    horizon, _ = pixel_of(mount, [1e6, 0.0, h])
    assert np.allclose(horizon, [319.5, 239.5], atol=1e-3)


def test_offset_camera_ground_point():
    mount = CameraMount(height_m=0.25, x_m=0.5)
    px, _ = pixel_of(mount, [2.5, 0.0, 0.0])  # 2 m ahead of the camera
    assert np.allclose(px, [319.5, 239.5 + 500.0 * 0.25 / 2.0])


def test_pitch_down_moves_horizon_up():
    pitch = math.radians(10.0)
    mount = CameraMount(height_m=0.3, pitch_rad=pitch)
    horizon, valid = pixel_of(mount, [1e6, 0.0, 0.3])
    assert valid
    assert horizon[1] < 239.5
    assert np.isclose(horizon[1], 239.5 - 500.0 * math.tan(pitch), atol=1e-3)
    # and the ground 2 m ahead now sits lower in the image than for the level camera
    level, _ = pixel_of(CameraMount(0.3), [2.0, 0.0, 0.0])
    pitched, _ = pixel_of(mount, [2.0, 0.0, 0.0])
    assert pitched[1] < level[1]  # camera looks down: the point moves up toward the centre


def test_yaw_left_sees_points_on_the_left():
    mount = CameraMount(height_m=0.3, yaw_rad=math.radians(90.0))
    px, valid = pixel_of(mount, [0.0, 3.0, 0.3])
    assert valid and np.allclose(px, [319.5, 239.5], atol=1e-6)
    px, _ = pixel_of(CameraMount(0.3, yaw_rad=math.radians(30.0)), [2.0, 0.0, 0.3])
    assert px[0] > 319.5  # straight ahead now appears to the right of centre


def test_roll_clockwise_from_behind_raises_the_right_of_the_horizon():
    mount = CameraMount(height_m=0.3, roll_rad=math.radians(10.0))
    right, _ = pixel_of(mount, [10.0, -3.0, 0.3])
    left, _ = pixel_of(mount, [10.0, 3.0, 0.3])
    assert right[0] > left[0]
    assert right[1] < left[1]
    r = mount.rotation_robot_from_camera()
    assert (r @ [0, -1, 0])[1] < 0  # camera "up" tips toward the robot's right


def test_inverse_round_trip():
    mount = CameraMount(0.31, pitch_rad=0.2, roll_rad=-0.05, yaw_rad=0.4, x_m=0.12, y_m=-0.03)
    p = np.random.default_rng(0).normal(size=(7, 5, 3))
    assert np.allclose(mount.robot_to_camera(mount.camera_to_robot(p)), p, atol=1e-12)
    assert np.allclose(mount.camera_to_robot(mount.robot_to_camera(p)), p, atol=1e-12)
    assert np.allclose(mount.camera_to_robot(np.zeros(3)), mount.translation_m())
    assert np.allclose(mount.rays_to_robot(p), mount.camera_to_robot(p) - mount.translation_m())


def test_height_must_be_positive():
    with pytest.raises(ValueError, match="height_m"):
        CameraMount(height_m=0.0)
    with pytest.raises(ValueError, match="pitch_rad"):
        CameraMount(height_m=0.3, pitch_rad=float("nan"))


def test_file_form_in_degrees_round_trips():
    mount = CameraMount(0.3, pitch_rad=math.radians(8.0), roll_rad=math.radians(-1.0), yaw_rad=0.1, x_m=0.2)
    d = mount.to_dict()
    assert d["pitch_deg"] == pytest.approx(8.0) and d["roll_deg"] == pytest.approx(-1.0)
    assert set(d) == {"height_m", "pitch_deg", "roll_deg", "yaw_deg", "x_m", "y_m"}
    back = CameraMount.from_dict(d)
    assert back.height_m == mount.height_m
    assert back.pitch_rad == pytest.approx(mount.pitch_rad) and back.yaw_rad == pytest.approx(mount.yaw_rad)
    assert CameraMount.from_dict({"height_m": 0.2}) == CameraMount(0.2)


@pytest.mark.parametrize(
    ("d", "field"),
    [
        ({"pitch_deg": 5}, "'height_m' is missing"),
        ({"height_m": -0.1}, "'height_m' must be > 0"),
        ({"height_m": 0.3, "pitch_deg": "down"}, "'pitch_deg' must be a number"),
        ({"height_m": 0.3, "x_m": None, "yaw_deg": [1]}, "'yaw_deg'"),
    ],
)
def test_from_dict_errors_name_the_field(d, field):
    with pytest.raises(CalibrationError, match=field):
        CameraMount.from_dict(d)
    with pytest.raises(CalibrationError):
        CameraMount.from_dict([1, 2])
