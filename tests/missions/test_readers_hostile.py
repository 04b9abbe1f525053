"""Mission files that are tricky or hostile: QGC plans full of non-waypoint items, and files built to cost
time or memory (YAML alias bombs, megabyte lists, deep nesting, XML entity bombs). Each is read the way the
format means it, or refused with a MissionError, in bounded time."""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from missions import MissionError, parse_mission, readers
from missions.model import MAX_CHECKPOINTS

REPO = Path(__file__).resolve().parents[2]
#: every hostile input below must be answered well within this on a loaded 2-core machine
BOUND_S = 2.0
MIB = 1 << 20


def _item(command: int, lat: float | None = 0.0, lon: float | None = 0.0, **extra: object) -> dict:
    return {
        "type": "SimpleItem",
        "autoContinue": True,
        "command": command,
        "frame": 3,
        "params": [0, 0, 0, None, lat, lon, 10],
        **extra,
    }


def _plan(items: list[dict]) -> str:
    """A plan as QGroundControl saves it: home, geofence and rally points besides the items."""
    return json.dumps(
        {
            "fileType": "Plan",
            "groundStation": "QGroundControl",
            "version": 1,
            "geoFence": {
                "circles": [],
                "polygons": [{"inclusion": True, "polygon": [[47.0, 8.0], [47.0, 8.1], [47.1, 8.1]], "version": 1}],
                "version": 2,
            },
            "mission": {
                "items": items,
                "plannedHomePosition": [46.9, 7.9, 400],
                "cruiseSpeed": 1,
                "vehicleType": 10,
                "version": 2,
            },
            "rallyPoints": {"points": [[46.95, 7.95, 0]], "version": 2},
        }
    )


def _timed(text: str, fmt: str, source: str) -> tuple[MissionError | None, float]:
    """(the MissionError or None, seconds) for reading ``text``."""
    t0 = time.perf_counter()
    try:
        parse_mission(text, fmt, source)
        err = None
    except MissionError as exc:
        err = exc
    return err, time.perf_counter() - t0


@pytest.fixture(params=["CSafeLoader", "SafeLoader"])
def yaml_loader(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run a YAML test on libyaml's parser and on PyYAML's pure-Python fallback: both get the same limits."""
    loader = getattr(yaml, request.param, None)
    if loader is None:
        pytest.skip(f"PyYAML built without {request.param}")
    monkeypatch.setattr(readers, "_YAML_LOADER", loader)
    return request.param


# ----------------------------------------------------------------------------------------------
# QGroundControl plan semantics
# ----------------------------------------------------------------------------------------------


def test_qgc_only_navigation_waypoints_are_checkpoints():
    items = [
        _item(22, 46.9, 7.9, doJumpId=1),  # takeoff, with a position
        _item(16, 47.1, 8.1, doJumpId=2),
        {"type": "SimpleItem", "command": 178, "frame": 2, "params": [1, 2, -1, 0, 0, 0, 0], "doJumpId": 3},
        _item(16, 47.2, 8.2, doJumpId=4),
        {"type": "SimpleItem", "command": 206, "frame": 2, "params": [25, 0, 1, 0, 0, 0, 0], "doJumpId": 5},
        _item(16, 47.3, 8.3, doJumpId=6),
        _item(21, 47.4, 8.4, doJumpId=7),  # land, with a position
        _item(20, None, None, doJumpId=8),  # return to launch
    ]
    m = parse_mission(_plan(items), "qgc-plan", "p.plan")
    assert [(c.sequence, c.latitude, c.longitude, c.id) for c in m.checkpoints] == [
        (1, 47.1, 8.1, 2),
        (2, 47.2, 8.2, 4),
        (3, 47.3, 8.3, 6),
    ]


def test_qgc_spline_waypoints_count_and_loiters_do_not():
    items = [_item(16, 47.1, 8.1), _item(82, 47.2, 8.2), _item(17, 47.25, 8.25), _item(19, 47.27, 8.27)]
    items.append(_item(82, 47.3, 8.3))
    m = parse_mission(_plan(items), "qgc-plan", "p.plan")
    assert m.latlon() == [(47.1, 8.1), (47.2, 8.2), (47.3, 8.3)]


@pytest.mark.parametrize(
    ("bad", "expect"),
    [
        (_item(16, "abc", 8.0), r"\(mission\.items\[2\]\): params\[4\] \(latitude\) must be a number, got 'abc'"),
        (_item(16, 47.0, None), r"\(mission\.items\[2\]\): params\[5\] \(longitude\) must be a number, got None"),
        (
            {"type": "SimpleItem", "command": 178, "params": [1, "fast", -1, 0, 0, 0, 0]},
            r"\(mission\.items\[2\]\): params\[1\] must be a number or null, got 'fast'",
        ),
        ({"type": "SimpleItem", "params": [0] * 7}, r"\(mission\.items\[2\]\): command must be a MAVLink"),
        ({"type": "SimpleItem", "command": "16", "params": [0] * 7}, r"mission\.items\[2\]\): command .* got '16'"),
        ({"type": "SimpleItem", "command": 16, "params": "0,0,0"}, r"mission\.items\[2\]\): params must be a list"),
        ({"type": "SimpleItem", "command": 16, "params": [0, 0, 0, 0, 1]}, r"mission\.items\[2\]\): params must"),
        (_item(16, 95.0, 8.0), r"mission\.items\[2\]\.latitude\): latitude 95 is out of range"),
        (_item(16, 47.0, 8.0, frame=1), r"mission\.items\[2\]\): frame 1 is not a latitude/longitude frame"),
    ],
)
def test_qgc_bad_simple_item_is_an_error_naming_the_item(bad, expect):
    with pytest.raises(MissionError, match=expect):
        parse_mission(_plan([_item(16, 47.1, 8.1), _item(16, 47.2, 8.2), bad]), "qgc-plan", "p.plan")


@pytest.mark.parametrize(
    "items",
    [
        [_item(22, 47.0, 8.0), _item(21, 47.0, 8.0)],
        [_item(22, 47.0, 8.0), _item(17, 47.1, 8.1), _item(20, None, None)],
        [],
    ],
)
def test_qgc_plan_without_navigation_waypoints_is_an_error(items):
    with pytest.raises(MissionError, match=r"p\.plan \(mission\.items\): no navigation waypoints \(MAV_CMD 16 / 82\)"):
        parse_mission(_plan(items), "qgc-plan", "p.plan")


def test_qgc_complex_item_internals_are_not_checkpoints():
    survey = {
        "type": "ComplexItem",
        "complexItemType": "survey",
        "polygon": [[47.0, 8.0], [47.0, 8.1], [47.1, 8.1]],
        "TransectStyleComplexItem": {"Items": [_item(16, 47.05, 8.05), _item(16, 47.06, 8.06)]},
    }
    with pytest.raises(MissionError, match=r"mission\.items\[1\]\): complex item 'survey' is not supported"):
        parse_mission(_plan([_item(16, 47.1, 8.1), survey]), "qgc-plan", "p.plan")


# ----------------------------------------------------------------------------------------------
# YAML: aliases, size, depth, tags
# ----------------------------------------------------------------------------------------------


def _alias_bomb() -> str:
    """The "billion laughs": 9 levels of 9 aliases each, ~500 bytes that walk as 9**9 nodes."""
    lines = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]" for i in range(1, 9)]
    return "\n".join([*lines, "checkpoints: *a8", ""])


def test_yaml_alias_bomb_is_refused_quickly_in_bounded_memory():
    # a child process with a memory cap and a timeout: a reader that expands the bomb fails the test
    # instead of taking the machine with it
    child = (
        "import sys, time\n"
        "from missions import MissionError, parse_mission\n"
        "text = sys.stdin.read()\n"
        "t0 = time.perf_counter()\n"
        "try:\n"
        "    parse_mission(text, 'yaml', 'bomb.yaml')\n"
        "    print('accepted')\n"
        "except MissionError as exc:\n"
        "    print(exc)\n"
        "print(time.perf_counter() - t0)\n"
    )

    def cap_memory() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))

    bomb = _alias_bomb()
    assert len(bomb) < 600
    proc = subprocess.run(
        [sys.executable, "-c", child],
        input=bomb,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=30,
        preexec_fn=cap_memory,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    message, elapsed = proc.stdout.strip().splitlines()
    assert message.startswith("bomb.yaml:1: YAML aliases/anchors are not allowed in mission files")
    assert float(elapsed) < BOUND_S


@pytest.mark.parametrize(
    ("text", "line"),
    [
        ("checkpoints: &cps\n  - {lat: 1, lon: 2}\n", 1),
        ("base: &p {lat: 1, lon: 2}\ncheckpoints:\n  - *p\n", 1),
        ("checkpoints:\n  - {lat: 1, lon: 2}\n  - &x {lat: 1, lon: 3}\n", 3),
        ("checkpoints:\n  - {lat: 1, lon: 2}\n  - {lat: *x, lon: 3}\n", 3),  # an undefined alias, too
    ],
)
def test_yaml_anchors_and_aliases_are_refused_with_their_line(yaml_loader, text, line):
    with pytest.raises(MissionError, match=rf"^m\.yaml:{line}: YAML aliases/anchors are not allowed"):
        parse_mission(text, "yaml", "m.yaml")


def _checkpoint_lines(n: int, named: bool = True) -> str:
    return "".join(
        f"  - {{lat: {51 + i * 1e-5:.5f}, lon: -0.17{f', name: CP{i}' if named else ''}}}\n" for i in range(n)
    )


@pytest.mark.parametrize(
    ("name", "text", "expect"),
    [
        ("flat list of numbers", "[" + ", ".join(["1.5"] * (MIB // 5)) + "]\n", "too many YAML nodes"),
        ("flat list under a known key", "description: [" + ", ".join(["1"] * (MIB // 3)) + "]\n", "YAML nodes"),
        ("block list of numbers", "checkpoints:\n" + "- 1.5\n" * (MIB // 6), "too many checkpoints"),
        ("50,000 checkpoints", "checkpoints:\n" + _checkpoint_lines(50_000, named=False), "too many checkpoints"),
    ],
)
def test_yaml_megabyte_lists_are_answered_quickly(yaml_loader, name, text, expect):
    assert len(text) >= MIB
    err, elapsed = _timed(text, "yaml", "big.yaml")
    assert err is not None and expect in str(err), (name, err)
    assert elapsed < BOUND_S, f"{name}: {elapsed:.2f} s"


def test_yaml_full_size_mission_still_reads_quickly(yaml_loader):
    text = "name: big\ncheckpoints:\n" + _checkpoint_lines(MAX_CHECKPOINTS)
    t0 = time.perf_counter()
    m = parse_mission(text, "yaml", "big.yaml")
    assert len(m.checkpoints) == MAX_CHECKPOINTS and m.checkpoints[-1].name == f"CP{MAX_CHECKPOINTS - 1}"
    assert time.perf_counter() - t0 < BOUND_S


@pytest.mark.parametrize(
    ("text", "expect"),
    [
        ("".join(" " * i + "-\n" for i in range(100)), "m.yaml:65: YAML nested too deeply"),
        ("checkpoints: " + "[" * 100 + "]" * 100 + "\n", "m.yaml:1: YAML nested too deeply"),
        ("checkpoints: " + "[" * 200_000, "m.yaml:1: "),  # past libyaml's own cap: still a MissionError
    ],
)
def test_yaml_deep_nesting_is_refused(yaml_loader, text, expect):
    err, elapsed = _timed(text, "yaml", "m.yaml")
    assert err is not None and str(err).startswith(expect), err
    assert elapsed < BOUND_S


@pytest.mark.parametrize(
    ("text", "expect"),
    [
        ("checkpoints:\n  - {lat: !!python/name:os.system x, lon: 2}\n", r"m\.yaml:2: YAML tag '!!python/name:os"),
        ("checkpoints:\n  - {lat: !!binary aGk=, lon: 2}\n", r"m\.yaml:2: YAML tag '!!binary' is not allowed"),
        ("checkpoints:\n  - {lat: !!int abc, lon: 2}\n", r"m\.yaml:2: not valid YAML: 'abc' cannot be read"),
        ("name: 2024-13-45\ncheckpoints:\n  - {lat: 1, lon: 2}\n", r"m\.yaml:1: not valid YAML: '2024-13-45'"),
        ("checkpoints:\n  - {lat: 0b_, lon: 2}\n", r"m\.yaml:2: not valid YAML: '0b_' cannot be read"),
        ("checkpoints:\n  - {lat: 1, lon: 2}\n---\nname: x\n", r"m\.yaml:3: a mission file holds one YAML document"),
    ],
)
def test_yaml_tags_values_and_documents(yaml_loader, text, expect):
    with pytest.raises(MissionError, match="^" + expect):
        parse_mission(text, "yaml", "m.yaml")


def test_yaml_core_tags_and_merge_keys_still_read(yaml_loader):
    text = "name: !!str 2024\n<<: {radius_m: 9}\ncheckpoints:\n  - {lat: !!float '1', lon: 2}\n"
    m = parse_mission(text, "yaml", "m.yaml")
    assert (m.name, m.radius_m, m.latlon()) == ("2024", 9.0, [(1.0, 2.0)])


# ----------------------------------------------------------------------------------------------
# JSON nesting
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("fmt", "text", "line"),
    [
        ("sdk-json", "[" * 100_000 + "]" * 100_000, 1),
        ("sdk-json", "[" * 999_999 + "]" * 999_999, 1),  # the whole 2 MB allowance
        ("sdk-json", '{\n"checkpoints_list": [\n' + "[" * 70 + "]" * 70 + "]}", 3),
        ("qgc-plan", '{"fileType": "Plan",\n "mission": {"items": ' + "[" * 100_000 + "]" * 100_000 + "}}", 2),
    ],
)
def test_json_deep_nesting_is_a_mission_error(fmt, text, line):
    err, elapsed = _timed(text, fmt, "deep.json")
    assert err is not None and str(err).startswith(f"deep.json:{line}: JSON nested too deeply"), err
    assert elapsed < BOUND_S


def test_json_brackets_inside_strings_do_not_count_as_nesting():
    name = '[[{{"\\' * 100  # brackets, quotes and backslashes, all inside one string
    text = json.dumps({"checkpoints_list": [{"latitude": 1, "longitude": 2, "name": name, "x": [[[[1]]]]}]})
    assert parse_mission(text, "sdk-json", "s.json").checkpoints[0].name == name


# ----------------------------------------------------------------------------------------------
# GPX entities
# ----------------------------------------------------------------------------------------------


def _entity_bomb() -> str:
    bomb = '<?xml version="1.0"?>\n<!DOCTYPE gpx [<!ENTITY a "aaaaaaaaaa">' + "".join(
        f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">' for i in range(8)
    )
    return bomb + ']>\n<gpx><wpt lat="1" lon="2"><name>&i;</name></wpt></gpx>'


@pytest.mark.parametrize(
    "text",
    [
        _entity_bomb(),
        '<?xml version="1.0"?>\n<!DOCTYPE gpx [<!ENTITY n "CP">]>\n<gpx><wpt lat="1" lon="2"><name>&n;</name></wpt>'
        "</gpx>",
        '<?xml version="1.0"?>\n<!DOCTYPE gpx [<!ENTITY n SYSTEM "file:///etc/hostname">]>\n'
        '<gpx><wpt lat="1" lon="2"><name>&n;</name></wpt></gpx>',
        '<?xml version="1.0"?>\n<!DOCTYPE gpx SYSTEM "http://example.invalid/gpx.dtd">\n'
        '<gpx><wpt lat="1" lon="2"/></gpx>',
    ],
)
def test_gpx_doctype_and_entities_are_refused(text):
    err, elapsed = _timed(text, "gpx", "g.gpx")
    assert err is not None and str(err).startswith("g.gpx:2: <!DOCTYPE> is not allowed in GPX files"), err
    assert elapsed < BOUND_S


def test_gpx_predefined_entities_still_read():
    m = parse_mission('<gpx><wpt lat="1" lon="2"><name>A &amp; B &#x43;</name></wpt></gpx>', "gpx", "g.gpx")
    assert m.checkpoints[0].name == "A & B C"


# ----------------------------------------------------------------------------------------------
# a checkpoint cap for every format, and the other sizes
# ----------------------------------------------------------------------------------------------


def _in_format(fmt: str, n: int) -> str:
    pts = [(51 + i * 1e-4, -0.17) for i in range(n)]
    if fmt == "yaml":
        return "checkpoints:\n" + "".join(f"  - {{lat: {a:.6f}, lon: {b}}}\n" for a, b in pts)
    if fmt == "csv":
        return "".join(f"{a:.6f},{b}\n" for a, b in pts)
    if fmt == "gpx":
        return "<gpx>" + "".join(f'<wpt lat="{a:.6f}" lon="{b}"/>\n' for a, b in pts) + "</gpx>"
    if fmt == "gpx-track":  # points ~11 m apart: thinning keeps them all
        return (
            "<gpx><trk><trkseg>"
            + "".join(f'<trkpt lat="{a:.6f}" lon="{b}"/>\n' for a, b in pts)
            + "</trkseg></trk></gpx>"
        )
    if fmt == "sdk-json":
        return json.dumps({"checkpoints_list": [{"latitude": a, "longitude": b} for a, b in pts]})
    return _plan([_item(16, a, b) for a, b in pts])


@pytest.mark.parametrize("fmt", ["yaml", "csv", "gpx", "gpx-track", "sdk-json", "qgc-plan"])
def test_checkpoint_cap_in_every_format(fmt):
    real = fmt.split("-track")[0]
    assert len(parse_mission(_in_format(fmt, MAX_CHECKPOINTS), real, "cap").checkpoints) == MAX_CHECKPOINTS
    with pytest.raises(MissionError, match=rf"too many checkpoints.*at most {MAX_CHECKPOINTS}"):
        parse_mission(_in_format(fmt, MAX_CHECKPOINTS + 1), real, "cap")
    err, elapsed = _timed(_in_format(fmt, 20 * MAX_CHECKPOINTS), real, "cap")
    assert err is not None and "too many checkpoints" in str(err) and elapsed < BOUND_S


def test_csv_oversize_cell_is_a_mission_error():
    with pytest.raises(MissionError, match=r"c\.csv:2: not valid CSV"):
        parse_mission("1,2\n1," + "x" * 200_000 + "\n", "csv", "c.csv")


@pytest.mark.parametrize("value", ["1e308", "0", "-5", "90000"])
def test_time_limit_must_be_a_plausible_number_of_seconds(value):
    def text(limit: str) -> str:
        return f"name: x\ntime_limit_s: {limit}\ncheckpoints:\n  - {{lat: 51.5, lon: -0.17}}\n"

    with pytest.raises(MissionError, match="time_limit_s"):
        parse_mission(text(value), "yaml", "t.yaml")
    ok = parse_mission(text("1800"), "yaml", "t.yaml")
    assert ok.time_limit_s == 1800
