"""QGroundControl ``.plan`` files: the navigation waypoints are the route; every other MAVLink command in the
plan is checked and then left out, because it is an action, not a place the rover must reach."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from missions.model import MAX_CHECKPOINTS, Mission, MissionCheckpoint, MissionError
from missions.readers.common import finish_mission, make_checkpoint, short_repr, too_many_checkpoints
from missions.readers.json_text import load_json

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


def read_qgc_plan(text: str, source: str = "<plan>") -> Mission:
    """QGroundControl plan: the navigation waypoints (MAV_CMD 16, spline 82) are the checkpoints, in item order.

    Takeoff, land, return-to-launch, loiter and DO_* items are actions, not places the rover must reach: their
    command and params are checked, but they are not checkpoints. ``plannedHomePosition``, ``geoFence`` and
    ``rallyPoints`` are not on the route and are ignored. A waypoint's param 2 (acceptance radius, metres) is
    the checkpoint's radius when it is set (not 0 or null). Complex items (survey, corridor and structure scans)
    are refused: their waypoints exist only once QGC generates them, and their polygon read as checkpoints
    would be a route nobody planned.
    """
    data = load_json(text, source)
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
            raise MissionError(source, f"unknown item type {short_repr(kind)}", field=f"{fld}.type")
        command = item.get("command")
        if isinstance(command, bool) or not isinstance(command, int):
            raise MissionError(
                source, f"command must be a MAVLink command number, got {short_repr(command)}", field=fld
            )
        nav = command in _QGC_WAYPOINTS
        params = _qgc_params(source, item.get("params"), fld, nav)
        if not nav:
            others.append(_QGC_OTHER.get(command, f"MAV_CMD {command}"))
            continue
        frame = item.get("frame", 3)  # QGC always writes it; a hand-written plan without one means global
        if isinstance(frame, bool) or frame not in _QGC_GLOBAL_FRAMES:
            raise MissionError(
                source,
                f"frame {short_repr(frame)} is not a latitude/longitude frame "
                f"(MAV_FRAME {', '.join(map(str, sorted(_QGC_GLOBAL_FRAMES)))})",
                field=fld,
            )
        if len(points) >= MAX_CHECKPOINTS:
            raise too_many_checkpoints(source, fld=fld)
        jump = item.get("doJumpId")
        cid = jump if isinstance(jump, int) and not isinstance(jump, bool) else None
        # MAV_CMD_NAV_WAYPOINT param 2 is the acceptance radius in metres; QGC writes 0 for "unset"
        accept = params[1] if command == 16 and params[1] else None
        points.append(make_checkpoint(source, len(points) + 1, params[4], params[5], fld=fld, id=cid, radius_m=accept))
    if not points:
        found = f" (found only: {', '.join(dict.fromkeys(others))})" if others else " (the item list is empty)"
        raise MissionError(
            source,
            f"no navigation waypoints (MAV_CMD 16 / 82) in the plan{found}; takeoff, land, return-to-launch, "
            "loiter and DO_* items are not checkpoints",
            field="mission.items",
        )
    return finish_mission(source, "qgc-plan", points, name=Path(source).stem)


def _qgc_params(source: str, params: Any, fld: str, nav: bool) -> list[Any]:
    """A SimpleItem's params: numbers, or null where QGC writes NaN ("unset"); a waypoint needs all seven
    and numbers at 4/5 (latitude/longitude)."""
    if not isinstance(params, list) or (nav and len(params) < 7):
        raise MissionError(source, f"params must be a list of 7 numbers or nulls, got {short_repr(params)}", field=fld)
    for j, v in enumerate(params):
        position = nav and j in (4, 5)
        if (v is None and not position) or (isinstance(v, int | float) and not isinstance(v, bool)):
            continue
        if position:
            what = f"params[{j}] ({'latitude' if j == 4 else 'longitude'}) must be a number"
        else:
            what = f"params[{j}] must be a number or null"
        raise MissionError(source, f"{what}, got {short_repr(v)}", field=fld)
    return params
