"""WGS84 ⇄ local ENU frame, geodesics and heading conventions.

Missions give checkpoints as WGS84 lat/lon and the SDK reports a compass heading; everything metric
inside the navigator (distances to checkpoints, goal vectors for the planner, the simulator's world)
lives in a local east-north-up tangent frame and uses yaw in radians (0 = east, counter-clockwise
positive). This module is the one place where those conversions happen, so that the degree/radian and
compass/yaw conventions cannot drift apart between callers.

The geodesy itself is pymap3d's (ECEF-based ENU and Vincenty's inverse/direct solutions); this module
adds input validation, numpy broadcasting and the conventions above. Vincenty's method is accurate to
well below a millimetre for the distances a rover meets; it converges slowly for nearly antipodal
points, which never occur here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
import pymap3d
from pymap3d import vincenty

#: A scalar or an array of any shape; functions return a float for scalar input, an ndarray otherwise.
ArrayLike: TypeAlias = float | int | np.ndarray | list | tuple
FloatOrArray: TypeAlias = float | np.ndarray

_WGS84 = pymap3d.Ellipsoid.from_name("wgs84")


# ----------------------------------------------------------------------------------------------
# validation helpers: every public function names the offending argument in its ValueError
# ----------------------------------------------------------------------------------------------


def _as_float_array(name: str, value: ArrayLike) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {value!r}") from exc
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN/inf), got {value!r}")
    return arr


def _check_lat(name: str, value: ArrayLike) -> np.ndarray:
    arr = _as_float_array(name, value)
    if np.any(np.abs(arr) > 90.0):
        raise ValueError(f"{name} must be within [-90, 90] degrees, got {value!r}")
    return arr


def _out(arr: np.ndarray) -> FloatOrArray:
    """Scalar in → float out, so callers doing plain arithmetic don't get 0-d arrays."""
    arr = np.asarray(arr, dtype=np.float64)
    return float(arr) if arr.ndim == 0 else arr


def _wrap_lon(lon_deg: np.ndarray) -> np.ndarray:
    """Longitude into [-180, 180)."""
    return (np.asarray(lon_deg) + 180.0) % 360.0 - 180.0


# ----------------------------------------------------------------------------------------------
# angles
# ----------------------------------------------------------------------------------------------


def wrap_pi(angle_rad: ArrayLike) -> FloatOrArray:
    """Wrap an angle to (-π, π].

    The half-open side is chosen so that due west (compass 270°) is yaw +π, not −π.
    """
    a = _as_float_array("angle_rad", angle_rad)
    return _out(math.pi - np.mod(math.pi - a, 2.0 * math.pi))


def wrap_360(angle_deg: ArrayLike) -> FloatOrArray:
    """Wrap degrees to [0, 360), the range compass headings and azimuths use."""
    a = _as_float_array("angle_deg", angle_deg)
    out = np.mod(a, 360.0)
    # np.mod can return exactly 360.0 for tiny negative inputs; keep the range half-open.
    out = np.where(out >= 360.0, 0.0, out)
    return _out(out)


def angle_diff(a_rad: ArrayLike, b_rad: ArrayLike) -> FloatOrArray:
    """Signed smallest difference a − b in (-π, π]; what heading controllers need."""
    a = _as_float_array("a_rad", a_rad)
    b = _as_float_array("b_rad", b_rad)
    return wrap_pi(a - b)


def compass_deg_to_yaw(compass_deg: ArrayLike) -> FloatOrArray:
    """Compass degrees (from north, clockwise) → ENU yaw radians (0 = east, CCW positive), in (-π, π]."""
    c = _as_float_array("compass_deg", compass_deg)
    return wrap_pi(math.pi / 2.0 - np.radians(c))


def yaw_to_compass_deg(yaw_rad: ArrayLike) -> FloatOrArray:
    """ENU yaw radians → compass degrees in [0, 360)."""
    y = _as_float_array("yaw_rad", yaw_rad)
    return wrap_360(90.0 - np.degrees(y))


# ----------------------------------------------------------------------------------------------
# geodesics on the WGS84 ellipsoid
# ----------------------------------------------------------------------------------------------


def _inverse(lat1: ArrayLike, lon1: ArrayLike, lat2: ArrayLike, lon2: ArrayLike) -> tuple[np.ndarray, ...]:
    a1 = _check_lat("lat1", lat1)
    o1 = _as_float_array("lon1", lon1)
    a2 = _check_lat("lat2", lat2)
    o2 = _as_float_array("lon2", lon2)
    a1, o1, a2, o2 = np.broadcast_arrays(a1, o1, a2, o2)
    shape = a1.shape
    # pymap3d's vectorised Vincenty wants same-size 1-D arrays and edits some of them in place: copy.
    dist, az = vincenty.vdist(a1.ravel().copy(), o1.ravel().copy(), a2.ravel().copy(), o2.ravel().copy(), ell=_WGS84)
    return np.asarray(dist, dtype=np.float64).reshape(shape), np.asarray(az, dtype=np.float64).reshape(shape)


def distance_m(lat1: ArrayLike, lon1: ArrayLike, lat2: ArrayLike, lon2: ArrayLike) -> FloatOrArray:
    """Geodesic (ellipsoidal) distance in metres between two WGS84 points; broadcasts."""
    dist, _ = _inverse(lat1, lon1, lat2, lon2)
    return _out(dist)


def bearing_deg(lat1: ArrayLike, lon1: ArrayLike, lat2: ArrayLike, lon2: ArrayLike) -> FloatOrArray:
    """Initial geodesic azimuth from point 1 to point 2, compass degrees in [0, 360).

    Coincident points have no direction; they return 0 (north) rather than NaN so that callers
    sitting exactly on a checkpoint don't propagate NaN into a controller.
    """
    dist, az = _inverse(lat1, lon1, lat2, lon2)
    az = np.where(dist > 0.0, az, 0.0)
    return wrap_360(az)


def destination(
    lat_deg: ArrayLike, lon_deg: ArrayLike, bearing_deg: ArrayLike, distance_m: ArrayLike
) -> tuple[FloatOrArray, FloatOrArray]:
    """Point reached after ``distance_m`` along the geodesic leaving at compass ``bearing_deg``.

    A negative distance walks backwards (bearing + 180°), which is what "the point behind me" means.
    Returns (lat, lon) with lon in [-180, 180).
    """
    lat = _check_lat("lat_deg", lat_deg)
    lon = _as_float_array("lon_deg", lon_deg)
    brg = _as_float_array("bearing_deg", bearing_deg)
    dist = _as_float_array("distance_m", distance_m)
    lat, lon, brg, dist = np.broadcast_arrays(lat, lon, brg, dist)
    shape = lat.shape
    brg = np.where(dist < 0.0, brg + 180.0, brg)
    dist = np.abs(dist)
    lat2, lon2 = vincenty.vreckon(
        lat.ravel().copy(), lon.ravel().copy(), dist.ravel().copy(), np.mod(brg.ravel(), 360.0), ell=_WGS84
    )
    lat2 = np.asarray(lat2, dtype=np.float64).reshape(shape)
    lon2 = _wrap_lon(np.asarray(lon2, dtype=np.float64).reshape(shape))
    return _out(lat2), _out(lon2)


# ----------------------------------------------------------------------------------------------
# local tangent frame
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LocalFrame:
    """A local east-north-up tangent frame about a WGS84 origin (e.g. a mission's start point).

    ``to_enu`` drops "up": the navigator works on the ground plane; use ``to_enu3`` when height matters.
    """

    lat0_deg: float
    lon0_deg: float
    alt0_m: float = 0.0

    def __post_init__(self) -> None:
        lat0 = _check_lat("lat0_deg", self.lat0_deg)
        lon0 = _as_float_array("lon0_deg", self.lon0_deg)
        alt0 = _as_float_array("alt0_m", self.alt0_m)
        for name, arr in (("lat0_deg", lat0), ("lon0_deg", lon0), ("alt0_m", alt0)):
            if arr.ndim != 0:
                raise ValueError(f"{name} must be a scalar, got shape {arr.shape}")
        # Store plain floats so the frame is hashable and prints cleanly.
        object.__setattr__(self, "lat0_deg", float(lat0))
        object.__setattr__(self, "lon0_deg", float(lon0))
        object.__setattr__(self, "alt0_m", float(alt0))

    def to_enu3(
        self, lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike | None = None
    ) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
        """WGS84 → (east, north, up) metres. ``alt_m`` defaults to the origin's altitude."""
        lat = _check_lat("lat_deg", lat_deg)
        lon = _as_float_array("lon_deg", lon_deg)
        alt = np.asarray(self.alt0_m) if alt_m is None else _as_float_array("alt_m", alt_m)
        lat, lon, alt = np.broadcast_arrays(lat, lon, alt)
        e, n, u = pymap3d.geodetic2enu(lat, lon, alt, self.lat0_deg, self.lon0_deg, self.alt0_m, ell=_WGS84)
        return _out(e), _out(n), _out(u)

    def to_enu(self, lat_deg: ArrayLike, lon_deg: ArrayLike) -> tuple[FloatOrArray, FloatOrArray]:
        """WGS84 → (east, north) metres on the ground plane of this frame."""
        e, n, _ = self.to_enu3(lat_deg, lon_deg)
        return e, n

    def to_geodetic(
        self, east_m: ArrayLike, north_m: ArrayLike, up_m: ArrayLike = 0.0
    ) -> tuple[FloatOrArray, FloatOrArray, FloatOrArray]:
        """(east, north, up) metres → (lat, lon, alt); lon in [-180, 180)."""
        e = _as_float_array("east_m", east_m)
        n = _as_float_array("north_m", north_m)
        u = _as_float_array("up_m", up_m)
        e, n, u = np.broadcast_arrays(e, n, u)
        lat, lon, alt = pymap3d.enu2geodetic(e, n, u, self.lat0_deg, self.lon0_deg, self.alt0_m, ell=_WGS84)
        return _out(np.asarray(lat)), _out(_wrap_lon(np.asarray(lon))), _out(np.asarray(alt))

    def to_latlon(self, east_m: ArrayLike, north_m: ArrayLike) -> tuple[FloatOrArray, FloatOrArray]:
        """(east, north) metres → (lat, lon) degrees; the inverse of :meth:`to_enu`.

        The point is placed on the tangent plane (up = 0). Over a few kilometres the plane lies
        centimetres to metres above the ellipsoid, but that offset is along the local vertical and
        moves lat/lon by far less than a millimetre.
        """
        lat, lon, _ = self.to_geodetic(east_m, north_m, 0.0)
        return lat, lon
