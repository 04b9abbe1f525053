"""QGroundControl ``.plan``: one ``MAV_CMD_NAV_WAYPOINT`` (16) SimpleItem per checkpoint, in order, in the
global relative-altitude frame (3) at altitude 0, for a ground rover (MAV_TYPE 10).

Carries: latitude, longitude, order and the acceptance radius (the waypoint's param 2, which QGC shows as
"Acceptance radius"); the checkpoint ids become ``doJumpId`` when every checkpoint has one, else the ids are
1..n. It cannot carry names (QGC waypoints have none), the mission name, rules, points, time limit or
scenario: the reader names the checkpoints nothing, the mission after the file and uses the ERC rules.
"""

from __future__ import annotations

import json

from missions.model import Mission
from missions.writers.common import radius_of

MAV_CMD_NAV_WAYPOINT = 16
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_TYPE_GROUND_ROVER = 10


def write_qgc_plan(mission: Mission) -> str:
    cps = mission.checkpoints
    with_ids = bool(cps) and all(cp.id is not None for cp in cps)
    items = [
        {
            "type": "SimpleItem",
            "autoContinue": True,
            "command": MAV_CMD_NAV_WAYPOINT,
            "doJumpId": cp.id if with_ids else i,
            "frame": MAV_FRAME_GLOBAL_RELATIVE_ALT,
            # hold time, acceptance radius, pass radius, yaw (unset), latitude, longitude, altitude
            "params": [0, radius_of(mission, cp), 0, None, cp.latitude, cp.longitude, 0],
            "AMSLAltAboveTerrain": None,
            "Altitude": 0,
            "AltitudeMode": 1,
        }
        for i, cp in enumerate(cps, start=1)
    ]
    home = [cps[0].latitude, cps[0].longitude, 0] if cps else [0, 0, 0]
    plan = {
        "fileType": "Plan",
        "groundStation": "GeNIE Mission Control",
        "version": 1,
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "mission": {
            "cruiseSpeed": 1,
            "firmwareType": 0,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": 1,
            "items": items,
            "plannedHomePosition": home,
            "vehicleType": MAV_TYPE_GROUND_ROVER,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
    }
    return json.dumps(plan, indent=2) + "\n"
