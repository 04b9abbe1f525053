"""Reading calibration files: which ``model`` name builds which class, and :func:`load_camera`.

The registry sits above all the models so that :meth:`CameraModel.from_dict` can dispatch to any of
them without the interface module importing its own subclasses.
"""

from __future__ import annotations

import json
from pathlib import Path

from genie.geometry.camera_fields import CalibrationError, _context
from genie.geometry.camera_model import CameraModel
from genie.geometry.fisheye import FisheyeCamera
from genie.geometry.pinhole import PinholeCamera
from genie.geometry.ray_table import RayTableCamera

_MODELS: dict[str, type[CameraModel]] = {
    PinholeCamera.model_name: PinholeCamera,
    FisheyeCamera.model_name: FisheyeCamera,
    RayTableCamera.model_name: RayTableCamera,
}


def load_camera(path: str | Path) -> CameraModel:
    """Read a calibration file (YAML or JSON) and build the model its ``model`` field names."""
    path = Path(path)
    text = path.read_text()
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            import yaml

            data = yaml.safe_load(text)
    except Exception as exc:  # json's ValueError or yaml.YAMLError (not a ValueError)
        raise CalibrationError(f"{_context(path)}: not valid YAML/JSON: {exc}") from exc
    return CameraModel.from_dict(data, base_dir=path.parent, source=path)
