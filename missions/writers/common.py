"""What the writers share: how a number and a name are put into text so the readers get them back."""

from __future__ import annotations

import re

from missions.model import Mission, MissionCheckpoint

#: characters XML 1.0 cannot hold at all (not even escaped) and line breaks a one-line field cannot hold
_XML_INVALID = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff]")
_LINE_BREAKS = re.compile(r"[\r\n\u2028\u2029\x85\x0b\x0c\x1c\x1d\x1e]+")


def number(value: float) -> str:
    """``repr`` of a float: the shortest text that reads back as exactly the same float."""
    v = float(value)
    return repr(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v)


def one_line(text: str) -> str:
    """A name for a one-line field (a CSV cell, an XML element the reader strips): line breaks become spaces
    and the ends are trimmed, as the readers trim them."""
    return _LINE_BREAKS.sub(" ", text).strip()


def xml_text(text: str) -> str:
    """A name XML 1.0 can hold: control characters it forbids are dropped, lines joined."""
    return one_line(_XML_INVALID.sub("", text))


def radius_of(mission: Mission, cp: MissionCheckpoint) -> float:
    """The radius the checkpoint is scored with (its own, else the mission's): formats with no mission-wide
    default get each checkpoint's effective radius, so the mission reads back with the same radii."""
    return mission.radius_for(cp)
