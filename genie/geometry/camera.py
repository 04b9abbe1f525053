"""Camera models: pixel ↔ ray in the optical frame (+x right, +y down, +z forward).

Pixels are (u, v) with integer values at pixel centres (OpenCV convention), so the image covers
-0.5 ≤ u < W-0.5 and -0.5 ≤ v < H-0.5. Three models share one interface so the BEV and the
simulator never care which lens they have:

- :class:`PinholeCamera`: OpenCV radial-tangential (k1, k2, p1, p2, k3).
- :class:`FisheyeCamera`: OpenCV Kannala-Brandt (k1..k4), valid beyond 90° off-axis.
- :class:`RayTableCamera`: the paper's "generic camera model", one ray per pixel from a ``.npy``.

Calibration files are versioned YAML/JSON (``format: genie-camera``, ``version: 1``), read with
:func:`load_camera`; a bad file raises :class:`CalibrationError` naming the offending field.

This module is the public face of the camera code, which lives one concept per module: the file
format and field reader (:mod:`~genie.geometry.camera_fields`), the interface
(:mod:`~genie.geometry.camera_model`), one module per lens model (:mod:`~genie.geometry.pinhole`,
:mod:`~genie.geometry.fisheye`, :mod:`~genie.geometry.ray_table`) and file loading
(:mod:`~genie.geometry.camera_files`).
"""

from genie.geometry.camera_fields import FORMAT_NAME, FORMAT_VERSION, CalibrationError, FieldReader
from genie.geometry.camera_files import load_camera
from genie.geometry.camera_model import CameraModel
from genie.geometry.fisheye import FisheyeCamera
from genie.geometry.pinhole import PinholeCamera
from genie.geometry.ray_table import RayTableCamera

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "CalibrationError",
    "CameraModel",
    "FieldReader",
    "FisheyeCamera",
    "PinholeCamera",
    "RayTableCamera",
    "load_camera",
]
