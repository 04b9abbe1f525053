"""Scan: turn in place in steps, and after each step wait for a plan from a frame taken at rest; done when
a plan leads toward the goal, failed after a full turn."""

from __future__ import annotations

from genie.geometry.geo import wrap_pi
from genie.navigation.behaviors.base import Done, NavigationContext, Outcome
from genie.navigation.control.commands import STOP, turn_command
from genie.navigation.localization import Pose


class Scan:
    name = "scan"

    def start(self, ctx: NavigationContext, pose: Pose) -> bool:
        rc = ctx.cfg.recovery
        self.step = 0
        self.yaw = float(ctx.odom_now()[2]) + rc.scan_step_rad
        self.wait_after: float | None = None  #: rover time after which a frame shows the new heading
        self.until = ctx.now() + rc.scan_timeout_s
        return True

    async def tick(self, ctx: NavigationContext, pose: Pose) -> Outcome:
        rc = ctx.cfg.recovery
        if ctx.now() > self.until:
            return Done(False)
        if self.wait_after is None:
            err = float(wrap_pi(self.yaw - ctx.odom_now()[2]))
            if abs(err) > rc.scan_turn_tolerance_rad:
                return turn_command(err, ctx.ctl, "scan: turn")
            self.wait_after = ctx.rover_now() + ctx.cfg.control.settle_s
            return STOP
        plan = ctx.plan
        if plan is None or ctx.plan_frame_t < self.wait_after:
            return STOP
        if plan.ok and abs(plan.heading_at(rc.scan_accept_at_m) - plan.goal_bearing_rad) < rc.scan_accept_rad:
            path, frame_t = ctx.path_odom, ctx.plan_frame_t
            return Done(True, then=lambda: ctx.sng.new_plan(path, frame_t))
        self.step += 1
        if self.step >= rc.scan_steps:
            return Done(False)
        self.yaw += rc.scan_step_rad
        self.wait_after = None
        return STOP
