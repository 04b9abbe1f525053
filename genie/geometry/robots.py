"""Robot profiles: the camera, its mount and the body of each supported Earth Rover.

Measured (published) vs assumed, so nobody mistakes a guess for a fact:

- published: the front camera web stream is 1024×576; the Mini+ lens has FOV D148° / H126° /
  V67° and f = 2.72 mm; top speed ~4 km/h; the ZERO body is 375×288×560 mm (W×H×L).
- derived: the Mini+ Kannala-Brandt intrinsics. With square pixels and the principal point at
  the image centre, r(θ) = f·θ(1 + k1θ² + k2θ⁴) is linear in (f, f·k1, f·k2), so the three
  published half-angles at the half-width (512 px), half-height (288 px) and half-diagonal
  (587.4 px) give exactly one solution (:func:`fisheye_from_fov`): f ≈ 505.5 px,
  k1 ≈ −0.0788, k2 ≈ 0.0112, increasing up to 180°. Check: 2.72 mm / 505.5 px = 5.4 µm per
  stream pixel, a 5.5 mm wide sensor, typical for such a lens.
- assumed: camera heights, pitch and forward offsets (not published), the ZERO's lens (no
  figures published; we reuse the Mini+ lens, the only published Earth Rover front camera), the
  Mini's footprint. Calibrate with ``genie calibrate`` and measure the mount before trusting
  BEV distances on a real robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from genie.geometry.camera import CameraModel, FisheyeCamera
from genie.geometry.mount import CameraMount

STREAM_WIDTH = 1024
STREAM_HEIGHT = 576
TOP_SPEED_MPS = 4.0 / 3.6


@dataclass(frozen=True)
class RobotProfile:
    """What the navigation stack needs to know about one robot model."""

    name: str
    camera: CameraModel
    mount: CameraMount
    footprint_width_m: float
    footprint_length_m: float
    max_speed_mps: float
    approximate: bool
    notes: str


def fisheye_from_fov(
    width: int, height: int, hfov_rad: float, vfov_rad: float, dfov_rad: float, **meta: Any
) -> FisheyeCamera:
    """A centred, square-pixel KB fisheye whose edges and corners see exactly the given FOVs.

    The FOVs are measured edge to edge (u = −0.5 … W−0.5), so the half-extents are W/2, H/2 and
    the half-diagonal; k3 = k4 = 0.
    """
    half_px = np.array([width / 2.0, height / 2.0, math.hypot(width / 2.0, height / 2.0)])
    theta = np.array([hfov_rad, vfov_rad, dfov_rad]) / 2.0
    a = np.stack([theta, theta**3, theta**5], axis=1)
    f, fk1, fk2 = np.linalg.solve(a, half_px)
    if f <= 0:
        raise ValueError("these FOVs have no Kannala-Brandt solution with a positive focal length")
    return FisheyeCamera(
        width,
        height,
        f,
        f,
        (width - 1) / 2.0,
        (height - 1) / 2.0,
        (fk1 / f, fk2 / f, 0.0, 0.0),
        **meta,
    )


def _profile(name: str, mount: CameraMount, width_m: float, length_m: float, notes: str) -> RobotProfile:
    """Both front cameras: the published Mini+ lens on the 1024×576 stream, carrying the mount."""
    camera = fisheye_from_fov(
        STREAM_WIDTH,
        STREAM_HEIGHT,
        math.radians(126.0),
        math.radians(67.0),
        math.radians(148.0),
        mount=mount,
        notes=f"{name} front camera (approximate profile)",
    )
    return RobotProfile(name, camera, mount, width_m, length_m, TOP_SPEED_MPS, True, notes)


ROBOT_PROFILES: dict[str, RobotProfile] = {
    "earth_rover_zero": _profile(
        "earth_rover_zero",
        CameraMount(height_m=0.25, pitch_rad=math.radians(5.0), x_m=0.25),
        width_m=0.375,
        length_m=0.560,
        notes=(
            "Measured: body 375×288×560 mm (W×H×L), 1024×576 front stream, ~4 km/h. "
            "Assumed: the lens (no ZERO figures are published; the Mini+ lens D148/H126/V67° is reused), "
            "camera 0.25 m above ground (top of a 288 mm body), 5° down, 0.25 m ahead of the centre "
            "(front face of a 560 mm body)."
        ),
    ),
    "earth_rover_mini": _profile(
        "earth_rover_mini",
        CameraMount(height_m=0.15, pitch_rad=math.radians(5.0), x_m=0.15),
        width_m=0.25,
        length_m=0.35,
        notes=(
            "Measured: Mini+ front camera FOV D148°/H126°/V67°, f 2.72 mm, 1024×576 stream, ~4 km/h; "
            "KB intrinsics fitted to those FOVs (centred principal point, square pixels assumed). "
            "Assumed: camera 0.15 m above ground, 5° down, 0.15 m ahead of the centre, "
            "footprint 0.25×0.35 m (only 'smaller than the ZERO' is published)."
        ),
    ),
}


def get_profile(name: str) -> RobotProfile:
    """Look a profile up by key; the error lists the known ones."""
    try:
        return ROBOT_PROFILES[name]
    except KeyError:
        known = ", ".join(sorted(ROBOT_PROFILES))
        raise ValueError(f"unknown robot profile {name!r}; known profiles: {known}") from None
