"""Live reports from a navigator's status, in the mission's frame: telemetry messages and trajectory points.

The navigator works in an ENU frame about its own first fix; the API, the map and the database use the
mission's origin. Everything here converts between the two, from :meth:`Navigator.status` and the cycle's
products only.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from backend.live_messages import TelemetryMsg
from backend.services.run.reports import plain
from genie.geometry.geo import LocalFrame
from genie.navigation import CycleInfo, NavigatorStatus


class MissionFrame:
    def __init__(self, origin: tuple[float, float], gps_sigma_m: float) -> None:
        self.frame = LocalFrame(*origin)
        self.gps_sigma_m = gps_sigma_m

    def enu(self, src: LocalFrame, east_m: Any, north_m: Any) -> tuple[Any, Any]:
        """Points in a navigator's own ENU frame → the mission's ENU frame."""
        lat, lon, _alt = src.to_geodetic(east_m, north_m)
        return self.frame.to_enu(lat, lon)

    def route(self, info: CycleInfo, st: NavigatorStatus) -> np.ndarray | None:
        route, src = info.route_xy, st.frame
        if route is None or src is None or len(route) < 2:
            return None
        e, n = self.enu(src, route[:, 0], route[:, 1])
        return np.stack([np.asarray(e, float), np.asarray(n, float)], axis=1)

    def trajectory(self, points: list[list[float]], src: LocalFrame, offset_s: float) -> list[list[float]]:
        """``[t, east, north, yaw]`` points of a segment → run time and the mission's frame, rounded."""
        arr = np.asarray(points, float)
        e, n = self.enu(src, arr[:, 1], arr[:, 2])
        t = arr[:, 0] + offset_s
        return [
            [round(float(a), 2), round(float(b), 2), round(float(c), 2), round(float(d), 4)]
            for a, b, c, d in zip(t, np.atleast_1d(e), np.atleast_1d(n), arr[:, 3], strict=True)
        ]

    def telemetry(self, t: float, info: CycleInfo, st: NavigatorStatus, dropped: int) -> dict:
        msg: dict[str, Any] = {
            "type": "telemetry",
            "t": round(t, 2),
            "target_index": st.target_index,
            "command": {
                "linear": round(st.command_linear, 3),
                "angular": round(st.command_angular, 3),
                "reason": st.command_reason,
            },
            "frame_age_s": round(max(0.0, st.rover_time - info.frame.timestamp), 3),
            "cycle_ms": None if st.last_cycle_ms is None else round(st.last_cycle_ms, 1),
            "reports_dropped": dropped,
        }
        d = st.distance_to_go_m
        msg["distance_to_go_m"] = None if d is None else round(d, 2)
        p = info.pose
        if p is not None and st.frame is not None:
            e, n = self.enu(st.frame, p.east_m, p.north_m)
            msg.update(
                east_m=round(float(e), 2),
                north_m=round(float(n), 2),
                yaw_rad=round(p.yaw_rad, 4),
                heading_deg=round((90.0 - math.degrees(p.yaw_rad)) % 360.0, 1),
                speed_mps=round(p.speed_mps, 2),
                position_sigma_m=round(p.position_sigma_m, 2),
            )
        tel = st.telemetry
        if tel is not None:
            msg.update(battery=tel.battery, signal_level=tel.signal_level, orientation_deg=tel.orientation_deg)
            msg["gps"] = None
            if tel.has_fix:
                ge, gn = self.frame.to_enu(tel.latitude, tel.longitude)
                msg["gps"] = {
                    "lat": tel.latitude,
                    "lon": tel.longitude,
                    "east_m": round(float(ge), 2),
                    "north_m": round(float(gn), 2),
                    "sigma_m": self.gps_sigma_m,
                    "signal": tel.gps_signal,
                }
        return TelemetryMsg.model_validate(plain(msg)).dump()
