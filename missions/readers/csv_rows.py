"""CSV missions: one ``lat,lon[,name]`` checkpoint a line, the way a spreadsheet or a quick script writes a
route; a header may name and reorder the columns, and add a ``radius_m`` column (acceptance radius, metres;
an empty cell = the mission's default)."""

from __future__ import annotations

import csv
import io

from missions.model import MAX_CHECKPOINTS, Mission, MissionCheckpoint, MissionError
from missions.readers.common import finish_mission, make_checkpoint, too_many_checkpoints


def read_csv(text: str, source: str = "<csv>") -> Mission:
    """``lat,lon[,name]`` per line; an optional header (lat/latitude, lon/lng/longitude, name, radius_m);
    ``#`` comments."""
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
            names = {
                "lat": ("lat", "latitude"),
                "lon": ("lon", "lng", "long", "longitude"),
                "name": ("name", "label"),
                "radius": ("radius_m", "radius"),
            }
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
        radius = cells[c["radius"]] if "radius" in c and c["radius"] < len(cells) and cells[c["radius"]] else None
        if len(points) >= MAX_CHECKPOINTS:
            raise too_many_checkpoints(source, lineno)
        points.append(
            make_checkpoint(
                source, len(points) + 1, cells[c["lat"]], cells[c["lon"]], lineno, name=name, radius_m=radius
            )
        )
    return finish_mission(source, "csv", points)
