"""What every mission reader shares: one checkpoint validation and one finishing check, so every format
rejects the same problems the same way, and the limits no format may exceed."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from missions.model import MAX_CHECKPOINTS, Mission, MissionCheckpoint, MissionError

#: deepest JSON/YAML nesting accepted; a QGC plan needs 6 levels, the native YAML 3
MAX_NESTING = 64


def short_repr(value: Any, limit: int = 60) -> str:
    """``repr()`` cut short: an error message quotes the bad value, not a megabyte of it."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def too_many_checkpoints(source: str, line: int | None = None, fld: str | None = None) -> MissionError:
    """Raised at the first checkpoint past the cap, so an oversize list costs no more to refuse than a full one."""
    return MissionError(source, f"too many checkpoints (at most {MAX_CHECKPOINTS})", line, fld)


def parse_number(source: str, value: Any, what: str, line: int | None, fld: str | None) -> float:
    if isinstance(value, bool) or value is None:
        raise MissionError(source, f"{what} must be a number, got {short_repr(value)}", line, fld)
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            raise MissionError(source, f"{what} must be a number, got {short_repr(value)}", line, fld) from None
    if not isinstance(value, int | float):
        raise MissionError(source, f"{what} must be a number, got {type(value).__name__}", line, fld)
    v = float(value)
    if not math.isfinite(v):
        raise MissionError(source, f"{what} must be finite, got {short_repr(value)}", line, fld)
    return v


def make_checkpoint(
    source: str, seq: int, lat: Any, lon: Any, line: int | None = None, fld: str | None = None, **kw: Any
) -> MissionCheckpoint:
    la = parse_number(source, lat, "latitude", line, fld and f"{fld}.latitude")
    lo = parse_number(source, lon, "longitude", line, fld and f"{fld}.longitude")
    if not -90.0 <= la <= 90.0:
        raise MissionError(source, f"latitude {la:g} is out of range [-90, 90]", line, fld and f"{fld}.latitude")
    if not -180.0 <= lo <= 180.0:
        raise MissionError(source, f"longitude {lo:g} is out of range [-180, 180]", line, fld and f"{fld}.longitude")
    radius = kw.pop("radius_m", None)
    if radius is not None:
        radius = parse_number(source, radius, "radius_m", line, fld and f"{fld}.radius_m")
        if not 0 < radius <= 500:
            raise MissionError(source, f"radius_m must be in (0, 500], got {radius:g}", line, fld and f"{fld}.radius_m")
    return MissionCheckpoint(seq, la, lo, radius_m=radius, **kw)


def finish_mission(source: str, fmt: str, cps: list[MissionCheckpoint], /, **kw: Any) -> Mission:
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
