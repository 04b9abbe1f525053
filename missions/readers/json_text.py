"""JSON text for the JSON-based formats (SDK checkpoints, QGroundControl plans), parsed only once its nesting
is known to be bounded: ``json.loads`` recurses, and a file of brackets would otherwise end in a RecursionError."""

from __future__ import annotations

import json
import re
from itertools import accumulate
from typing import Any

from missions.model import MissionError
from missions.readers.common import MAX_NESTING

#: what check_json_depth strips before counting brackets: escape pairs first (so an escaped quote cannot end a
#: string early), then strings (brackets inside them are text), then everything but brackets and line ends
_JSON_ESCAPE = re.compile(r"\\.", re.DOTALL)
_JSON_STRING = re.compile(r'"[^"]*"')
_JSON_NOT_BRACKET = re.compile(r"[^\[\]{}\n]+")
_JSON_STEP = {"[": 1, "{": 1, "]": -1, "}": -1, "\n": 0}


def check_json_depth(text: str, source: str) -> None:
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


def load_json(text: str, source: str) -> Any:
    if not text.strip():
        raise MissionError(source, "the file is empty")
    check_json_depth(text, source)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionError(source, f"not valid JSON: {exc.msg} (column {exc.colno})", exc.lineno) from None
