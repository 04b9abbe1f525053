"""What the simulator says about itself: the SDK's ``/status`` body and the simulator-only true state.

Both read across the rover's parts (link, cameras, telemetry, dynamics), so they are assembled here
from a :class:`~genie.sim.simulator.Simulator` rather than by any one of those parts.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from genie.geometry.geo import wrap_360
from genie.sim import materials as M

if TYPE_CHECKING:
    from genie.sim.simulator import Simulator

_NO_REAR_CAMERA = {
    "loop_running": False,
    "latest_frame_age_s": None,
    "captures_total": 0,
    "failures_total": 0,
    "last_error": "Rear camera is not available",
}


def _video_status(sim: Simulator) -> dict:
    video = {}
    for name, cam in sim.cameras.items():
        age = None if cam.latest is None else round(sim.t - cam.latest.capture_t, 3)
        video[name] = {
            "loop_running": True,
            "latest_frame_age_s": age,
            "captures_total": cam.captures,
            "failures_total": cam.failures,
            "last_error": cam.last_error,
        }
    if "rear" not in video:
        video["rear"] = dict(_NO_REAR_CAMERA)
    return video


def sdk_status(sim: Simulator) -> dict:
    """The SDK's ``/status``: browser, RTM link, video loops and telemetry ingest, as the SDK reports them."""
    link = sim.link
    down = link.down(sim.t)
    c = sim.counters
    telemetry_t = sim.feed.telemetry_t
    return {
        "browser_ready": True,
        "browser_error": None,
        "mission_started": sim.mission.session is not None,
        "rtm": {
            "ready": not down,
            "aborted": False,
            "dispatched": c.commands_received,
            "delivered": c.commands_delivered,
            "failed": c.commands_lost,
            "last_error": "rover link is down" if down else None,
            "last_delivered_at": None if link.last_delivered_t is None else sim.epoch(link.last_delivered_t),
        },
        "video": _video_status(sim),
        "ingest_connected": not down,
        "ingest_connections": 0 if down else 1,
        "telemetry_age_s": None if telemetry_t is None else round(sim.t - telemetry_t, 3),
    }


def true_state(sim: Simulator) -> dict:
    """``/sim/state``: the rover's true pose, motion and contacts, the command it executes, the counters."""
    s = sim.state
    cmd = sim.link.cmd
    lat, lon = sim.world.frame.to_latlon(s.x, s.y)
    return {
        "sim_time_s": round(sim.t, 4),
        "timestamp": sim.epoch(),
        "clock": sim.clock.describe(),
        "scenario": sim.scenario.name,
        "profile": sim.profile.name,
        "east_m": s.x,
        "north_m": s.y,
        "yaw_rad": s.yaw,
        "heading_deg": float(wrap_360(90.0 - math.degrees(s.yaw))),
        "latitude": float(lat),
        "longitude": float(lon),
        "speed_mps": s.v,
        "yaw_rate_rps": s.w,
        "surface": M.MATERIALS[s.material].name,
        "collisions": s.collisions,
        "in_contact": s.in_contact,
        "flipped": s.flipped,
        "flip_reason": s.flip_reason,
        "odometer_m": s.odometer_m,
        "command": {"linear": cmd.linear, "angular": cmd.angular, "lamp": cmd.lamp},
        "watchdog_stops": sim.counters.watchdog_stops,
        "stop_pending": sim.link.stop_pending,
        "counters": sim.counters.__dict__.copy(),
        "checkpoints_enu": sim.world.checkpoints_xy.tolist(),
        "faults": [f.kind for f in sim.faults.active_at(sim.t)],
    }
