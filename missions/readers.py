"""Mission file readers: the SDK's checkpoints JSON, GPX, QGroundControl ``.plan``, CSV and native YAML.

All readers share one validation path (:func:`_point`) so that every format rejects the same problems the
same way — latitude/longitude out of range or not numbers, no checkpoints, duplicate ids, too many points,
oversize files — with a :class:`~missions.model.MissionError` naming the file, the line (where the format
has lines we can track: CSV, GPX, YAML, JSON syntax) or the field path (JSON), and the problem.

Mission files arrive as uploads, so every reader also bounds what a small hostile file can cost: readers stop
at the first checkpoint past :data:`~missions.model.MAX_CHECKPOINTS`, JSON and YAML nesting is capped at
:data:`MAX_NESTING`, YAML anchors/aliases and GPX DTDs (the ways a few hundred bytes expand to gigabytes) are
refused before anything is expanded, and a YAML file is capped at :data:`YAML_MAX_NODES` nodes.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import xml.parsers.expat
from itertools import accumulate
from pathlib import Path
from typing import Any

import yaml
from yaml.events import (
    AliasEvent,
    DocumentEndEvent,
    DocumentStartEvent,
    MappingEndEvent,
    MappingStartEvent,
    ScalarEvent,
    SequenceEndEvent,
    SequenceStartEvent,
    StreamEndEvent,
    StreamStartEvent,
)

from missions.model import MAX_CHECKPOINTS, MAX_FILE_BYTES, Mission, MissionCheckpoint, MissionError

FORMATS = ("sdk-json", "gpx", "qgc-plan", "csv", "yaml")
_EXT = {".json": "sdk-json", ".gpx": "gpx", ".plan": "qgc-plan", ".csv": "csv", ".yaml": "yaml", ".yml": "yaml"}
#: deepest JSON/YAML nesting accepted; a QGC plan needs 6 levels, the native YAML 3
MAX_NESTING = 64
#: most YAML nodes accepted: a valid mission has at most 500 checkpoints x 15 nodes (every checkpoint key
#: used) + 17 ≈ 7,500, and the cap keeps a file of millions of tiny nodes to a fraction of a second
YAML_MAX_NODES = 20_000
#: MAVLink commands that send the vehicle to a place: the plan's checkpoints, in item order
_QGC_WAYPOINTS = {16: "waypoint", 82: "spline waypoint"}
#: names for the other commands plans usually hold, so the "no waypoints" error can say what it found
_QGC_OTHER = {
    17: "loiter",
    18: "loiter turns",
    19: "loiter time",
    20: "return to launch",
    21: "land",
    22: "takeoff",
    31: "loiter to altitude",
    84: "VTOL takeoff",
    85: "VTOL land",
    93: "delay",
    177: "DO_JUMP",
    178: "DO_CHANGE_SPEED",
    183: "DO_SET_SERVO",
    206: "DO_SET_CAM_TRIGG_DIST",
}
#: MAV_FRAMEs whose params 5/6 are latitude/longitude (global, relative-altitude, terrain; float and int);
#: the local frames hold metres, which read as degrees would put the checkpoint somewhere else on Earth
_QGC_GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}
#: the C parser (libyaml) where PyYAML was built with it: the same events, several times faster
_YAML_LOADER: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
#: explicit tags a mission may use: the core scalars and collections; the rest (binary, timestamp, set,
#: python/..., local tags) are never a mission value
_YAML_TAGS = {f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "bool", "null", "seq", "map")}
#: the node each start event becomes
_YAML_NODE_FOR = {
    ScalarEvent: yaml.ScalarNode,
    SequenceStartEvent: yaml.SequenceNode,
    MappingStartEvent: yaml.MappingNode,
}
#: a mission longer than a day is a typo (1e308 would overflow every clock it meets)
MAX_TIME_LIMIT_S = 86_400.0
_NATIVE_KEYS = {"name", "description", "radius_m", "points", "rules", "time_limit_s", "scenario", "checkpoints"}
_NATIVE_CP_KEYS = {"lat", "lon", "latitude", "longitude", "name", "id", "radius_m"}


# ----------------------------------------------------------------------------------------------
# shared validation
# ----------------------------------------------------------------------------------------------


def _show(value: Any, limit: int = 60) -> str:
    """``repr()`` cut short: an error message quotes the bad value, not a megabyte of it."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _too_many(source: str, line: int | None = None, fld: str | None = None) -> MissionError:
    """Raised at the first checkpoint past the cap, so an oversize list costs no more to refuse than a full one."""
    return MissionError(source, f"too many checkpoints (at most {MAX_CHECKPOINTS})", line, fld)


def _number(source: str, value: Any, what: str, line: int | None, fld: str | None) -> float:
    if isinstance(value, bool) or value is None:
        raise MissionError(source, f"{what} must be a number, got {_show(value)}", line, fld)
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            raise MissionError(source, f"{what} must be a number, got {_show(value)}", line, fld) from None
    if not isinstance(value, int | float):
        raise MissionError(source, f"{what} must be a number, got {type(value).__name__}", line, fld)
    v = float(value)
    if not math.isfinite(v):
        raise MissionError(source, f"{what} must be finite, got {_show(value)}", line, fld)
    return v


def _point(
    source: str, seq: int, lat: Any, lon: Any, line: int | None = None, fld: str | None = None, **kw: Any
) -> MissionCheckpoint:
    la = _number(source, lat, "latitude", line, fld and f"{fld}.latitude")
    lo = _number(source, lon, "longitude", line, fld and f"{fld}.longitude")
    if not -90.0 <= la <= 90.0:
        raise MissionError(source, f"latitude {la:g} is out of range [-90, 90]", line, fld and f"{fld}.latitude")
    if not -180.0 <= lo <= 180.0:
        raise MissionError(source, f"longitude {lo:g} is out of range [-180, 180]", line, fld and f"{fld}.longitude")
    radius = kw.pop("radius_m", None)
    if radius is not None:
        radius = _number(source, radius, "radius_m", line, fld and f"{fld}.radius_m")
        if not 0 < radius <= 500:
            raise MissionError(source, f"radius_m must be in (0, 500], got {radius:g}", line, fld and f"{fld}.radius_m")
    return MissionCheckpoint(seq, la, lo, radius_m=radius, **kw)


def _finish(source: str, fmt: str, cps: list[MissionCheckpoint], /, **kw: Any) -> Mission:
    points = cps
    if not points:
        raise MissionError(source, "the mission has no checkpoints")
    if len(points) > MAX_CHECKPOINTS:
        raise MissionError(source, f"too many checkpoints: {len(points)} (at most {MAX_CHECKPOINTS})")
    ids = [p.id for p in points if p.id is not None]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise MissionError(source, f"duplicate checkpoint id(s): {', '.join(map(str, dup))}")
    kw.setdefault("name", Path(source).stem or "mission")
    return Mission(checkpoints=points, source=source, format=fmt, **kw)


# ----------------------------------------------------------------------------------------------
# entry points
# ----------------------------------------------------------------------------------------------


def detect_format(path: str | Path, text: str | None = None) -> str:
    """By extension; ``.json`` content with ``fileType: Plan`` is a QGroundControl plan."""
    ext = Path(path).suffix.lower()
    fmt = _EXT.get(ext)
    if fmt is None:
        raise MissionError(str(path), f"unknown mission file type {ext or '(none)'!r}; known: {', '.join(_EXT)}")
    if fmt == "sdk-json" and text and '"fileType"' in text[:2000] and '"Plan"' in text[:2000]:
        return "qgc-plan"
    return fmt


def load_mission(path: str | Path, fmt: str | None = None) -> Mission:
    """Read and validate a mission file of any supported format."""
    p = Path(path)
    source = str(p)
    if not p.is_file():
        raise MissionError(source, "file not found")
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise MissionError(source, f"file is too large: {size} bytes (at most {MAX_FILE_BYTES})")
    raw = p.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MissionError(source, f"not UTF-8 text (byte {exc.start})") from None
    return parse_mission(text, fmt or detect_format(p, text), source)


def parse_mission(text: str, fmt: str, source: str = "<text>") -> Mission:
    """Parse mission text in ``fmt`` (one of :data:`FORMATS`); uploads go through here too."""
    if len(text.encode("utf-8", "ignore")) > MAX_FILE_BYTES:
        raise MissionError(source, f"mission text is too large (at most {MAX_FILE_BYTES} bytes)")
    readers = {
        "sdk-json": read_sdk_json,
        "gpx": read_gpx,
        "qgc-plan": read_qgc_plan,
        "csv": read_csv,
        "yaml": read_yaml,
    }
    if fmt not in readers:
        raise MissionError(source, f"unknown mission format {fmt!r}; known: {', '.join(FORMATS)}")
    return readers[fmt](text, source)


# ----------------------------------------------------------------------------------------------
# JSON formats
# ----------------------------------------------------------------------------------------------


#: what _json_depth strips before counting brackets: escape pairs first (so an escaped quote cannot end a
#: string early), then strings (brackets inside them are text), then everything but brackets and line ends
_JSON_ESCAPE = re.compile(r"\\.", re.DOTALL)
_JSON_STRING = re.compile(r'"[^"]*"')
_JSON_NOT_BRACKET = re.compile(r"[^\[\]{}\n]+")
_JSON_STEP = {"[": 1, "{": 1, "]": -1, "}": -1, "\n": 0}


def _json_depth(text: str, source: str) -> None:
    """Refuse nesting deeper than MAX_NESTING before ``json.loads``, whose recursion would otherwise end in a
    RecursionError (or, under a raised recursion limit, a crash). Linear-time regexes and a C-level running
    sum, so a 2 MB file of brackets costs a fraction of a second; the line is found only on the error path."""
    skeleton = _JSON_NOT_BRACKET.sub("", _JSON_STRING.sub("", _JSON_ESCAPE.sub("", text)))
    if max(accumulate(map(_JSON_STEP.__getitem__, skeleton)), default=0) <= MAX_NESTING:
        return
    depth, line = 0, 1
    for ch in skeleton:
        depth += _JSON_STEP[ch]
        line += ch == "\n"
        if depth > MAX_NESTING:
            break
    raise MissionError(source, f"JSON nested too deeply (at most {MAX_NESTING} levels)", line)


def _json(text: str, source: str) -> Any:
    if not text.strip():
        raise MissionError(source, "the file is empty")
    _json_depth(text, source)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionError(source, f"not valid JSON: {exc.msg} (column {exc.colno})", exc.lineno) from None


def read_sdk_json(text: str, source: str = "<json>") -> Mission:
    """``{"checkpoints_list": [{id, sequence, latitude, longitude}], ...}`` (also the /start-mission reply)."""
    data = _json(text, source)
    prefix = "checkpoints_list"
    if isinstance(data, dict) and isinstance(data.get("checkpoints_list"), dict):  # /start-mission nests it
        data = data["checkpoints_list"]
        prefix = "checkpoints_list.checkpoints_list"
    if isinstance(data, list):
        items, prefix = data, ""
    elif isinstance(data, dict):
        if "checkpoints_list" not in data:
            raise MissionError(source, "missing field", field="checkpoints_list")
        items = data["checkpoints_list"]
    else:
        raise MissionError(source, f"the top level must be an object or a list, got {type(data).__name__}")
    if not isinstance(items, list):
        raise MissionError(source, f"must be a list, got {type(items).__name__}", field=prefix or "(top level)")
    if len(items) > MAX_CHECKPOINTS:  # before validating each one: the count alone decides
        raise MissionError(
            source, f"too many checkpoints: {len(items)} (at most {MAX_CHECKPOINTS})", field=prefix or "(top level)"
        )
    rows = []
    for i, c in enumerate(items):
        fld = f"{prefix}[{i}]"
        if not isinstance(c, dict):
            raise MissionError(source, f"a checkpoint must be an object, got {type(c).__name__}", field=fld)
        for key in ("latitude", "longitude"):
            if key not in c:
                raise MissionError(source, "missing field", field=f"{fld}.{key}")
        seq = c.get("sequence", i + 1)
        cid = c.get("id")
        for key, v in (("sequence", seq), ("id", cid)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, int)):
                raise MissionError(source, f"must be an integer, got {v!r}", field=f"{fld}.{key}")
        rows.append((seq, c, fld, cid))
    seqs = [r[0] for r in rows]
    dup = sorted({s for s in seqs if seqs.count(s) > 1})
    if dup:
        raise MissionError(source, f"duplicate sequence number(s): {', '.join(map(str, dup))}", field=prefix)
    rows.sort(key=lambda r: r[0])
    points = [
        _point(source, k + 1, c["latitude"], c["longitude"], fld=fld, id=cid, name=str(c.get("name", "")))
        for k, (_s, c, fld, cid) in enumerate(rows)
    ]
    return _finish(source, "sdk-json", points)


def read_qgc_plan(text: str, source: str = "<plan>") -> Mission:
    """QGroundControl plan: the navigation waypoints (MAV_CMD 16, spline 82) are the checkpoints, in item order.

    Takeoff, land, return-to-launch, loiter and DO_* items are actions, not places the rover must reach: their
    command and params are checked, but they are not checkpoints. ``plannedHomePosition``, ``geoFence`` and
    ``rallyPoints`` are not on the route and are ignored. Complex items (survey, corridor and structure scans)
    are refused: their waypoints exist only once QGC generates them, and their polygon read as checkpoints
    would be a route nobody planned.
    """
    data = _json(text, source)
    if not isinstance(data, dict) or data.get("fileType") != "Plan":
        raise MissionError(source, 'not a QGroundControl plan (fileType must be "Plan")', field="fileType")
    mission = data.get("mission")
    if not isinstance(mission, dict) or not isinstance(mission.get("items"), list):
        raise MissionError(source, "missing or not a list", field="mission.items")
    points: list[MissionCheckpoint] = []
    others: list[str] = []
    for i, item in enumerate(mission["items"]):
        fld = f"mission.items[{i}]"
        if not isinstance(item, dict):
            raise MissionError(source, "an item must be an object", field=fld)
        kind = item.get("type")
        if kind == "ComplexItem":
            raise MissionError(
                source,
                f"complex item {item.get('complexItemType', '?')!r} is not supported: its waypoints are generated "
                "by QGroundControl; convert it to plain waypoints there",
                field=fld,
            )
        if kind != "SimpleItem":
            raise MissionError(source, f"unknown item type {_show(kind)}", field=f"{fld}.type")
        command = item.get("command")
        if isinstance(command, bool) or not isinstance(command, int):
            raise MissionError(source, f"command must be a MAVLink command number, got {_show(command)}", field=fld)
        nav = command in _QGC_WAYPOINTS
        params = _qgc_params(source, item.get("params"), fld, nav)
        if not nav:
            others.append(_QGC_OTHER.get(command, f"MAV_CMD {command}"))
            continue
        frame = item.get("frame", 3)  # QGC always writes it; a hand-written plan without one means global
        if isinstance(frame, bool) or frame not in _QGC_GLOBAL_FRAMES:
            raise MissionError(
                source,
                f"frame {_show(frame)} is not a latitude/longitude frame "
                f"(MAV_FRAME {', '.join(map(str, sorted(_QGC_GLOBAL_FRAMES)))})",
                field=fld,
            )
        if len(points) >= MAX_CHECKPOINTS:
            raise _too_many(source, fld=fld)
        jump = item.get("doJumpId")
        cid = jump if isinstance(jump, int) and not isinstance(jump, bool) else None
        points.append(_point(source, len(points) + 1, params[4], params[5], fld=fld, id=cid))
    if not points:
        found = f" (found only: {', '.join(dict.fromkeys(others))})" if others else " (the item list is empty)"
        raise MissionError(
            source,
            f"no navigation waypoints (MAV_CMD 16 / 82) in the plan{found}; takeoff, land, return-to-launch, "
            "loiter and DO_* items are not checkpoints",
            field="mission.items",
        )
    return _finish(source, "qgc-plan", points, name=Path(source).stem)


def _qgc_params(source: str, params: Any, fld: str, nav: bool) -> list[Any]:
    """A SimpleItem's params: numbers, or null where QGC writes NaN ("unset"); a waypoint needs all seven
    and numbers at 4/5 (latitude/longitude)."""
    if not isinstance(params, list) or (nav and len(params) < 7):
        raise MissionError(source, f"params must be a list of 7 numbers or nulls, got {_show(params)}", field=fld)
    for j, v in enumerate(params):
        position = nav and j in (4, 5)
        if (v is None and not position) or (isinstance(v, int | float) and not isinstance(v, bool)):
            continue
        if position:
            what = f"params[{j}] ({'latitude' if j == 4 else 'longitude'}) must be a number"
        else:
            what = f"params[{j}] must be a number or null"
        raise MissionError(source, f"{what}, got {_show(v)}", field=fld)
    return params


# ----------------------------------------------------------------------------------------------
# GPX (expat, for line numbers; any DOCTYPE is refused, so no entity is ever declared or expanded)
# ----------------------------------------------------------------------------------------------


class _DoctypeRefused(Exception):
    """Raised from expat's doctype handler; pyexpat stops the parse and re-raises it from ``Parse``."""

    def __init__(self, line: int) -> None:
        super().__init__(line)
        self.line = line


def read_gpx(text: str, source: str = "<gpx>", prefer: str | None = None) -> Mission:
    """GPX 1.0/1.1: the route (``rte/rtept``) if there is one, else waypoints (``wpt``), else the track
    (``trk/trkseg/trkpt``) thinned to one point per 10 m. ``prefer`` = "rte" | "wpt" | "trk" picks one."""
    if not text.strip():
        raise MissionError(source, "the file is empty")
    found: dict[str, list[tuple[int, dict, list[str]]]] = {"wpt": [], "rtept": [], "trkpt": []}
    stack: list[str] = []
    current: list[Any] = []  # [kind, line, attrs, name-chars]
    meta_name: list[str] = []
    parser = xml.parsers.expat.ParserCreate()

    def local(tag: str) -> str:
        return tag.rsplit("}", 1)[-1].rsplit(":", 1)[-1]

    def start(tag: str, attrs: dict) -> None:
        t = local(tag)
        if t in found:
            current[:] = [t, parser.CurrentLineNumber, attrs, []]
        stack.append(t)

    def end(tag: str) -> None:
        t = stack.pop() if stack else local(tag)
        if t in found and current:
            found[t].append((current[1], current[2], current[3]))
            current.clear()

    def chars(data: str) -> None:
        if stack and stack[-1] == "name":
            if current and len(stack) >= 2 and stack[-2] == current[0]:
                current[3].append(data)
            elif len(stack) >= 2 and stack[-2] in ("metadata", "gpx", "rte", "trk"):
                meta_name.append(data)

    def doctype(_name: str, _system_id: str | None, _public_id: str | None, _internal: int) -> None:
        # GPX has no DTD; a DOCTYPE only serves to declare entities, which can expand a few hundred bytes into
        # gigabytes (expat's amplification limit stops that, but only after the work) or name external files
        raise _DoctypeRefused(parser.CurrentLineNumber)

    parser.StartElementHandler, parser.EndElementHandler, parser.CharacterDataHandler = start, end, chars
    parser.StartDoctypeDeclHandler = doctype
    parser.SetParamEntityParsing(xml.parsers.expat.XML_PARAM_ENTITY_PARSING_NEVER)
    try:
        parser.Parse(text, True)
    except _DoctypeRefused as exc:
        raise MissionError(
            source, "<!DOCTYPE> is not allowed in GPX files (no DTDs or entity declarations)", exc.line
        ) from None
    except xml.parsers.expat.ExpatError as exc:
        raise MissionError(
            source, f"not valid XML: {xml.parsers.expat.errors.messages[exc.code]}", exc.lineno
        ) from None
    kind = prefer or next((k for k in ("rtept", "wpt", "trkpt") if found[k]), "wpt")
    kind = {"rte": "rtept", "trk": "trkpt"}.get(kind, kind)
    if kind not in found:
        raise MissionError(source, f"prefer must be rte, wpt or trk, got {prefer!r}")
    rows = found[kind]
    if kind != "trkpt" and len(rows) > MAX_CHECKPOINTS:  # a track may hold more: it is thinned first
        raise MissionError(source, f"too many checkpoints: {len(rows)} <{kind}> (at most {MAX_CHECKPOINTS})")
    points: list[MissionCheckpoint] = []
    last: tuple[float, float] | None = None
    for line, attrs, name in rows:
        for key in ("lat", "lon"):
            if key not in attrs:
                raise MissionError(source, f"<{kind}> has no {key} attribute", line, key)
        cp = _point(source, len(points) + 1, attrs["lat"], attrs["lon"], line, name="".join(name).strip())
        if kind == "trkpt" and last is not None and _approx_m(last, (cp.latitude, cp.longitude)) < 10.0:
            continue
        if len(points) >= MAX_CHECKPOINTS:
            raise _too_many(source, line)
        last = (cp.latitude, cp.longitude)
        points.append(cp)
    if kind == "trkpt" and rows:  # keep the track's end
        line, attrs, name = rows[-1]
        end_pt = _point(source, len(points) + 1, attrs["lat"], attrs["lon"], line, name="".join(name).strip())
        if (end_pt.latitude, end_pt.longitude) != (points[-1].latitude, points[-1].longitude):
            points.append(end_pt)
    title = "".join(meta_name).strip() or Path(source).stem
    return _finish(source, "gpx", points, name=title)


def _approx_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Equirectangular distance: plenty for thinning a track (missions/ imports no heavy geodesy)."""
    k = math.pi / 180.0 * 6_371_000.0
    dx = (b[1] - a[1]) * k * math.cos(math.radians((a[0] + b[0]) / 2))
    return math.hypot(dx, (b[0] - a[0]) * k)


# ----------------------------------------------------------------------------------------------
# CSV
# ----------------------------------------------------------------------------------------------


def read_csv(text: str, source: str = "<csv>") -> Mission:
    """``lat,lon[,name]`` per line; an optional header (lat/latitude, lon/lng/longitude, name); ``#`` comments."""
    if not text.strip():
        raise MissionError(source, "the file is empty")
    points: list[MissionCheckpoint] = []
    cols: dict[str, int] | None = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            row = next(csv.reader(io.StringIO(line)))
        except csv.Error as exc:  # e.g. a cell over the csv module's field size limit
            raise MissionError(source, f"not valid CSV: {exc}", lineno) from None
        cells = [c.strip() for c in row]
        low = [c.lower() for c in cells]
        if cols is None and not points and any(c in ("lat", "latitude") for c in low):
            names = {"lat": ("lat", "latitude"), "lon": ("lon", "lng", "long", "longitude"), "name": ("name", "label")}
            cols = {}
            for key, options in names.items():
                idx = next((i for i, c in enumerate(low) if c in options), None)
                if idx is not None:
                    cols[key] = idx
            if "lon" not in cols:
                raise MissionError(source, "header has no lon/longitude column", lineno)
            continue
        c = cols or {"lat": 0, "lon": 1, "name": 2}
        need = max(c["lat"], c["lon"]) + 1
        if len(cells) < need:
            raise MissionError(source, f"expected at least {need} columns (lat,lon[,name]), got {len(cells)}", lineno)
        name = cells[c["name"]] if "name" in c and c["name"] < len(cells) else ""
        if len(points) >= MAX_CHECKPOINTS:
            raise _too_many(source, lineno)
        points.append(_point(source, len(points) + 1, cells[c["lat"]], cells[c["lon"]], lineno, name=name))
    return _finish(source, "csv", points)


# ----------------------------------------------------------------------------------------------
# native YAML
# ----------------------------------------------------------------------------------------------


def read_yaml(text: str, source: str = "<yaml>") -> Mission:
    """The native format (``missions/examples/README.md``): name, checkpoints with optional names/ids/radii,
    default radius, difficulty points, rules, time limit, simulator scenario."""
    if not text.strip():
        raise MissionError(source, "the file is empty")
    data, node = _load_yaml(text, source)
    if not isinstance(data, dict):
        raise MissionError(source, f"the top level must be a mapping, got {type(data).__name__}", 1)
    lines = _yaml_lines(node)
    for key in data:
        if key not in _NATIVE_KEYS:
            raise MissionError(source, "unknown field", lines.get((str(key),)), str(key))
    cps = data.get("checkpoints")
    if cps is None:
        raise MissionError(source, "missing field", None, "checkpoints")
    if not isinstance(cps, list):
        raise MissionError(
            source, f"must be a list, got {type(cps).__name__}", lines.get(("checkpoints",)), "checkpoints"
        )
    if len(cps) > MAX_CHECKPOINTS:  # the composer counts only a plain "checkpoints:" key; "<<:" merges get here
        raise _too_many(source, lines.get(("checkpoints", MAX_CHECKPOINTS)), "checkpoints")
    kw: dict[str, Any] = {}
    for key, kind in (("name", str), ("description", str), ("rules", str), ("scenario", str)):
        if key in data and data[key] is not None:
            if not isinstance(data[key], kind):
                raise MissionError(source, f"must be text, got {data[key]!r}", lines.get((key,)), key)
            kw[key] = data[key]
    if "radius_m" in data:
        kw["radius_m"] = _number(source, data["radius_m"], "radius_m", lines.get(("radius_m",)), "radius_m")
        if not 0 < kw["radius_m"] <= 500:
            raise MissionError(source, "must be in (0, 500]", lines.get(("radius_m",)), "radius_m")
    if "points" in data:
        pts = data["points"]
        if isinstance(pts, bool) or not isinstance(pts, int) or not 1 <= pts <= 10:
            raise MissionError(source, f"must be an integer 1..10, got {pts!r}", lines.get(("points",)), "points")
        kw["points"] = pts
    if data.get("time_limit_s") is not None:
        tl = _number(source, data["time_limit_s"], "time_limit_s", lines.get(("time_limit_s",)), "time_limit_s")
        if not 0 < tl <= MAX_TIME_LIMIT_S:
            why = f"must be in (0, {MAX_TIME_LIMIT_S:g}] seconds, got {tl:g}"
            raise MissionError(source, why, lines.get(("time_limit_s",)), "time_limit_s")
        kw["time_limit_s"] = tl
    points = []
    for i, c in enumerate(cps):
        fld, line = f"checkpoints[{i}]", lines.get(("checkpoints", i))
        if not isinstance(c, dict):
            raise MissionError(source, f"a checkpoint must be a mapping with lat and lon, got {c!r}", line, fld)
        for key in c:
            if key not in _NATIVE_CP_KEYS:
                raise MissionError(
                    source, "unknown field", lines.get(("checkpoints", i, str(key)), line), f"{fld}.{key}"
                )
        lat, lon = c.get("lat", c.get("latitude")), c.get("lon", c.get("longitude"))
        if lat is None or lon is None:
            raise MissionError(source, "a checkpoint needs lat and lon", line, fld)
        cid = c.get("id")
        if cid is not None and (isinstance(cid, bool) or not isinstance(cid, int)):
            raise MissionError(source, f"id must be an integer, got {cid!r}", line, f"{fld}.id")
        name = c.get("name", "")
        points.append(_point(source, i + 1, lat, lon, line, fld, id=cid, name=str(name), radius_m=c.get("radius_m")))
    return _finish(source, "yaml", points, **kw)


def _load_yaml(text: str, source: str) -> tuple[Any, yaml.Node | None]:
    """Parse ``text`` once into (data, root node), refusing what no mission needs before it costs anything.

    The parser (libyaml where PyYAML has it) only emits events; the nodes are composed here, not by
    ``yaml.compose``, so that each limit is checked on each event as it arrives: anchors/aliases (the way a
    few hundred bytes become gigabytes: the alias graph is small, but anything walking it as a tree is not),
    more than YAML_MAX_NODES nodes, nesting deeper than MAX_NESTING, non-core tags, a second document and
    more than MAX_CHECKPOINTS checkpoints. The Python data is then constructed from those nodes.
    """
    loader = _YAML_LOADER(text)
    try:
        root = _compose_yaml(loader, source)
        if root is None:  # only comments
            return None, None
        try:
            return loader.construct_document(root), root
        except (ValueError, TypeError, KeyError, AttributeError, OverflowError) as exc:
            # PyYAML's constructors raise plain errors for a scalar that matches a resolver but is no value,
            # e.g. the timestamp 2024-13-45 or "!!int abc"
            bad = _bad_yaml_scalar(loader, root)
            line = bad.start_mark.line + 1 if bad is not None else None
            what = _show(bad.value) if bad is not None else "a value"
            raise MissionError(source, f"not valid YAML: {what} cannot be read ({exc})", line) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise MissionError(
            source, f"not valid YAML: {getattr(exc, 'problem', exc)}", mark.line + 1 if mark else None
        ) from None
    finally:
        loader.dispose()


def _compose_yaml(loader: Any, source: str) -> yaml.Node | None:
    """The single document's node graph, built from ``loader``'s events with every limit checked per event."""
    root: yaml.Node | None = None
    open_nodes: list[yaml.Node] = []  # collections being filled; a mapping holds key, value, ... until it closes
    checkpoints: yaml.Node | None = None  # the root mapping's "checkpoints" sequence, counted as it fills
    nodes = documents = 0
    while True:
        event = loader.get_event()
        kind = type(event)
        if kind is StreamEndEvent:
            return root
        if kind is StreamStartEvent or kind is DocumentEndEvent:
            continue
        line = event.start_mark.line + 1
        if kind is DocumentStartEvent:
            documents += 1
            if documents > 1:
                raise MissionError(source, "a mission file holds one YAML document, found a second", line)
            continue
        if kind is SequenceEndEvent or kind is MappingEndEvent:
            node = open_nodes.pop()
            node.end_mark = event.end_mark
            if kind is MappingEndEvent:
                node.value = list(zip(node.value[::2], node.value[1::2], strict=True))
            continue
        if kind is AliasEvent or event.anchor is not None:
            sigil = "*" if kind is AliasEvent else "&"
            raise MissionError(
                source,
                f"YAML aliases/anchors are not allowed in mission files (found {sigil}{event.anchor[:40]})",
                line,
            )
        nodes += 1
        if nodes > YAML_MAX_NODES:
            raise MissionError(
                source, f"too many YAML nodes (at most {YAML_MAX_NODES}; a mission needs under 8,000)", line
            )
        cls = _YAML_NODE_FOR[kind]
        tag = event.tag
        if tag is None or tag == "!":
            tag = loader.resolve(cls, event.value if cls is yaml.ScalarNode else None, event.implicit)
        elif tag not in _YAML_TAGS:
            shown = tag.replace("tag:yaml.org,2002:", "!!")
            raise MissionError(source, f"YAML tag {_show(shown)} is not allowed in mission files", line)
        if cls is yaml.ScalarNode:
            node = yaml.ScalarNode(tag, event.value, event.start_mark, event.end_mark, style=event.style)
        elif len(open_nodes) >= MAX_NESTING:
            raise MissionError(source, f"YAML nested too deeply (at most {MAX_NESTING} levels)", line)
        else:
            node = cls(tag, [], event.start_mark, None, flow_style=event.flow_style)
        if open_nodes:
            parent = open_nodes[-1]
            parent.value.append(node)
            if parent is checkpoints and len(parent.value) > MAX_CHECKPOINTS:
                raise _too_many(source, line, "checkpoints")
            if (
                parent is root
                and cls is yaml.SequenceNode
                and isinstance(parent, yaml.MappingNode)
                and len(parent.value) % 2 == 0  # the node is a value; its key is just before it
                and parent.value[-2].value == "checkpoints"
            ):
                checkpoints = node
        else:
            root = node
        if cls is not yaml.ScalarNode:
            open_nodes.append(node)


def _bad_yaml_scalar(loader: Any, root: yaml.Node) -> yaml.Node | None:
    """The first scalar the constructor cannot turn into a value (only called once construction failed)."""
    # the failed construction left its half-built nodes marked as in progress; start from a clean slate
    loader.constructed_objects, loader.recursive_objects = {}, {}
    todo = [root]
    while todo:
        node = todo.pop()
        if isinstance(node, yaml.ScalarNode):
            try:
                loader.construct_object(node)
            except (ValueError, TypeError, KeyError, AttributeError, OverflowError):
                return node
        elif isinstance(node, yaml.SequenceNode):
            todo.extend(reversed(node.value))
        else:
            todo.extend(n for pair in reversed(node.value) for n in reversed(pair))
    return None


def _yaml_lines(root: yaml.Node | None) -> dict[tuple, int]:
    """Key path → 1-based line (of the key, for a mapping entry), so field errors can name their line.

    A walk with its own stack: the composer has bounded depth and size, and no aliases, so this is linear."""
    out: dict[tuple, int] = {}
    todo: list[tuple[tuple, yaml.Node]] = [((), root)] if root is not None else []
    while todo:
        path, node = todo.pop()
        out.setdefault(path, node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                key = (*path, str(k.value))
                out[key] = k.start_mark.line + 1
                todo.append((key, v))
        elif isinstance(node, yaml.SequenceNode):
            todo.extend(((*path, i), v) for i, v in enumerate(node.value))
    return out
