"""Backtrack: wall off the place ahead as a dead end and drive back along the trail a few metres, so the
planner picks another way from there."""

from __future__ import annotations

import math

from genie.navigation.behaviors.base import Done, NavigationContext, Outcome
from genie.navigation.control.commands import bearing_of, turn_command, twist_to_command
from genie.navigation.localization import Pose


class Backtrack:
    name = "backtrack"

    def start(self, ctx: NavigationContext, pose: Pose) -> bool:
        rc = ctx.cfg.recovery
        assert ctx.map is not None
        ahead = rc.dead_end_ahead_m
        ctx.map.mark_dead_end(
            pose.east_m + ahead * math.cos(pose.yaw_rad), pose.north_m + ahead * math.sin(pose.yaw_rad),
            rc.dead_end_radius_m,
        )  # fmt: skip
        back = ctx.map.trail_point_back(rc.backtrack_m)
        ctx.event("dead_end_marked", east_m=round(pose.east_m, 2), north_m=round(pose.north_m, 2))
        if back is None:  # no trail yet
            return False
        self.to = back
        self.until = ctx.now() + rc.backtrack_timeout_s
        return True

    async def tick(self, ctx: NavigationContext, pose: Pose) -> Outcome:
        rc = ctx.cfg.recovery
        if ctx.now() > self.until:
            return Done(False)
        tx, ty = self.to
        if math.hypot(tx - pose.east_m, ty - pose.north_m) < rc.backtrack_arrive_m:
            return Done(True)
        gx, gy = (ctx.pose_now() or pose).to_robot(tx, ty)
        b = bearing_of(gx, gy)
        if abs(b) > rc.backtrack_turn_rad:
            return turn_command(b, ctx.ctl, "backtrack: turn")
        if ctx.guard_active:
            return Done(False)
        v = rc.backtrack_speed_fraction * ctx.cfg.control.nominal_speed_mps
        return twist_to_command(v, ctx.ctl.heading_gain * b, ctx.ctl, "backtrack")
