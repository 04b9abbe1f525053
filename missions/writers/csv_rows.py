"""CSV: a ``lat,lon,name,radius_m`` header, then one checkpoint a row, in order.

Carries: latitude, longitude, name (quoted as CSV quotes it: commas and quotes are safe) and each
checkpoint's acceptance radius. It cannot carry the mission's name, rules, points, time limit, scenario or
checkpoint ids: the reader names the mission after the file, uses the ERC rules and no ids. A name's line
breaks become spaces and its ends are trimmed (the reader reads one line a row and strips each cell).
"""

from __future__ import annotations

import csv
import io

from missions.model import Mission
from missions.writers.common import number, one_line, radius_of


def write_csv(mission: Mission) -> str:
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["lat", "lon", "name", "radius_m"])
    for cp in mission.checkpoints:
        w.writerow([number(cp.latitude), number(cp.longitude), one_line(cp.name), number(radius_of(mission, cp))])
    return out.getvalue()
