"""The SDK's checkpoints JSON: the list the competition backend hands out, and its /start-mission reply that
nests the same list one level deeper."""

from __future__ import annotations

from missions.model import MAX_CHECKPOINTS, Mission, MissionError
from missions.readers.common import finish_mission, make_checkpoint
from missions.readers.json_text import load_json


def read_sdk_json(text: str, source: str = "<json>") -> Mission:
    """``{"checkpoints_list": [{id, sequence, latitude, longitude}], ...}`` (also the /start-mission reply)."""
    data = load_json(text, source)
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
        make_checkpoint(source, k + 1, c["latitude"], c["longitude"], fld=fld, id=cid, name=str(c.get("name", "")))
        for k, (_s, c, fld, cid) in enumerate(rows)
    ]
    return finish_mission(source, "sdk-json", points)
