"""Reading the rover: telemetry into the pose filter, the trajectory and the local map; new frames only.

Telemetry and frames count as a sign of life only when they are new (an SDK repeats its last telemetry and
answers 503 for frames while its robot is gone). The IMU tells a flip; the rover's speed feeds the stall
watch; the measured turn response retunes the controllers.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from genie.navigation.mapping.local_map import LocalMap
from genie.rover.base import Frame, Telemetry

if TYPE_CHECKING:
    from genie.navigation.navigator import Navigator


class Sensing:
    def __init__(self, nav: Navigator) -> None:
        self.nav = nav
        self.reset()

    def reset(self) -> None:
        now = self.nav.now()
        self.last_telemetry: Telemetry | None = None
        self.rover_offset: float | None = None  #: rover clock − our clock
        self.last_frame_ts: float | None = None
        self.last_new_frame = now
        self.speed = 0.0  #: |speed| the rover last reported (m/s)
        self.speed_t = -math.inf  #: when it did (a rover that never does: no stall watch)
        self._last_xy: tuple[float, float] | None = None
        self._telemetry_polled = self._frame_polled = -math.inf

    def stale_s(self) -> float:
        """Seconds since the last new frame."""
        return self.nav.now() - self.last_new_frame

    async def poll(self, tick_start: float) -> Frame | None:
        """Telemetry and a frame when their poll periods are due; the new frame, if one came."""
        cfg = self.nav.cfg
        if tick_start - self._telemetry_polled >= cfg.telemetry_poll_s:
            self._telemetry_polled = tick_start
            await self.poll_telemetry()
        if self.nav.result.flipped:
            return None
        if tick_start - self._frame_polled >= cfg.frame_poll_s:
            self._frame_polled = tick_start
            return await self.poll_frame()
        return None

    async def poll_telemetry(self) -> None:
        nav = self.nav
        tel: Telemetry | None = await nav.link.request(nav.rover.telemetry(), proves_alive=False)
        if tel is None:
            return
        prev = self.last_telemetry
        fresh = tel.timestamp is None or prev is None or tel.timestamp != prev.timestamp
        if fresh:
            nav.link.alive()
        self.last_telemetry = tel
        if tel.timestamp is not None:
            self.rover_offset = float(tel.timestamp) - nav.now()
        nav.loc.update(tel)
        if fresh and nav.cfg.response.enabled:
            self._observe_response()
        if tel.speed is not None:
            self.speed = abs(float(tel.speed))
            self.speed_t = nav.now()
        rows = [a for a in tel.accels if isinstance(a, list | tuple) and len(a) >= 4]
        if len(rows) >= 10 and float(np.mean([a[0] for a in rows[-20:]])) < nav.cfg.exits.flip_accel_g:
            nav.result.flipped = True
        pose = nav.loc.pose
        if pose is None:
            return
        if nav.map is None:
            nav.map = LocalMap(centre_xy=(pose.east_m, pose.north_m))
        nav.map.visit(pose.east_m, pose.north_m)
        nav.perception.remember_pose(nav.rover_now(), nav.loc.odom_at(nav.rover_now()), pose)
        if self._last_xy is not None:
            nav.result.distance_m += math.hypot(pose.east_m - self._last_xy[0], pose.north_m - self._last_xy[1])
        self._last_xy = (pose.east_m, pose.north_m)
        t = nav.now() - nav.t0
        traj = nav.result.trajectory
        if not traj or t - traj[-1][0] >= nav.cfg.trajectory_every_s:
            traj.append([round(t, 2), round(pose.east_m, 3), round(pose.north_m, 3), round(pose.yaw_rad, 4)])

    async def poll_frame(self) -> Frame | None:
        nav = self.nav
        frame: Frame | None = await nav.link.request(nav.rover.frame(), proves_alive=False)
        if frame is None:
            return None
        if self.last_frame_ts is not None and frame.timestamp <= self.last_frame_ts:
            return None
        nav.link.alive()
        self.last_frame_ts = frame.timestamp
        self.last_new_frame = nav.now()
        nav.result.frames += 1
        return frame

    def _observe_response(self) -> None:
        nav = self.nav
        nav.response.observe(nav.now(), nav.loc.w)
        rate = nav.response.yaw_rate_per_unit
        if abs(rate - nav.ctl.nominal_yaw_rate_rps) > 0.02 * rate:
            nav.set_control(replace(nav.cfg.control, nominal_yaw_rate_rps=rate))
