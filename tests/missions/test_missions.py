"""Mission readers: every format, the bundled examples, and errors that name file, line/field and problem."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from missions import MissionError, load_mission, parse_mission
from missions.model import MAX_CHECKPOINTS, MAX_FILE_BYTES

EXAMPLES = Path(__file__).resolve().parents[2] / "missions" / "examples"
CAMPUS = [
    (51.49845403, -0.17424602),
    (51.49914597, -0.17424601),
    (51.49914597, -0.17555399),
    (51.49845403, -0.17555398),
]


@pytest.mark.parametrize(
    "name",
    ["campus_loop.yaml", "campus_loop.gpx", "campus_loop.plan", "campus_loop.csv", "campus_loop_checkpoints.json"],
)
def test_every_format_reads_the_same_campus_mission(name):
    m = load_mission(EXAMPLES / name)
    assert [c.sequence for c in m.checkpoints] == [1, 2, 3, 4]
    for c, (lat, lon) in zip(m.checkpoints, CAMPUS, strict=True):
        assert c.latitude == pytest.approx(lat, abs=1e-8) and c.longitude == pytest.approx(lon, abs=1e-8)


def test_bundled_examples_all_load_and_name_a_scenario():
    for p in sorted(EXAMPLES.glob("*.yaml")):
        m = load_mission(p)
        assert m.scenario and m.points >= 1 and len(m.checkpoints) >= 3


def test_native_yaml_fields():
    text = (
        "name: t\npoints: 4\nradius_m: 8\ntime_limit_s: 600\ncheckpoints:\n"
        "  - {lat: 1, lon: 2, name: A, id: 7, radius_m: 3}\n  - {lat: 1.001, lon: 2}\n"
    )
    m = parse_mission(text, "yaml", "t.yaml")
    assert (m.name, m.points, m.radius_m, m.time_limit_s) == ("t", 4, 8.0, 600.0)
    assert m.checkpoints[0].name == "A" and m.checkpoints[0].id == 7 and m.radius_for(m.checkpoints[0]) == 3
    assert m.radius_for(m.checkpoints[1]) == 8


@pytest.mark.parametrize(
    ("text", "expect"),
    [
        (
            "checkpoints:\n  - {lat: 1, lon: 2}\n  - {lat: 95, lon: 2}\n",
            ["m.yaml:3", "checkpoints[1].latitude", "out of range"],
        ),
        ("checkpoints:\n  - {lat: 1, lon: 200}\n", ["m.yaml:2", "longitude", "out of range"]),
        ("checkpoints:\n  - {lat: north, lon: 2}\n", ["m.yaml:2", "latitude must be a number"]),
        ("checkpoints: []\n", ["m.yaml", "no checkpoints"]),
        ("name: x\n", ["checkpoints", "missing field"]),
        (
            "checkpoints:\n  - {lat: 1, lon: 2, id: 3}\n  - {lat: 1, lon: 2.1, id: 3}\n",
            ["duplicate checkpoint id", "3"],
        ),
        ("colour: red\ncheckpoints:\n  - {lat: 1, lon: 2}\n", ["m.yaml:1", "colour", "unknown field"]),
        ("checkpoints:\n  - {lat: 1, lon: 2, height: 3}\n", ["m.yaml:2", "checkpoints[0].height", "unknown field"]),
        ("points: 11\ncheckpoints:\n  - {lat: 1, lon: 2}\n", ["m.yaml:1", "points", "1..10"]),
        ("checkpoints:\n  - [1, 2\n", ["m.yaml", "not valid YAML"]),
        ("checkpoints:\n  - {lat: 1}\n", ["m.yaml:2", "needs lat and lon"]),
    ],
)
def test_yaml_errors_name_line_field_problem(text, expect):
    with pytest.raises(MissionError) as err:
        parse_mission(text, "yaml", "m.yaml")
    for part in expect:
        assert part in str(err.value)


def test_csv_without_header_and_errors_with_line_numbers():
    m = parse_mission("# comment\n10.0, 20.0, A\n10.001,20.001\n", "csv", "c.csv")
    assert [c.name for c in m.checkpoints] == ["A", ""]
    with pytest.raises(MissionError, match=r"c\.csv:3: latitude -91 is out of range"):
        parse_mission("lat,lon\n1,2\n-91,2\n", "csv", "c.csv")
    with pytest.raises(MissionError, match=r"c\.csv:2: expected at least 2 columns"):
        parse_mission("lat,lon\n1\n", "csv", "c.csv")
    with pytest.raises(MissionError, match=r"c\.csv:1: longitude must be a number"):
        parse_mission("1,abc\n", "csv", "c.csv")
    with pytest.raises(MissionError, match="empty"):
        parse_mission("  \n", "csv", "c.csv")
    m = parse_mission("name,longitude,latitude\nX,2,1\n", "csv", "c.csv")
    assert (m.checkpoints[0].latitude, m.checkpoints[0].longitude, m.checkpoints[0].name) == (1, 2, "X")


def test_gpx_waypoints_track_and_errors():
    wpt = '<gpx><wpt lat="1" lon="2"><name>W1</name></wpt>\n<wpt lat="1.01" lon="2"/></gpx>'
    m = parse_mission(wpt, "gpx", "g.gpx")
    assert [c.name for c in m.checkpoints] == ["W1", ""]
    # a dense track is thinned to >= 10 m spacing, keeping its end
    pts = "".join(f'<trkpt lat="{1 + i * 1e-5:.6f}" lon="2"/>\n' for i in range(101))  # ~1.1 m apart
    m = parse_mission(f"<gpx><trk><trkseg>{pts}</trkseg></trk></gpx>", "gpx", "g.gpx")
    assert 10 <= len(m.checkpoints) <= 13 and m.checkpoints[-1].latitude == pytest.approx(1.001)
    with pytest.raises(MissionError, match=r"g\.gpx:2: latitude 100 is out of range"):
        parse_mission('<gpx>\n<wpt lat="100" lon="2"/></gpx>', "gpx", "g.gpx")
    with pytest.raises(MissionError, match=r"g\.gpx:2 \(lon\): <wpt> has no lon"):
        parse_mission('<gpx>\n<wpt lat="1"/></gpx>', "gpx", "g.gpx")
    with pytest.raises(MissionError, match=r"g\.gpx:1: not valid XML"):
        parse_mission("<gpx><wpt></gpx>", "gpx", "g.gpx")
    with pytest.raises(MissionError, match="no checkpoints"):
        parse_mission("<gpx></gpx>", "gpx", "g.gpx")


def test_gpx_refuses_entity_expansion_bombs():
    bomb = '<?xml version="1.0"?><!DOCTYPE g [<!ENTITY a "aaaaaaaaaa">' + "".join(
        f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(8)
    )
    bomb += ']><gpx><wpt lat="1" lon="2"><name>&i;</name></wpt></gpx>'
    with pytest.raises(MissionError):
        parse_mission(bomb, "gpx", "bomb.gpx")


def test_sdk_json_shapes_and_errors():
    body = {
        "checkpoints_list": [
            {"id": 5, "sequence": 2, "latitude": "1.5", "longitude": "2"},
            {"id": 4, "sequence": 1, "latitude": 1, "longitude": 2},
        ]
    }
    m = parse_mission(json.dumps(body), "sdk-json", "s.json")
    assert [c.id for c in m.checkpoints] == [4, 5] and m.checkpoints[1].latitude == 1.5  # sorted by sequence
    nested = {"message": "Mission started successfully", "checkpoints_list": body}
    assert len(parse_mission(json.dumps(nested), "sdk-json", "s.json").checkpoints) == 2
    with pytest.raises(MissionError, match=r"s\.json \(checkpoints_list\[0\]\.latitude\): latitude must be a number"):
        parse_mission('{"checkpoints_list": [{"latitude": true, "longitude": 1}]}', "sdk-json", "s.json")
    with pytest.raises(MissionError, match=r"checkpoints_list\[0\]\.longitude\): missing field"):
        parse_mission('{"checkpoints_list": [{"latitude": 1}]}', "sdk-json", "s.json")
    with pytest.raises(MissionError, match="duplicate sequence"):
        parse_mission(
            '[{"sequence": 1, "latitude": 1, "longitude": 1}, {"sequence": 1, "latitude": 2, "longitude": 1}]',
            "sdk-json",
            "s.json",
        )
    with pytest.raises(MissionError, match=r"s\.json:2: not valid JSON"):
        parse_mission('{\n "checkpoints_list": [,]}', "sdk-json", "s.json")
    with pytest.raises(MissionError, match=r"sequence\): must be an integer"):
        parse_mission('[{"sequence": "1", "latitude": 1, "longitude": 1}]', "sdk-json", "s.json")


def test_qgc_plan_skips_non_waypoint_items_and_refuses_complex():
    items = [
        {"type": "SimpleItem", "command": 178, "params": [1, 2, 0, 0, 0, 0, 0]},  # change speed
        {"type": "SimpleItem", "command": 16, "params": [0, 0, 0, None, 47.1, 8.5, 10], "doJumpId": 2},
        {"type": "SimpleItem", "command": 21, "params": [0, 0, 0, None, 47.2, 8.6, 0]},  # land: not a checkpoint
    ]
    m = parse_mission(json.dumps({"fileType": "Plan", "mission": {"items": items}}), "qgc-plan", "p.plan")
    assert len(m.checkpoints) == 1 and m.checkpoints[0].latitude == 47.1
    items[2] = {"type": "ComplexItem", "complexItemType": "survey"}
    with pytest.raises(MissionError, match=r"mission\.items\[2\]\): complex item 'survey'"):
        parse_mission(json.dumps({"fileType": "Plan", "mission": {"items": items}}), "qgc-plan", "p.plan")
    with pytest.raises(MissionError, match="fileType"):
        parse_mission('{"mission": {}}', "qgc-plan", "p.plan")


def test_bundled_plan_with_takeoff_land_and_rtl_keeps_its_four_waypoints():
    plan = json.loads((EXAMPLES / "campus_loop.plan").read_text())
    items = plan["mission"]["items"]
    takeoff = {**items[0], "command": 22, "doJumpId": 10}  # QGC puts takeoff/land at the home position
    land = {**items[-1], "command": 21, "doJumpId": 11}
    rtl = {"type": "SimpleItem", "command": 20, "frame": 2, "params": [0, 0, 0, 0, 0, 0, 0], "doJumpId": 12}
    plan["mission"]["items"] = [takeoff, *items, land, rtl]
    m = parse_mission(json.dumps(plan), "qgc-plan", "campus_loop.plan")
    assert [c.id for c in m.checkpoints] == [1, 2, 3, 4]
    for c, (lat, lon) in zip(m.checkpoints, CAMPUS, strict=True):
        assert c.latitude == pytest.approx(lat, abs=1e-8) and c.longitude == pytest.approx(lon, abs=1e-8)


def test_too_many_points_oversize_file_unknown_type(tmp_path):
    rows = "".join(f"1.{i:05d},2\n" for i in range(MAX_CHECKPOINTS + 1))
    with pytest.raises(MissionError, match="too many checkpoints"):
        parse_mission(rows, "csv", "big.csv")
    big = tmp_path / "huge.csv"
    big.write_text("1,2\n" * (MAX_FILE_BYTES // 4 + 10))
    with pytest.raises(MissionError, match=r"huge\.csv: file is too large"):
        load_mission(big)
    odd = tmp_path / "m.kml"
    odd.write_text("x")
    with pytest.raises(MissionError, match="unknown mission file type"):
        load_mission(odd)
    with pytest.raises(MissionError, match="file not found"):
        load_mission(tmp_path / "none.yaml")
    plan = tmp_path / "plan.json"  # a QGC plan saved as .json is recognised by content
    plan.write_text(
        json.dumps(
            {
                "fileType": "Plan",
                "mission": {"items": [{"type": "SimpleItem", "command": 16, "params": [0, 0, 0, 0, 1, 2, 0]}]},
            }
        )
    )
    assert load_mission(plan).format == "qgc-plan"
