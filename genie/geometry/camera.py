"""Camera models: pixel ↔ ray in the optical frame (+x right, +y down, +z forward).

Pixels are (u, v) with integer values at pixel centres (OpenCV convention), so the image covers
-0.5 ≤ u < W-0.5 and -0.5 ≤ v < H-0.5. Three models share one interface so the BEV and the
simulator never care which lens they have:

- :class:`PinholeCamera`: OpenCV radial-tangential (k1, k2, p1, p2, k3).
- :class:`FisheyeCamera`: OpenCV Kannala-Brandt (k1..k4), valid beyond 90° off-axis.
- :class:`RayTableCamera`: the paper's "generic camera model", one ray per pixel from a ``.npy``.

Calibration files are versioned YAML/JSON (``format: genie-camera``, ``version: 1``), read with
:func:`load_camera`; a bad file raises :class:`CalibrationError` naming the offending field.
"""

from __future__ import annotations

import abc
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import cv2
import numpy as np

if TYPE_CHECKING:
    from genie.geometry.mount import CameraMount

FORMAT_NAME = "genie-camera"
FORMAT_VERSION = 1


class CalibrationError(ValueError):
    """A calibration (or mount) description is missing a field or has a wrong one."""


# ---------------------------------------------------------------------------------------------------
# field reading with messages that name the field


class FieldReader:
    """Reads typed fields from a mapping; every error names the field and the file it came from."""

    def __init__(self, data: Any, context: str = "camera calibration", prefix: str = "") -> None:
        self.context = context
        self.prefix = prefix
        if not isinstance(data, Mapping):
            where = f"field '{prefix.rstrip('.')}'" if prefix else "the top level"
            raise CalibrationError(f"{context}: {where} must be a mapping, got {type(data).__name__}")
        self.data = data

    def error(self, name: str, problem: str) -> CalibrationError:
        return CalibrationError(f"{self.context}: field '{self.prefix}{name}' {problem}")

    def has(self, name: str) -> bool:
        return name in self.data and self.data[name] is not None

    def _raw(self, name: str) -> Any:
        if not self.has(name):
            raise self.error(name, "is missing")
        return self.data[name]

    def number(self, name: str, default: float | None = None, positive: bool = False) -> float:
        if default is not None and not self.has(name):
            return float(default)
        value = self._raw(name)
        if not _is_number(value):
            raise self.error(name, f"must be a number, got {_describe(value)}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(name, f"must be finite, got {value}")
        if positive and value <= 0:
            raise self.error(name, f"must be > 0, got {value}")
        return value

    def integer(self, name: str, positive: bool = True) -> int:
        value = self._raw(name)
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise self.error(name, f"must be an integer, got {_describe(value)}")
        if positive and value <= 0:
            raise self.error(name, f"must be > 0, got {value}")
        return int(value)

    def numbers(self, name: str, count: int) -> tuple[float, ...]:
        value = self._raw(name)
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if isinstance(value, str | bytes) or not isinstance(value, Sequence):
            raise self.error(name, f"must be {count} numbers, got {_describe(value)}")
        if len(value) != count:
            raise self.error(name, f"must be {count} numbers, got {len(value)}")
        for item in value:
            if not _is_number(item) or not math.isfinite(float(item)):
                raise self.error(name, f"must be {count} finite numbers, got {_describe(item)} in the list")
        return tuple(float(x) for x in value)

    def string(self, name: str) -> str:
        value = self._raw(name)
        if not isinstance(value, str):
            raise self.error(name, f"must be a string, got {_describe(value)}")
        return value


def _is_number(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, int | float | np.integer | np.floating)


def _describe(value: Any) -> str:
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{type(value).__name__} {text}"


def _context(source: str | Path | None) -> str:
    return f"camera calibration '{source}'" if source is not None else "camera calibration"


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
# pinhole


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


class PinholeCamera(_FocalCamera):
    """OpenCV radial-tangential pinhole camera, ``dist = (k1, k2, p1, p2, k3)``.

    The valid field of view stops where the radial polynomial stops growing (beyond it the model
    folds back and far-off points would land inside the image), and at 90° off-axis.
    """

    model_name = "pinhole"

    def __init__(
        self,
        width: int,
        height: int,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        dist: Sequence[float] = (0.0, 0.0, 0.0, 0.0, 0.0),
        **meta: Any,
    ) -> None:
        super().__init__(width, height, **meta)
        self._set_intrinsics(fx, fy, cx, cy)
        d = tuple(float(x) for x in np.asarray(dist, dtype=np.float64).ravel())
        if len(d) != 5 or not all(map(math.isfinite, d)):
            raise ValueError(f"dist must be 5 finite numbers (k1, k2, p1, p2, k3), got {dist!r}")
        self.dist = d
        k1, _, _, _, k3 = d
        # d(r·radial(r))/dr = 1 + 3k1 r² + 5k2 r⁴ + 7k3 r⁶ ; first zero in r² bounds the valid region
        self.max_r2 = _smallest_positive_root([1.0, 3.0 * k1, 5.0 * d[1], 7.0 * k3])

    def __repr__(self) -> str:
        return (
            f"PinholeCamera({self.width}x{self.height}, fx={self.fx:.3f}, fy={self.fy:.3f}, "
            f"cx={self.cx:.3f}, cy={self.cy:.3f}, dist={self.dist})"
        )

    def _distort(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """Normalized → distorted normalized coordinates and the 2×2 Jacobian (OpenCV's formula)."""
        k1, k2, p1, p2, k3 = self.dist
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        d_radial = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d radial / d r2
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        j11 = radial + 2.0 * x * x * d_radial + 2.0 * p1 * y + 6.0 * p2 * x
        j12 = 2.0 * x * y * d_radial + 2.0 * p1 * x + 2.0 * p2 * y
        j22 = radial + 2.0 * y * y * d_radial + 6.0 * p1 * y + 2.0 * p2 * x
        return xd, yd, j11, j12, j12, j22

    def unproject(self, pixels: np.ndarray) -> np.ndarray:
        pts, shape = _as_points(pixels, 2, "pixels")
        finite = np.isfinite(pts).all(axis=1)
        xd = (pts[:, 0] - self.cx) / self.fx
        yd = (pts[:, 1] - self.cy) / self.fy
        ok = finite.copy()
        if any(self.dist):
            x, y = np.where(finite, xd, 0.0), np.where(finite, yd, 0.0)
            if finite.any():
                src = pts[finite].reshape(-1, 1, 2)
                crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 10, 1e-10)
                und = cv2.undistortPointsIter(src, self.K, np.array(self.dist), None, None, crit).reshape(-1, 2)
                x[finite], y[finite] = und[:, 0], und[:, 1]
            # OpenCV's fixed-point iteration converges slowly (and short of 1e-6 px) under strong
            # distortion: polish its estimate with Newton on the exact forward model.
            with np.errstate(all="ignore"):
                for _ in range(8):
                    fx_, fy_, a, b, c, e = self._distort(x, y)
                    rx, ry = fx_ - xd, fy_ - yd
                    det = a * e - b * c
                    dx = (e * rx - b * ry) / det
                    dy = (a * ry - c * rx) / det
                    x, y = x - dx, y - dy
                    if np.nanmax(np.abs(dx) + np.abs(dy), initial=0.0) < 1e-13:
                        break
                fx_, fy_, *_ = self._distort(x, y)
                resid_px = np.hypot((fx_ - xd) * self.fx, (fy_ - yd) * self.fy)
                ok &= np.isfinite(x) & np.isfinite(y) & (resid_px < 1e-3) & (x * x + y * y < self.max_r2)
        else:
            x, y = xd, yd
        rays = _normalize(np.stack([x, y, np.ones_like(x)], axis=-1))
        rays[~ok] = np.nan
        return rays.reshape((*shape, 3))

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts, shape = _as_points(points_cam, 3, "points_cam")
        with np.errstate(all="ignore"):
            z = pts[:, 2]
            front = np.isfinite(pts).all(axis=1) & (z > 0)
            r2 = (pts[:, 0] ** 2 + pts[:, 1] ** 2) / np.where(front, z * z, 1.0)
            front &= r2 < self.max_r2
        safe = np.where(front[:, None], pts, np.array([0.0, 0.0, 1.0]))
        if len(safe):
            zero = np.zeros(3)
            pix, _ = cv2.projectPoints(safe.reshape(-1, 1, 3), zero, zero, self.K, np.array(self.dist))
            pix = pix.reshape(-1, 2).astype(np.float64)
        else:
            pix = np.zeros((0, 2))
        valid = front & _inside_image(pix, self.width, self.height)
        return pix.reshape((*shape, 2)), valid.reshape(shape)

    def scaled(self, width: int, height: int) -> PinholeCamera:
        return PinholeCamera(
            width,
            height,
            *self._scaled_intrinsics(width, height),
            self.dist,
            mount=self.mount,
            notes=self.notes,
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            **self._header(),
            **self._intrinsics_dict(),
            "dist": list(self.dist),
            **self._metadata(),
        }

    @classmethod
    def _from_fields(cls, reader: FieldReader, base_dir: Path, meta: dict[str, Any]) -> PinholeCamera:
        return cls(*cls._read_size_and_intrinsics(reader), reader.numbers("dist", 5), **meta)


# ---------------------------------------------------------------------------------------------------
# fisheye (Kannala-Brandt)


class FisheyeCamera(_FocalCamera):
    """OpenCV Kannala-Brandt fisheye: θ_d = θ(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸), r_px = f·θ_d.

    Works in angles, so rays beyond 90° off-axis (which ``cv2.fisheye`` cannot express) are fine.
    ``max_theta_rad`` defaults to where θ_d(θ) stops increasing (capped at π): up to there the
    model is one-to-one, so a point maps inside the image only if it really is seen there; the
    image rectangle itself is enforced by the in-image check.
    """

    model_name = "fisheye"

    def __init__(
        self,
        width: int,
        height: int,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        k: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
        max_theta_rad: float | None = None,
        **meta: Any,
    ) -> None:
        super().__init__(width, height, **meta)
        self._set_intrinsics(fx, fy, cx, cy)
        kk = tuple(float(x) for x in np.asarray(k, dtype=np.float64).ravel())
        if len(kk) != 4 or not all(map(math.isfinite, kk)):
            raise ValueError(f"k must be 4 finite numbers (k1..k4), got {k!r}")
        self.k = kk
        k1, k2, k3, k4 = kk
        monotonic = math.sqrt(_smallest_positive_root([1.0, 3 * k1, 5 * k2, 7 * k3, 9 * k4]))
        limit = min(monotonic, math.pi)
        self._max_theta_explicit = max_theta_rad is not None
        if max_theta_rad is None:
            self.max_theta_rad = limit
        else:
            if not (0 < max_theta_rad <= limit + 1e-12):
                raise ValueError(
                    f"max_theta_rad must be in (0, {limit:.4f}] (where the KB polynomial stays "
                    f"increasing), got {max_theta_rad}"
                )
            self.max_theta_rad = float(max_theta_rad)
        self.max_theta_d = float(self._theta_d(np.array(self.max_theta_rad)))

    def __repr__(self) -> str:
        return (
            f"FisheyeCamera({self.width}x{self.height}, fx={self.fx:.3f}, fy={self.fy:.3f}, "
            f"cx={self.cx:.3f}, cy={self.cy:.3f}, k={self.k}, max_theta_deg={math.degrees(self.max_theta_rad):.1f})"
        )

    def _theta_d(self, theta: np.ndarray) -> np.ndarray:
        k1, k2, k3, k4 = self.k
        t2 = theta * theta
        return theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))

    def _dtheta_d(self, theta: np.ndarray) -> np.ndarray:
        k1, k2, k3, k4 = self.k
        t2 = theta * theta
        return 1.0 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))

    def theta_from_theta_d(self, theta_d: np.ndarray) -> np.ndarray:
        """Invert θ_d(θ) on [0, max_theta]: safeguarded Newton (falls back to bisection); NaN beyond."""
        td = np.asarray(theta_d, dtype=np.float64)
        lo = np.zeros_like(td)
        hi = np.full_like(td, self.max_theta_rad)
        theta = np.clip(td, 0.0, self.max_theta_rad)
        with np.errstate(all="ignore"):
            for _ in range(60):
                f = self._theta_d(theta) - td
                lo = np.where(f < 0, theta, lo)
                hi = np.where(f > 0, theta, hi)
                step = theta - f / self._dtheta_d(theta)
                step = np.where(f == 0, theta, step)
                bad = ~((step >= lo) & (step <= hi))
                new = np.where(bad, 0.5 * (lo + hi), step)
                change = np.nanmax(np.abs(new - theta), initial=0.0)
                theta = new
                if change < 1e-15:
                    break
        return np.where((td >= 0) & (td <= self.max_theta_d), theta, np.nan)

    def unproject(self, pixels: np.ndarray) -> np.ndarray:
        pts, shape = _as_points(pixels, 2, "pixels")
        xd = (pts[:, 0] - self.cx) / self.fx
        yd = (pts[:, 1] - self.cy) / self.fy
        theta_d = np.hypot(xd, yd)
        theta = self.theta_from_theta_d(theta_d)
        with np.errstate(all="ignore"):
            s = np.where(theta_d > 0, np.sin(theta) / theta_d, 0.0)
        rays = np.stack([xd * s, yd * s, np.cos(theta)], axis=-1)
        rays[~np.isfinite(rays).all(axis=1)] = np.nan
        return rays.reshape((*shape, 3))

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts, shape = _as_points(points_cam, 3, "points_cam")
        x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
        rxy = np.hypot(x, y)
        theta = np.arctan2(rxy, z)
        theta_d = self._theta_d(theta)
        with np.errstate(all="ignore"):
            scale = np.where(rxy > 0, theta_d / rxy, 0.0)
            pix = np.stack([self.fx * x * scale + self.cx, self.fy * y * scale + self.cy], axis=-1)
            valid = np.isfinite(pts).all(axis=1) & ((rxy > 0) | (z > 0)) & (theta < self.max_theta_rad)
        valid &= _inside_image(pix, self.width, self.height)
        return pix.reshape((*shape, 2)), valid.reshape(shape)

    def scaled(self, width: int, height: int) -> FisheyeCamera:
        return FisheyeCamera(
            width,
            height,
            *self._scaled_intrinsics(width, height),
            self.k,
            self.max_theta_rad if self._max_theta_explicit else None,
            mount=self.mount,
            notes=self.notes,
        )

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            **self._header(),
            **self._intrinsics_dict(),
            "k": list(self.k),
        }
        if self._max_theta_explicit:
            out["max_theta_deg"] = math.degrees(self.max_theta_rad)
        out.update(self._metadata())
        return out

    @classmethod
    def _from_fields(cls, reader: FieldReader, base_dir: Path, meta: dict[str, Any]) -> FisheyeCamera:
        args = (*cls._read_size_and_intrinsics(reader), reader.numbers("k", 4))
        max_theta = None
        if reader.has("max_theta_deg"):
            max_theta = math.radians(reader.number("max_theta_deg", positive=True))
        try:
            return cls(*args, max_theta_rad=max_theta, **meta)
        except ValueError as exc:
            raise reader.error("max_theta_deg", str(exc)) from exc


# ---------------------------------------------------------------------------------------------------
# generic per-pixel ray table


class RayTableCamera(CameraModel):
    """The paper's generic camera model: one unit ray per pixel, bilinear between pixel centres.

    ``project`` inverts that bilinear surface: a KD-tree on the ray directions gives the nearest
    pixel, then Newton steps on the interpolated ray solve for the sub-pixel (u, v). Pixels whose
    table entry is NaN or zero have no ray.
    """

    model_name = "ray_table"
    #: a projected point counts as seen only if Newton's last correction was below this (pixels)
    CONVERGED_PX = 0.05

    def __init__(self, rays: np.ndarray, *, rays_file: str | None = None, **meta: Any) -> None:
        table = np.asarray(rays, dtype=np.float64)
        if table.ndim != 3 or table.shape[2] != 3 or table.shape[0] < 2 or table.shape[1] < 2:
            raise ValueError(f"rays must have shape (H, W, 3) with H, W ≥ 2, got {table.shape}")
        super().__init__(table.shape[1], table.shape[0], **meta)
        table = _normalize(table.copy())
        table.flags.writeable = False
        self._table = table
        self.rays_file = rays_file
        self._tree: Any = None
        self._tree_index: np.ndarray | None = None
        self._search_radius = math.inf

    def __repr__(self) -> str:
        return f"RayTableCamera({self.width}x{self.height}, rays_file={self.rays_file!r})"

    def rays(self) -> np.ndarray:
        return self._table

    def _bilinear(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Interpolated (unnormalized) ray and its derivatives in u and v; linear beyond the border."""
        t = self._table
        j0 = np.clip(np.floor(u), 0, self.width - 2).astype(np.intp)
        i0 = np.clip(np.floor(v), 0, self.height - 2).astype(np.intp)
        a = (u - j0)[:, None]
        b = (v - i0)[:, None]
        r00, r01, r10, r11 = t[i0, j0], t[i0, j0 + 1], t[i0 + 1, j0], t[i0 + 1, j0 + 1]
        ray = (1 - b) * ((1 - a) * r00 + a * r01) + b * ((1 - a) * r10 + a * r11)
        du = (1 - b) * (r01 - r00) + b * (r11 - r10)
        dv = (1 - a) * (r10 - r00) + a * (r11 - r01)
        return ray, du, dv

    def unproject(self, pixels: np.ndarray) -> np.ndarray:
        pts, shape = _as_points(pixels, 2, "pixels")
        inside = np.isfinite(pts).all(axis=1) & _inside_image(pts, self.width, self.height)
        u = np.where(inside, pts[:, 0], 0.0)
        v = np.where(inside, pts[:, 1], 0.0)
        ray, _, _ = self._bilinear(u, v)
        out = _normalize(ray)
        out[~inside] = np.nan
        return out.reshape((*shape, 3))

    def _kdtree(self) -> tuple[Any, np.ndarray]:
        if self._tree is None:
            from scipy.spatial import cKDTree

            flat = self._table.reshape(-1, 3)
            index = np.flatnonzero(np.isfinite(flat).all(axis=1))
            self._tree = cKDTree(flat[index])
            self._tree_index = index
            # directions farther than a few pixel steps from every ray are outside the table's view;
            # bounding the search makes those queries cheap (an unbounded one explores most of the tree)
            steps = [np.linalg.norm(np.diff(self._table, axis=ax), axis=-1) for ax in (0, 1)]
            self._search_radius = 4.0 * float(max(np.nanmax(s) for s in steps))
        assert self._tree_index is not None
        return self._tree, self._tree_index

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pts, shape = _as_points(points_cam, 3, "points_cam")
        n = len(pts)
        pix = np.full((n, 2), np.nan)
        valid = np.zeros(n, dtype=bool)
        d = _normalize(pts)
        ok = np.isfinite(d).all(axis=1)
        if ok.any():
            pix[ok], valid[ok] = self._project_dirs(d[ok])
        return pix.reshape((*shape, 2)), valid.reshape(shape)

    def _project_dirs(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        tree, index = self._kdtree()
        dist, nearest = tree.query(d, distance_upper_bound=self._search_radius, workers=-1)
        near = np.isfinite(dist)
        flat = index[np.where(near, nearest, 0)]
        u = (flat % self.width).astype(np.float64)
        v = (flat // self.width).astype(np.float64)
        # tangent basis (e1, e2) of each direction: the ray is parallel to d when r·e1 = r·e2 = 0
        helper = np.where((np.abs(d[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        e1 = _normalize(np.cross(helper, d))
        e2 = np.cross(d, e1)
        step_norm = np.full(len(d), np.inf)
        with np.errstate(all="ignore"):
            for _ in range(10):
                ray, du, dv = self._bilinear(u, v)
                f1, f2 = (ray * e1).sum(1), (ray * e2).sum(1)
                a, b = (du * e1).sum(1), (dv * e1).sum(1)
                c, e = (du * e2).sum(1), (dv * e2).sum(1)
                det = a * e - b * c
                su = -(e * f1 - b * f2) / det
                sv = -(a * f2 - c * f1) / det
                step_norm = np.hypot(su, sv)
                # limit steps so a point far outside the table cannot fly off to a spurious solution
                scale = np.minimum(1.0, 3.0 / np.where(step_norm > 0, step_norm, 1.0))
                u = u + su * scale
                v = v + sv * scale
                if np.nanmax(np.where(np.isfinite(step_norm), step_norm, 0.0), initial=0.0) < 1e-9:
                    break
            ray, _, _ = self._bilinear(u, v)
            facing = (ray * d).sum(1) > 0
        pix = np.stack([u, v], axis=-1)
        valid = (
            np.isfinite(pix).all(axis=1)
            & near
            & (step_norm < self.CONVERGED_PX)
            & facing
            & _inside_image(pix, self.width, self.height)
        )
        return pix, valid

    def scaled(self, width: int, height: int) -> RayTableCamera:
        """Resample the table at the new pixel centres (bilinear in the old table)."""
        sx, sy = self.width / width, self.height / height
        u, v = np.meshgrid((np.arange(width) + 0.5) * sx - 0.5, (np.arange(height) + 0.5) * sy - 0.5)
        rays = self.unproject(np.stack([u, v], axis=-1))
        return RayTableCamera(rays, mount=self.mount, notes=self.notes)

    def to_dict(self) -> dict[str, Any]:
        return {**self._header(), "rays_file": self.rays_file or "rays.npy", **self._metadata()}

    def _dict_for_save(self, path: Path) -> dict[str, Any]:
        """Write the table next to the calibration file (float32, ~1e-7 rad) and point to it."""
        rays_name = f"{path.stem}_rays.npy"
        np.save(path.parent / rays_name, self._table.astype(np.float32))
        self.rays_file = rays_name
        return self.to_dict()

    @classmethod
    def _from_fields(cls, reader: FieldReader, base_dir: Path, meta: dict[str, Any]) -> RayTableCamera:
        width, height = reader.integer("width"), reader.integer("height")
        name = reader.string("rays_file")
        rays_path = Path(name) if Path(name).is_absolute() else base_dir / name
        try:
            table = np.load(rays_path, allow_pickle=False)
        except FileNotFoundError as exc:
            raise reader.error("rays_file", f"points to '{rays_path}', which does not exist") from exc
        except (OSError, ValueError) as exc:
            raise reader.error("rays_file", f"points to '{rays_path}', which is not a .npy array: {exc}") from exc
        if table.shape != (height, width, 3):
            raise reader.error("rays_file", f"holds an array of shape {table.shape}, expected ({height}, {width}, 3)")
        if not np.issubdtype(table.dtype, np.floating):
            raise reader.error("rays_file", f"must hold floating-point rays, got dtype {table.dtype}")
        return cls(table, rays_file=name, **meta)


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
