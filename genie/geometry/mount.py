"""Where the camera sits on the robot: height above the ground plus pitch / roll / yaw and offsets.

Robot frame: origin on the ground under the robot centre, +x forward, +y left, +z up.
Camera optical frame: +x image right, +y image down, +z forward.

The rotation is built as R = Rz(yaw) · Ry(pitch) · Rx(roll) · B, where B is the level camera
(optical +z → robot +x, +x → −y, +y → −z) and the angle rotations are about robot axes:

- ``yaw_rad`` > 0 turns the optical axis to the left (counter-clockwise seen from above);
- ``pitch_rad`` > 0 tilts it down toward the ground (a right-hand rotation about robot +y);
- ``roll_rad`` > 0 rolls the camera clockwise as seen from behind (its top goes to the robot's
  right). The scene then appears rotated counter-clockwise in the image: the right end of the
  horizon moves up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from genie.geometry.camera_fields import FieldReader

#: level camera: columns are the robot-frame directions of optical +x, +y, +z
_LEVEL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class CameraMount:
    """Camera extrinsics on the robot; the BEV needs the height to intersect rays with the ground."""

    height_m: float
    pitch_rad: float = 0.0
    roll_rad: float = 0.0
    yaw_rad: float = 0.0
    x_m: float = 0.0
    y_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("height_m", "pitch_rad", "roll_rad", "yaw_rad", "x_m", "y_m"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
                raise ValueError(f"camera mount: {name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"camera mount: {name} must be finite, got {value}")
            object.__setattr__(self, name, float(value))
        if self.height_m <= 0:
            raise ValueError(f"camera mount: height_m must be > 0 (camera above the ground), got {self.height_m}")

    def rotation_robot_from_camera(self) -> np.ndarray:
        """3×3 R with p_robot = R @ p_cam + t."""
        return _rz(self.yaw_rad) @ _ry(self.pitch_rad) @ _rx(self.roll_rad) @ _LEVEL

    def translation_m(self) -> np.ndarray:
        """Camera centre in the robot frame: (x_m, y_m, height_m)."""
        return np.array([self.x_m, self.y_m, self.height_m])

    def camera_to_robot(self, points_cam: np.ndarray) -> np.ndarray:
        """(..., 3) optical-frame points (or, without the offset, directions) → robot frame."""
        p = np.asarray(points_cam, dtype=np.float64)
        return p @ self.rotation_robot_from_camera().T + self.translation_m()

    def robot_to_camera(self, points_robot: np.ndarray) -> np.ndarray:
        """(..., 3) robot-frame points → optical frame."""
        p = np.asarray(points_robot, dtype=np.float64)
        return (p - self.translation_m()) @ self.rotation_robot_from_camera()

    def rays_to_robot(self, rays_cam: np.ndarray) -> np.ndarray:
        """(..., 3) directions in the optical frame → robot frame (rotation only)."""
        return np.asarray(rays_cam, dtype=np.float64) @ self.rotation_robot_from_camera().T

    def to_dict(self) -> dict[str, float]:
        """File form: metres and degrees."""
        return {
            "height_m": self.height_m,
            "pitch_deg": math.degrees(self.pitch_rad),
            "roll_deg": math.degrees(self.roll_rad),
            "yaw_deg": math.degrees(self.yaw_rad),
            "x_m": self.x_m,
            "y_m": self.y_m,
        }

    @classmethod
    def from_dict(cls, d: Any, *, context: str = "camera mount", prefix: str = "") -> CameraMount:
        """Parse the file form; errors (:class:`~genie.geometry.camera.CalibrationError`) name the field.

        ``context``/``prefix`` let a calibration file report e.g. ``field 'mount.height_m'``.
        """
        reader = FieldReader(d, context, prefix)
        height = reader.number("height_m")
        if height <= 0:
            raise reader.error("height_m", f"must be > 0 (camera above the ground), got {height}")
        return cls(
            height_m=height,
            pitch_rad=math.radians(reader.number("pitch_deg", default=0.0)),
            roll_rad=math.radians(reader.number("roll_deg", default=0.0)),
            yaw_rad=math.radians(reader.number("yaw_deg", default=0.0)),
            x_m=reader.number("x_m", default=0.0),
            y_m=reader.number("y_m", default=0.0),
        )
