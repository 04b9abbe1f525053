"""The :class:`CameraModel` interface every lens model implements, and what the models share.

The BEV and the simulator only see this interface, so a new lens model is one subclass. The
array helpers and :class:`_FocalCamera` (the fx, fy, cx, cy that pinhole and fisheye both carry)
live here so that each model's module holds only its own projection math.
"""

from __future__ import annotations

import abc
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from genie.geometry.camera_fields import FORMAT_NAME, FORMAT_VERSION, FieldReader, _context

if TYPE_CHECKING:
    from genie.geometry.mount import CameraMount


# ---------------------------------------------------------------------------------------------------
# helpers shared by the models


def _as_points(points: np.ndarray, last: int, what: str) -> tuple[np.ndarray, tuple[int, ...]]:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != last:
        raise ValueError(f"{what} must have shape (..., {last}), got {arr.shape}")
    return arr.reshape(-1, last), arr.shape[:-1]


def _inside_image(pixels: np.ndarray, width: int, height: int) -> np.ndarray:
    u, v = pixels[..., 0], pixels[..., 1]
    with np.errstate(invalid="ignore"):
        return (u >= -0.5) & (u < width - 0.5) & (v >= -0.5) & (v < height - 0.5)


def _normalize(vectors: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
        out = vectors / norm
    out[~np.isfinite(out).all(axis=-1) | (norm[..., 0] == 0)] = np.nan
    return out


def _smallest_positive_root(coeffs_low_first: Sequence[float]) -> float:
    """Smallest real root > 0 of a polynomial given lowest power first; inf when there is none."""
    c = np.trim_zeros(np.asarray(coeffs_low_first, dtype=np.float64), "b")
    if c.size <= 1:
        return math.inf
    roots = np.roots(c[::-1])
    real = roots[np.abs(roots.imag) <= 1e-12 * np.maximum(1.0, np.abs(roots.real))].real
    real = real[real > 0]
    return float(real.min()) if real.size else math.inf


def _plain(value: Any) -> Any:
    """numpy scalars → Python numbers so YAML/JSON dumps stay readable."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


# ---------------------------------------------------------------------------------------------------
# the interface


class CameraModel(abc.ABC):
    """Maps pixels to unit rays and camera-frame points to pixels.

    ``mount``, ``reprojection_error_px`` and ``notes`` are optional metadata carried by a
    calibration file; they do not change the optics. Treat the optical parameters as fixed after
    construction (``rays()`` and validity limits are cached): use ``scaled`` or build a new one.
    """

    model_name: ClassVar[str]
    width: int
    height: int

    def __init__(
        self,
        width: int,
        height: int,
        *,
        mount: CameraMount | None = None,
        reprojection_error_px: float | None = None,
        notes: str | None = None,
    ) -> None:
        if isinstance(width, bool) or not isinstance(width, int | np.integer) or width <= 0:
            raise ValueError(f"width must be a positive integer, got {width!r}")
        if isinstance(height, bool) or not isinstance(height, int | np.integer) or height <= 0:
            raise ValueError(f"height must be a positive integer, got {height!r}")
        self.width = int(width)
        self.height = int(height)
        self.mount = mount
        self.reprojection_error_px = None if reprojection_error_px is None else float(reprojection_error_px)
        self.notes = notes
        self._rays: np.ndarray | None = None

    @property
    def image_size(self) -> tuple[int, int]:
        """(width, height), the order OpenCV takes sizes in."""
        return (self.width, self.height)

    # -- geometry ------------------------------------------------------------------------------------

    @abc.abstractmethod
    def unproject(self, pixels: np.ndarray) -> np.ndarray:
        """(..., 2) pixels [u, v] → (..., 3) float64 unit rays; NaN where a pixel has no valid ray."""

    @abc.abstractmethod
    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(..., 3) optical-frame points → (pixels (..., 2) float64, valid (...,) bool).

        ``valid`` means the point is inside the model's field of view and its pixel inside the image.
        """

    def pixel_grid(self) -> np.ndarray:
        """(H, W, 2) float64 [u, v] of every pixel centre."""
        u, v = np.meshgrid(np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64))
        return np.stack([u, v], axis=-1)

    def rays(self) -> np.ndarray:
        """(H, W, 3) unit rays of every pixel centre, computed once (the BEV asks every frame)."""
        if self._rays is None:
            rays = np.ascontiguousarray(self.unproject(self.pixel_grid()), dtype=np.float64)
            rays.flags.writeable = False
            self._rays = rays
        return self._rays

    @abc.abstractmethod
    def scaled(self, width: int, height: int) -> CameraModel:
        """The same optics seen through an image resized to ``width``×``height``."""

    # -- files ---------------------------------------------------------------------------------------

    def _header(self) -> dict[str, Any]:
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "model": self.model_name,
            "width": self.width,
            "height": self.height,
        }

    def _metadata(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        if self.mount is not None:
            out["mount"] = self.mount.to_dict()
        if self.reprojection_error_px is not None:
            out["reprojection_error_px"] = self.reprojection_error_px
        if self.notes:
            out["notes"] = self.notes
        return out

    @abc.abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """The calibration file content (version 1) as plain Python types."""

    @classmethod
    def from_dict(
        cls, d: Mapping[str, Any], base_dir: str | Path | None = None, *, source: str | Path | None = None
    ) -> CameraModel:
        """Build a camera from a calibration mapping, dispatching on its ``model`` field.

        ``base_dir`` resolves relative paths (``rays_file``); ``source`` only labels error messages.
        Called on a subclass, the file's model must be that subclass's.
        """
        reader = FieldReader(d, _context(source))
        fmt = reader.string("format")
        if fmt != FORMAT_NAME:
            raise reader.error("format", f"must be {FORMAT_NAME!r}, got {fmt!r}")
        version = reader.integer("version")
        if version != FORMAT_VERSION:
            raise reader.error("version", f"is {version}; this build reads version {FORMAT_VERSION} only")
        # the registry names the subclasses, which import this module: look it up at call time
        from genie.geometry.camera_files import _MODELS

        model = reader.string("model")
        if model not in _MODELS:
            raise reader.error("model", f"must be one of {sorted(_MODELS)}, got {model!r}")
        target = _MODELS[model]
        if cls is not CameraModel and not issubclass(target, cls):
            raise reader.error("model", f"is {model!r}, expected {cls.model_name!r}")
        meta: dict[str, Any] = {}
        if reader.has("mount"):
            from genie.geometry.mount import CameraMount

            meta["mount"] = CameraMount.from_dict(reader.data["mount"], context=reader.context, prefix="mount.")
        if reader.has("reprojection_error_px"):
            meta["reprojection_error_px"] = reader.number("reprojection_error_px")
        if reader.has("notes"):
            meta["notes"] = reader.string("notes")
        base = Path(base_dir) if base_dir is not None else Path.cwd()
        return target._from_fields(reader, base, meta)

    @classmethod
    @abc.abstractmethod
    def _from_fields(cls, reader: FieldReader, base_dir: Path, meta: dict[str, Any]) -> CameraModel: ...

    def save(self, path: str | Path) -> Path:
        """Write the calibration file: YAML for .yaml/.yml, JSON for .json."""
        path = Path(path)
        fmt = _file_format(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        data = _plain(self._dict_for_save(path))
        if fmt == "json":
            path.write_text(json.dumps(data, indent=2) + "\n")
        else:
            import yaml

            path.write_text(yaml.safe_dump(data, sort_keys=False))
        return path

    def _dict_for_save(self, path: Path) -> dict[str, Any]:
        return self.to_dict()


def _file_format(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return "yaml"
    if suffix == ".json":
        return "json"
    raise ValueError(f"camera calibration '{path}': unknown file type {suffix!r}; use .yaml, .yml or .json")


# ---------------------------------------------------------------------------------------------------
# what pinhole and fisheye share


class _FocalCamera(CameraModel):
    """What pinhole and fisheye share: focal lengths and principal point (fx, fy, cx, cy), checked,
    as a K matrix, in calibration files, and scaled for a resized image."""

    fx: float
    fy: float
    cx: float
    cy: float

    def _set_intrinsics(self, fx: float, fy: float, cx: float, cy: float) -> None:
        self.fx, self.fy, self.cx, self.cy = (float(x) for x in (fx, fy, cx, cy))
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"fx and fy must be > 0, got {fx}, {fy}")
        if not all(map(math.isfinite, (self.cx, self.cy))):
            raise ValueError(f"cx and cy must be finite, got {cx}, {cy}")

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def _scaled_intrinsics(self, width: int, height: int) -> tuple[float, float, float, float]:
        """fx, fy, cx, cy of the same optics seen through an image resized to ``width``×``height``
        (pixel centres at integers, so the principal point scales about the pixel corner)."""
        sx, sy = width / self.width, height / self.height
        return self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5

    def _intrinsics_dict(self) -> dict[str, float]:
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy}

    @staticmethod
    def _read_size_and_intrinsics(reader: FieldReader) -> tuple[int, int, float, float, float, float]:
        return (
            reader.integer("width"),
            reader.integer("height"),
            reader.number("fx", positive=True),
            reader.number("fy", positive=True),
            reader.number("cx"),
            reader.number("cy"),
        )
