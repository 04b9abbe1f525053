"""Mission writers: ``read(write(mission))`` gives the same checkpoints in every format — order, latitude and
longitude exactly, names and radii where the format carries them — and the mission fields the format holds."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from missions import FORMATS, Mission, MissionCheckpoint, detect_format, load_mission, parse_mission, write_mission
from missions.model import MAX_CHECKPOINTS
from missions.writers import CONTENT_TYPES, EXTENSIONS, export_filename

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
#: what each format carries besides latitude / longitude / order
CARRIES = {
    "sdk-json": {"cp_name", "id"},
    "gpx": {"cp_name", "radius", "mission_name"},
    "qgc-plan": {"radius", "id"},
    "csv": {"cp_name", "radius"},
    "yaml": {"cp_name", "radius", "mission_name", "id", "rules", "fields"},
}


def _mission(cps: list[tuple[float, float, str, float | None]], **kw) -> Mission:
    return Mission(
        name=kw.pop("name", "Test mission"),
        checkpoints=[
            MissionCheckpoint(i, lat, lon, name=name, radius_m=r) for i, (lat, lon, name, r) in enumerate(cps, 1)
        ],
        **kw,
    )


def _round_trip(m: Mission, fmt: str, source: str = "exported") -> Mission:
    text = write_mission(m, fmt)
    back = parse_mission(text, fmt, source + EXTENSIONS[fmt])
    assert back.format == fmt
    return back


def _assert_same(m: Mission, back: Mission, fmt: str, expect_names: list[str] | None = None) -> None:
    carries = CARRIES[fmt]
    assert len(back.checkpoints) == len(m.checkpoints)
    assert [c.sequence for c in back.checkpoints] == list(range(1, len(m.checkpoints) + 1))
    for a, b in zip(m.checkpoints, back.checkpoints, strict=True):
        assert b.latitude == a.latitude and b.longitude == a.longitude, (fmt, a, b)
        if "radius" in carries:
            assert back.radius_for(b) == m.radius_for(a), (fmt, a, b)
        else:  # the reader's assumption: the mission default
            assert b.radius_m is None and back.radius_for(b) == 15.0
    names = expect_names if expect_names is not None else [c.name for c in m.checkpoints]
    if "cp_name" in carries:
        assert [c.name for c in back.checkpoints] == names, fmt
    else:
        assert all(c.name == "" for c in back.checkpoints)
    if "id" in carries:
        ids = [c.id for c in m.checkpoints]
        if fmt == "qgc-plan" and None in ids:  # doJumpId must be unique: 1..n unless every checkpoint has an id
            ids = list(range(1, len(ids) + 1))
        assert [c.id for c in back.checkpoints] == ids
    if "mission_name" in carries:
        assert back.name == m.name.strip()
    else:
        assert back.name == "exported"  # the file's stem
    if "rules" in carries:
        assert back.rules == m.rules
    else:
        assert back.rules == "erc"
    if "fields" in carries:
        for key in ("description", "radius_m", "points", "time_limit_s", "scenario"):
            assert getattr(back, key) == getattr(m, key), key


@pytest.mark.parametrize("fmt", FORMATS)
def test_the_campus_example_round_trips(fmt):
    m = load_mission(EXAMPLES / "campus_loop.yaml")
    _assert_same(m, _round_trip(m, fmt), fmt)


@pytest.mark.parametrize("fmt", FORMATS)
def test_one_checkpoint(fmt):
    m = _mission([(51.5, -0.17, "only", 7.5)])
    _assert_same(m, _round_trip(m, fmt), fmt)


@pytest.mark.parametrize("fmt", FORMATS)
def test_the_most_checkpoints_a_mission_may_have(fmt):
    cps = [(-33.9 + i * 1e-5, 151.2 - i * 3e-6, f"P{i}", 3.0 + (i % 7)) for i in range(MAX_CHECKPOINTS)]
    m = _mission(cps, name="long route")
    back = _round_trip(m, fmt)
    _assert_same(m, back, fmt)


@pytest.mark.parametrize("fmt", FORMATS)
def test_radii_differ_per_checkpoint_and_the_default_is_not_15(fmt):
    # one checkpoint without its own radius: it is scored with the mission's 4 m, which must survive too
    m = _mission([(10.0, 20.0, "a", 2.5), (10.001, 20.0, "b", None), (10.002, 20.001, "c", 499.0)], radius_m=4.0)
    back = _round_trip(m, fmt)
    _assert_same(m, back, fmt)
    if fmt == "yaml":
        assert [c.radius_m for c in back.checkpoints] == [2.5, None, 499.0] and back.radius_m == 4.0


HARD_NAMES = [
    "Ünïcødé – 北京 🚀",
    "comma, separated",
    "quote \" and 'single'",
    "<xml> & ]]> &amp; specials",
    "# not a comment",
    "lat",
    "yes",
    "null",
    "123",
    "- dash: colon {brace} [bracket] *star &anchor !tag %pct @at `tick`",
]


@pytest.mark.parametrize("fmt", FORMATS)
def test_names_with_unicode_commas_quotes_and_markup(fmt):
    cps = [(45.0 + i * 1e-4, 7.0 + i * 1e-4, name, None) for i, name in enumerate(HARD_NAMES)]
    m = _mission(cps, name='Mission "ünïcødé", <&> 🚀', rules="erc")
    _assert_same(m, _round_trip(m, fmt), fmt)


@pytest.mark.parametrize("fmt", FORMATS)
def test_line_breaks_and_outer_spaces_in_names(fmt):
    m = _mission([(1.0, 2.0, "  two\nlines  ", None), (1.001, 2.0, "tab\there", None)])
    back = _round_trip(m, fmt)
    # a format whose names are one line or trimmed (CSV, GPX) joins the lines and trims the ends
    joined = ["two lines", "tab\there"] if fmt in ("csv", "gpx") else ["  two\nlines  ", "tab\there"]
    _assert_same(m, back, fmt, expect_names=joined)


@pytest.mark.parametrize("fmt", FORMATS)
def test_extreme_coordinates_keep_every_digit(fmt):
    cps = [
        (90.0, 180.0, "", None),
        (-90.0, -180.0, "", None),
        (0.0, 0.0, "", None),
        (1e-9, -1e-9, "", None),
        (51.498454030000004, -0.17424601999999998, "", None),
        (-0.0, 179.99999999999997, "", None),
    ]
    _assert_same(_mission(cps), _round_trip(_mission(cps), fmt), fmt)


@pytest.mark.parametrize("fmt", ["sdk-json", "qgc-plan", "yaml"])
def test_checkpoint_ids(fmt):
    m = Mission(
        name="ids",
        checkpoints=[MissionCheckpoint(1, 1.0, 2.0, id=1003), MissionCheckpoint(2, 1.1, 2.0, id=7)],
    )
    _assert_same(m, _round_trip(m, fmt), fmt)
    # a mission where only some checkpoints have ids must still read back (QGC: 1..n, no duplicate)
    mixed = Mission(name="mixed", checkpoints=[MissionCheckpoint(1, 1.0, 2.0, id=2), MissionCheckpoint(2, 1.1, 2.0)])
    _assert_same(mixed, _round_trip(mixed, fmt), fmt)


def test_yaml_carries_every_mission_field():
    m = _mission(
        [(51.5, -0.1, "a", None), (51.6, -0.1, "b", 3.0)],
        name="Full",
        description="two: points\nand a second line",
        radius_m=9.0,
        points=7,
        rules="erc_2025",
        time_limit_s=900.5,
        scenario="01_campus_loop",
    )
    back = _round_trip(m, "yaml")
    _assert_same(m, back, "yaml")
    assert back.to_dict()["checkpoints"] == m.to_dict()["checkpoints"]
    assert (back.description, back.points, back.rules, back.time_limit_s, back.scenario) == (
        m.description,
        7,
        "erc_2025",
        900.5,
        "01_campus_loop",
    )


def test_gpx_and_plan_put_the_radius_where_other_tools_look():
    m = _mission([(1.0, 2.0, "a", 6.0)])
    plan = json.loads(write_mission(m, "qgc-plan"))
    item = plan["mission"]["items"][0]
    assert item["command"] == 16 and item["params"][1] == 6.0 and item["params"][4:6] == [1.0, 2.0]
    assert plan["mission"]["vehicleType"] == 10
    gpx = write_mission(m, "gpx")
    assert "<genie:radius_m>6</genie:radius_m>" in gpx and 'xmlns:genie="' in gpx


def test_a_plan_from_qgc_without_a_radius_still_uses_the_default():
    m = load_mission(EXAMPLES / "campus_loop.plan")  # params[1] == 0: "unset"
    assert all(c.radius_m is None for c in m.checkpoints)


def test_a_bad_radius_in_a_written_format_is_refused_by_the_reader():
    from missions import MissionError

    text = write_mission(_mission([(1.0, 2.0, "a", 6.0)]), "csv").replace(",6\n", ",-1\n")
    with pytest.raises(MissionError, match=r"exported\.csv:2.*radius_m must be in \(0, 500\]"):
        parse_mission(text, "csv", "exported.csv")
    gpx = write_mission(_mission([(1.0, 2.0, "a", 6.0)]), "gpx").replace(">6<", ">wide<")
    with pytest.raises(MissionError, match="radius_m must be a number"):
        parse_mission(gpx, "gpx", "exported.gpx")


@pytest.mark.parametrize("fmt", FORMATS)
def test_export_file_names_read_back_as_the_same_format(fmt):
    name = export_filename('Ünï "campus" loop / 2', fmt)
    assert name == "uni_campus_loop_2" + EXTENSIONS[fmt]
    assert detect_format(name, write_mission(_mission([(1.0, 2.0, "", None)]), fmt)) == fmt
    assert export_filename("北京", fmt) == "mission" + EXTENSIONS[fmt]
    assert CONTENT_TYPES[fmt]


def test_unknown_format():
    with pytest.raises(ValueError, match="unknown mission format 'kml'"):
        write_mission(_mission([(1.0, 2.0, "", None)]), "kml")


_names = st.text(st.characters(blacklist_categories=("Cs",)), max_size=30)
_cp = st.tuples(
    st.floats(-90, 90, allow_nan=False),
    st.floats(-180, 180, allow_nan=False),
    _names,
    st.none() | st.floats(0.01, 500, allow_nan=False),
)


@settings(max_examples=60, deadline=None, database=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(cps=st.lists(_cp, min_size=1, max_size=12), name=_names, fmt=st.sampled_from(FORMATS))
def test_any_mission_round_trips(cps, name, fmt):
    m = _mission(cps, name=name or "m")
    back = _round_trip(m, fmt)
    assert [(c.latitude, c.longitude) for c in back.checkpoints] == [(c.latitude, c.longitude) for c in m.checkpoints]
    assert all(math.isfinite(back.radius_for(c)) for c in back.checkpoints)
    if "radius" in CARRIES[fmt]:
        assert [back.radius_for(c) for c in back.checkpoints] == [m.radius_for(c) for c in m.checkpoints]
    if fmt in ("sdk-json", "yaml"):  # names kept exactly
        assert [c.name for c in back.checkpoints] == [c.name for c in m.checkpoints]


def test_readers_take_radii_from_hand_written_files_too():
    csv_text = "name,radius,latitude,longitude\na,4,1.0,2.0\nb,,1.1,2.0\n"
    m = parse_mission(csv_text, "csv", "hand.csv")
    assert [(c.name, c.radius_m) for c in m.checkpoints] == [("a", 4.0), ("b", None)]
    gpx = (
        '<gpx xmlns="http://www.topografix.com/GPX/1/1" xmlns:x="urn:x"><wpt lat="1" lon="2"><name>w</name>'
        "<extensions><x:radius_m> 8 </x:radius_m></extensions></wpt><wpt lat='1.1' lon='2'/></gpx>"
    )
    g = parse_mission(gpx, "gpx", "hand.gpx")
    assert [(c.name, c.radius_m) for c in g.checkpoints] == [("w", 8.0), ("", None)]
    # a <radius_m> outside a point's <extensions> is not the point's radius
    stray = gpx.replace("<extensions><x:radius_m> 8 </x:radius_m></extensions>", "<x:radius_m>8</x:radius_m>")
    assert parse_mission(stray, "gpx", "hand.gpx").checkpoints[0].radius_m is None
    plan = json.loads(write_mission(_mission([(1.0, 2.0, "", 6.0)]), "qgc-plan"))
    plan["mission"]["items"][0]["params"][1] = None  # QGC's "unset"
    assert parse_mission(json.dumps(plan), "qgc-plan", "p.plan").checkpoints[0].radius_m is None
