"""GPX 1.1: one route (``<rte>``) whose ``<rtept>`` are the checkpoints, in order.

Carries: the mission name (``<metadata><name>``), each checkpoint's latitude, longitude and name, and its
acceptance radius in the point's ``<extensions>`` as ``<genie:radius_m>`` (GPX has no radius field; other
tools keep or drop the extension, the reader takes it back). It cannot carry rules, points, time limit,
scenario or checkpoint ids: the reader uses the ERC rules and no ids. Names lose control characters XML
cannot hold, line breaks and surrounding spaces (the reader strips a name's ends).
"""

from __future__ import annotations

from xml.sax.saxutils import escape, quoteattr

from missions.model import Mission
from missions.writers.common import number, radius_of, xml_text

GENIE_NS = "urn:genie-mission-control:gpx:1"


def write_gpx(mission: Mission) -> str:
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<gpx version="1.1" creator="GeNIE Mission Control" xmlns="http://www.topografix.com/GPX/1/1" '
        f"xmlns:genie={quoteattr(GENIE_NS)}>",
    ]
    name = xml_text(mission.name)
    if name:
        lines.append(f"  <metadata><name>{escape(name)}</name></metadata>")
    lines.append("  <rte>")
    for cp in mission.checkpoints:
        parts = [f"    <rtept lat={quoteattr(number(cp.latitude))} lon={quoteattr(number(cp.longitude))}>"]
        cp_name = xml_text(cp.name)
        if cp_name:
            parts.append(f"<name>{escape(cp_name)}</name>")
        parts.append(f"<extensions><genie:radius_m>{number(radius_of(mission, cp))}</genie:radius_m></extensions>")
        parts.append("</rtept>")
        lines.append("".join(parts))
    lines += ["  </rte>", "</gpx>", ""]
    return "\n".join(lines)
