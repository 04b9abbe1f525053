"""GPX 1.0/1.1 routes, waypoints and tracks, read with expat for line numbers; any DOCTYPE is refused, so no
entity is ever declared or expanded (the way a few hundred bytes of XML become gigabytes).

A point's acceptance radius may ride in its GPX 1.1 ``<extensions>`` as ``<radius_m>`` (any namespace prefix,
e.g. ``<genie:radius_m>``, as :mod:`missions.writers.gpx` writes it); GPX itself has no such field."""

from __future__ import annotations

import math
import xml.parsers.expat
from pathlib import Path
from typing import Any

from missions.model import MAX_CHECKPOINTS, Mission, MissionCheckpoint, MissionError
from missions.readers.common import finish_mission, make_checkpoint, too_many_checkpoints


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
    found, meta_name = _gpx_points(text, source)
    kind = prefer or next((k for k in ("rtept", "wpt", "trkpt") if found[k]), "wpt")
    kind = {"rte": "rtept", "trk": "trkpt"}.get(kind, kind)
    if kind not in found:
        raise MissionError(source, f"prefer must be rte, wpt or trk, got {prefer!r}")
    rows = found[kind]
    if kind != "trkpt" and len(rows) > MAX_CHECKPOINTS:  # a track may hold more: it is thinned first
        raise MissionError(source, f"too many checkpoints: {len(rows)} <{kind}> (at most {MAX_CHECKPOINTS})")
    points: list[MissionCheckpoint] = []
    last: tuple[float, float] | None = None
    for line, attrs, name, radius in rows:
        for key in ("lat", "lon"):
            if key not in attrs:
                raise MissionError(source, f"<{kind}> has no {key} attribute", line, key)
        cp = make_checkpoint(
            source,
            len(points) + 1,
            attrs["lat"],
            attrs["lon"],
            line,
            name="".join(name).strip(),
            radius_m="".join(radius).strip() or None,
        )
        if kind == "trkpt" and last is not None and _approx_m(last, (cp.latitude, cp.longitude)) < 10.0:
            continue
        if len(points) >= MAX_CHECKPOINTS:
            raise too_many_checkpoints(source, line)
        last = (cp.latitude, cp.longitude)
        points.append(cp)
    if kind == "trkpt" and rows:  # keep the track's end
        line, attrs, name, _radius = rows[-1]
        end_pt = make_checkpoint(source, len(points) + 1, attrs["lat"], attrs["lon"], line, name="".join(name).strip())
        if (end_pt.latitude, end_pt.longitude) != (points[-1].latitude, points[-1].longitude):
            points.append(end_pt)
    title = "".join(meta_name).strip() or Path(source).stem
    return finish_mission(source, "gpx", points, name=title)


def _gpx_points(text: str, source: str) -> tuple[dict[str, list[tuple[int, dict, list[str], list[str]]]], list[str]]:
    """Every ``wpt``, ``rtept`` and ``trkpt`` as (line, attributes, name text, radius text), by kind, and the
    name of the file's metadata, route or track: one expat pass, so each point keeps its line for the errors."""
    found: dict[str, list[tuple[int, dict, list[str], list[str]]]] = {"wpt": [], "rtept": [], "trkpt": []}
    stack: list[str] = []
    current: list[Any] = []  # [kind, line, attrs, name-chars, radius-chars]
    meta_name: list[str] = []
    parser = xml.parsers.expat.ParserCreate()

    def local(tag: str) -> str:
        return tag.rsplit("}", 1)[-1].rsplit(":", 1)[-1]

    def start(tag: str, attrs: dict) -> None:
        t = local(tag)
        if t in found:
            current[:] = [t, parser.CurrentLineNumber, attrs, [], []]
        stack.append(t)

    def end(tag: str) -> None:
        t = stack.pop() if stack else local(tag)
        if t in found and current:
            found[t].append((current[1], current[2], current[3], current[4]))
            current.clear()

    def chars(data: str) -> None:
        if stack and stack[-1] == "radius_m" and current and stack[-3:-1] == [current[0], "extensions"]:
            current[4].append(data)
        elif stack and stack[-1] == "name":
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
    return found, meta_name


def _approx_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    """Equirectangular distance: plenty for thinning a track (missions/ imports no heavy geodesy)."""
    k = math.pi / 180.0 * 6_371_000.0
    dx = (b[1] - a[1]) * k * math.cos(math.radians((a[0] + b[0]) / 2))
    return math.hypot(dx, (b[0] - a[0]) * k)
