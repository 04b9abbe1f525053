"""The native YAML mission format (``missions/examples/README.md``): the only format that carries everything a
mission can say (names, ids, radii, difficulty points, rules, time limit, simulator scenario), so it is the
one whose fields are checked one by one, each error naming its line."""

from __future__ import annotations

from typing import Any

from missions.model import MAX_CHECKPOINTS, Mission, MissionError
from missions.readers.common import finish_mission, make_checkpoint, parse_number, too_many_checkpoints
from missions.readers.yaml_loading import load_yaml, yaml_lines

#: a mission longer than a day is a typo (1e308 would overflow every clock it meets)
MAX_TIME_LIMIT_S = 86_400.0
_NATIVE_KEYS = {"name", "description", "radius_m", "points", "rules", "time_limit_s", "scenario", "checkpoints"}
_NATIVE_CP_KEYS = {"lat", "lon", "latitude", "longitude", "name", "id", "radius_m"}


def read_yaml(text: str, source: str = "<yaml>") -> Mission:
    """The native format (``missions/examples/README.md``): name, checkpoints with optional names/ids/radii,
    default radius, difficulty points, rules, time limit, simulator scenario."""
    if not text.strip():
        raise MissionError(source, "the file is empty")
    data, node = load_yaml(text, source)
    if not isinstance(data, dict):
        raise MissionError(source, f"the top level must be a mapping, got {type(data).__name__}", 1)
    lines = yaml_lines(node)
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
        raise too_many_checkpoints(source, lines.get(("checkpoints", MAX_CHECKPOINTS)), "checkpoints")
    kw: dict[str, Any] = {}
    for key, kind in (("name", str), ("description", str), ("rules", str), ("scenario", str)):
        if key in data and data[key] is not None:
            if not isinstance(data[key], kind):
                raise MissionError(source, f"must be text, got {data[key]!r}", lines.get((key,)), key)
            kw[key] = data[key]
    if "radius_m" in data:
        kw["radius_m"] = parse_number(source, data["radius_m"], "radius_m", lines.get(("radius_m",)), "radius_m")
        if not 0 < kw["radius_m"] <= 500:
            raise MissionError(source, "must be in (0, 500]", lines.get(("radius_m",)), "radius_m")
    if "points" in data:
        pts = data["points"]
        if isinstance(pts, bool) or not isinstance(pts, int) or not 1 <= pts <= 10:
            raise MissionError(source, f"must be an integer 1..10, got {pts!r}", lines.get(("points",)), "points")
        kw["points"] = pts
    if data.get("time_limit_s") is not None:
        tl = parse_number(source, data["time_limit_s"], "time_limit_s", lines.get(("time_limit_s",)), "time_limit_s")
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
        points.append(
            make_checkpoint(source, i + 1, lat, lon, line, fld, id=cid, name=str(name), radius_m=c.get("radius_m"))
        )
    return finish_mission(source, "yaml", points, **kw)
