"""genie.geometry.geo against published geodesy reference values, plus round trips and conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from genie.geometry import geo


def dms(deg: float, minutes: float, seconds: float) -> float:
    sign = -1.0 if deg < 0 else 1.0
    return sign * (abs(deg) + minutes / 60.0 + seconds / 3600.0)


# Flinders Peak → Buninyong, the classic test line in Vincenty (1975), Survey Review 23(176), as worked in
# Geoscience Australia's GDA Technical Manual ("Vincenty's inverse"): s = 54 972.271 m,
# α12 = 306°52'05.37", α21 = 127°10'25.07" (GRS80; WGS84 differs by far less than the tolerances here).
FLINDERS = (dms(-37, 57, 3.72030), dms(144, 25, 29.52440))
BUNINYONG = (dms(-37, 39, 10.15610), dms(143, 55, 35.38390))


def test_flinders_peak_to_buninyong_distance_and_azimuths() -> None:
    d = geo.distance_m(*FLINDERS, *BUNINYONG)
    assert d == pytest.approx(54_972.271, abs=1e-3)
    assert geo.bearing_deg(*FLINDERS, *BUNINYONG) == pytest.approx(dms(306, 52, 5.37), abs=0.01 / 3600)
    # Reverse azimuth α21 is the forward azimuth of the reverse line.
    assert geo.bearing_deg(*BUNINYONG, *FLINDERS) == pytest.approx(dms(127, 10, 25.07), abs=0.01 / 3600)


def test_flinders_peak_direct_problem_reaches_buninyong() -> None:
    # Same GA worked example, direct form: from Flinders Peak, 54 972.271 m at 306°52'05.37".
    lat, lon = geo.destination(*FLINDERS, dms(306, 52, 5.37), 54_972.271)
    assert geo.distance_m(lat, lon, *BUNINYONG) < 0.01


def test_karney_table2_direct_problem() -> None:
    # Karney (2013), "Algorithms for geodesics", J. Geodesy 87:43-55, Table 2 (WGS84):
    # φ1 = 40°, α1 = 30°, s12 = 10 000 km → φ2 = 41.79331020506°, λ12 = 137.84490004377°.
    lat, lon = geo.destination(40.0, 0.0, 30.0, 10_000_000.0)
    assert lat == pytest.approx(41.79331020506, abs=1e-9)
    assert lon == pytest.approx(137.84490004377, abs=1e-9)


def test_karney_table3_short_line_inverse() -> None:
    # Karney (2013) Table 3, a 5 m line (the scale a rover lives at): φ1 = −30.12345°, φ2 = −30.12344°,
    # λ12 = 0.00005° → s12 = 4.944208 m, α1 = 77.043533°.
    d = geo.distance_m(-30.12345, 0.0, -30.12344, 0.00005)
    assert d == pytest.approx(4.944208, abs=1e-6)
    assert geo.bearing_deg(-30.12345, 0.0, -30.12344, 0.00005) == pytest.approx(77.043533, abs=1e-5)


def test_geographiclib_jfk_to_lhr() -> None:
    # GeographicLib documentation example (Geodesic.Inverse, JFK → LHR on WGS84):
    # s12 = 5 551 759.400 m, azi1 = 51.198883°.
    assert geo.distance_m(40.6, -73.8, 51.6, -0.5) == pytest.approx(5_551_759.400, abs=1e-3)
    assert geo.bearing_deg(40.6, -73.8, 51.6, -0.5) == pytest.approx(51.198883, abs=1e-6)


def test_matlab_zermatt_matterhorn_enu() -> None:
    # MathWorks Mapping Toolbox geodetic2enu example (WGS84): origin Zermatt (46.017, 7.750, 1673 m),
    # Matterhorn (45.976, 7.658, 4531 m) → xEast = −7134.8, yNorth = −4556.3, zUp = 2852.4 m (shortG).
    frame = geo.LocalFrame(46.017, 7.750, 1673.0)
    e, n, u = frame.to_enu3(45.976, 7.658, 4531.0)
    assert e == pytest.approx(-7134.8, abs=0.05)
    assert n == pytest.approx(-4556.3, abs=0.05)
    assert u == pytest.approx(2852.4, abs=0.05)
    lat, lon, alt = frame.to_geodetic(e, n, u)
    assert (lat, lon, alt) == pytest.approx((45.976, 7.658, 4531.0), abs=1e-7)


def test_local_frame_round_trip_vectorised() -> None:
    frame = geo.LocalFrame(51.5007, -0.1246)
    rng = np.random.default_rng(0)
    e = rng.uniform(-2000, 2000, size=(4, 5))
    n = rng.uniform(-2000, 2000, size=(4, 5))
    lat, lon = frame.to_latlon(e, n)
    assert isinstance(lat, np.ndarray) and lat.shape == (4, 5)
    e2, n2 = frame.to_enu(lat, lon)
    np.testing.assert_allclose(e2, e, atol=1e-3)
    np.testing.assert_allclose(n2, n, atol=1e-3)


def test_local_frame_metric_agrees_with_geodesic() -> None:
    # A 100 m east step in ENU is (to mm) 100 m of geodesic distance at azimuth 90°.
    frame = geo.LocalFrame(-33.8568, 151.2153)
    lat, lon = frame.to_latlon(100.0, 0.0)
    assert geo.distance_m(frame.lat0_deg, frame.lon0_deg, lat, lon) == pytest.approx(100.0, abs=2e-3)
    assert geo.bearing_deg(frame.lat0_deg, frame.lon0_deg, lat, lon) == pytest.approx(90.0, abs=1e-3)
    # Scalars in → floats out.
    assert isinstance(lat, float) and isinstance(lon, float)


def test_destination_round_trip_and_broadcasting() -> None:
    brg = np.array([0.0, 45.0, 135.0, 225.0, 359.0])
    lat, lon = geo.destination(47.0, 8.0, brg, 50.0)
    assert lat.shape == (5,)
    np.testing.assert_allclose(geo.distance_m(47.0, 8.0, lat, lon), 50.0, atol=1e-6)
    back = geo.bearing_deg(47.0, 8.0, lat, lon)
    np.testing.assert_allclose(np.radians(geo.angle_diff(np.radians(back), np.radians(brg))), 0, atol=1e-9)
    # Negative distance walks backwards.
    lat_b, lon_b = geo.destination(47.0, 8.0, 0.0, -20.0)
    assert lat_b < 47.0
    assert geo.bearing_deg(47.0, 8.0, lat_b, lon_b) == pytest.approx(180.0, abs=1e-6)


def test_destination_longitude_is_wrapped() -> None:
    _, lon = geo.destination(0.0, 179.9999, 90.0, 1000.0)
    assert -180.0 <= lon < 180.0
    assert lon < 0.0


def test_coincident_points() -> None:
    assert geo.distance_m(10.0, 20.0, 10.0, 20.0) == 0.0
    assert geo.bearing_deg(10.0, 20.0, 10.0, 20.0) == 0.0


@pytest.mark.parametrize(
    ("compass", "yaw"),
    [
        (0.0, math.pi / 2),  # north
        (90.0, 0.0),  # east
        (180.0, -math.pi / 2),  # south
        (270.0, math.pi),  # west: +π by the (−π, π] convention
        (45.0, math.pi / 4),  # north-east
        (360.0, math.pi / 2),
        (-90.0, math.pi),
    ],
)
def test_compass_to_yaw(compass: float, yaw: float) -> None:
    assert geo.compass_deg_to_yaw(compass) == pytest.approx(yaw, abs=1e-12)


def test_yaw_to_compass_round_trip() -> None:
    c = np.linspace(0.0, 359.5, 720)
    back = geo.yaw_to_compass_deg(geo.compass_deg_to_yaw(c))
    np.testing.assert_allclose(back, c, atol=1e-9)
    assert geo.yaw_to_compass_deg(math.pi / 2) == pytest.approx(0.0, abs=1e-12)
    assert geo.yaw_to_compass_deg(-math.pi) == pytest.approx(270.0)
    assert geo.yaw_to_compass_deg(0.0) == pytest.approx(90.0)


def test_wrap_pi() -> None:
    assert geo.wrap_pi(math.pi) == pytest.approx(math.pi)
    assert geo.wrap_pi(-math.pi) == pytest.approx(math.pi)
    assert geo.wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert geo.wrap_pi(10 * math.pi + 0.1) == pytest.approx(0.1)
    out = geo.wrap_pi(np.linspace(-20, 20, 1001))
    assert np.all(out > -math.pi) and np.all(out <= math.pi)
    assert geo.angle_diff(math.radians(350), math.radians(10)) == pytest.approx(math.radians(-20))
    assert geo.wrap_360(-0.0) == 0.0 and geo.wrap_360(-1e-20) < 360.0


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: geo.distance_m(91.0, 0.0, 0.0, 0.0), "lat1"),
        (lambda: geo.distance_m(0.0, 0.0, -90.5, 0.0), "lat2"),
        (lambda: geo.distance_m(0.0, float("nan"), 0.0, 0.0), "lon1"),
        (lambda: geo.bearing_deg(0.0, 0.0, np.array([0.0, np.nan]), 0.0), "lat2"),
        (lambda: geo.destination(100.0, 0.0, 0.0, 1.0), "lat_deg"),
        (lambda: geo.destination(0.0, 0.0, float("inf"), 1.0), "bearing_deg"),
        (lambda: geo.destination(0.0, 0.0, 0.0, float("nan")), "distance_m"),
        (lambda: geo.LocalFrame(95.0, 0.0), "lat0_deg"),
        (lambda: geo.LocalFrame(0.0, float("nan")), "lon0_deg"),
        (lambda: geo.LocalFrame(0.0, 0.0).to_enu(-91.0, 0.0), "lat_deg"),
        (lambda: geo.LocalFrame(0.0, 0.0).to_latlon(float("nan"), 0.0), "east_m"),
        (lambda: geo.compass_deg_to_yaw(float("nan")), "compass_deg"),
        (lambda: geo.wrap_pi("abc"), "angle_rad"),
    ],
)
def test_bad_input_names_the_argument(call, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        call()
