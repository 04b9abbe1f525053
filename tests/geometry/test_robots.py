"""Robot profiles: the Mini+ lens reproduces its published FOV; lookups fail helpfully."""

from __future__ import annotations

import math

import numpy as np
import pytest

from genie.geometry.camera import FisheyeCamera
from genie.geometry.robots import ROBOT_PROFILES, fisheye_from_fov, get_profile


def angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.atan2(np.linalg.norm(np.cross(a, b)), float(np.dot(a, b))))


def test_mini_fov_from_rays_matches_published():
    cam = get_profile("earth_rover_mini").camera
    assert isinstance(cam, FisheyeCamera) and cam.image_size == (1024, 576)
    rays = cam.rays()
    mid_row = (rays[287] + rays[288]) / 2.0
    mid_col = (rays[:, 511] + rays[:, 512]) / 2.0
    mid_row /= np.linalg.norm(mid_row, axis=-1, keepdims=True)
    mid_col /= np.linalg.norm(mid_col, axis=-1, keepdims=True)
    assert angle_deg(mid_row[0], mid_row[-1]) == pytest.approx(126.0, abs=2.0)
    assert angle_deg(mid_col[0], mid_col[-1]) == pytest.approx(67.0, abs=2.0)
    assert angle_deg(rays[0, 0], rays[-1, -1]) == pytest.approx(148.0, abs=2.0)


def test_fov_fit_is_exact_at_the_image_edges():
    cam = fisheye_from_fov(1024, 576, math.radians(126), math.radians(67), math.radians(148))
    left, right, top, bottom, corner_a, corner_b = cam.unproject(
        np.array([[-0.5, 287.5], [1023.5, 287.5], [511.5, -0.5], [511.5, 575.5], [-0.5, -0.5], [1023.5, 575.5]])
    )
    assert angle_deg(left, right) == pytest.approx(126.0, abs=1e-6)
    assert angle_deg(top, bottom) == pytest.approx(67.0, abs=1e-6)
    assert angle_deg(corner_a, corner_b) == pytest.approx(148.0, abs=1e-6)
    # one-to-one over the whole image: no fold in the KB polynomial
    assert cam.max_theta_rad > math.radians(74.0)
    f_mm = 2.72
    pitch_um = f_mm / cam.fx * 1000.0
    assert 1.0 < pitch_um < 10.0  # a plausible pixel size for a 2.72 mm lens at this stream size


def test_profiles_are_consistent_and_marked_approximate():
    assert set(ROBOT_PROFILES) == {"earth_rover_zero", "earth_rover_mini"}
    for key, p in ROBOT_PROFILES.items():
        assert p.name == key
        assert p.camera.image_size == (1024, 576)
        assert p.approximate and "Assumed" in p.notes and "Measured" in p.notes
        assert p.max_speed_mps == pytest.approx(4.0 / 3.6)
        assert 0 < p.mount.height_m < 0.5 and p.mount.pitch_rad > 0
        assert p.camera.mount is p.mount  # saving the camera keeps the mount
    zero, mini = get_profile("earth_rover_zero"), get_profile("earth_rover_mini")
    assert (zero.footprint_width_m, zero.footprint_length_m) == (0.375, 0.560)
    assert zero.mount.height_m < 0.288  # inside a 288 mm tall body
    assert mini.mount.height_m < zero.mount.height_m
    assert mini.footprint_width_m < zero.footprint_width_m and mini.footprint_length_m < zero.footprint_length_m


@pytest.mark.parametrize("name", ["earth_rover_zero", "earth_rover_mini"])
def test_camera_sees_the_ground_near_the_robot(name):
    """The bottom-centre pixel hits the ground within ~1 m: the BEV has near-field data."""
    p = get_profile(name)
    ray = p.mount.rays_to_robot(p.camera.rays()[-1, 512])
    assert ray[2] < 0
    s = p.mount.height_m / -ray[2]
    ground = p.mount.translation_m() + s * ray
    assert 0.2 < ground[0] < 1.0 and abs(ground[1]) < 0.01


def test_unknown_profile_lists_known_ones():
    with pytest.raises(ValueError) as info:
        get_profile("earth_rover_max")
    msg = str(info.value)
    assert "earth_rover_max" in msg and "earth_rover_zero" in msg and "earth_rover_mini" in msg
