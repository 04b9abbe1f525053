"""Branch: leave along a branch of the last plan not tried from here — or the one a VLM advisor picks —
by following a subgoal a few metres out along it before the route takes over again."""

from __future__ import annotations

import math

import numpy as np

from genie.geometry.geo import wrap_pi
from genie.navigation.behaviors.base import Done, NavigationContext, Outcome
from genie.navigation.control.commands import bearing_of
from genie.navigation.localization import Pose

#: the VLM's coarse actions as turns from the current heading (radians, left +)
VLM_TURNS = {"turn_left": math.pi / 2, "turn_right": -math.pi / 2, "forward": 0.0, "go_back": math.pi}


class Branch:
    name = "branch"

    def start(self, ctx: NavigationContext, pose: Pose) -> bool:
        self.until = ctx.now() + ctx.cfg.recovery.branch_timeout_s
        return True

    async def tick(self, ctx: NavigationContext, pose: Pose) -> Outcome:
        now = ctx.now()
        if now > self.until:
            return Done(False)
        heading = await self.choose(ctx, pose)
        if heading is None:
            return Done(False)

        def follow() -> None:
            d = ctx.cfg.recovery.branch_follow_m
            subgoal = (pose.east_m + d * math.cos(heading), pose.north_m + d * math.sin(heading))
            ctx.goal.set_subgoal(subgoal, now + ctx.cfg.recovery.subgoal_timeout_s)
            assert ctx.map is not None
            ctx.map.mark_tried(pose.east_m, pose.north_m, heading)
            ctx.event("branch_chosen", heading_deg=round(math.degrees(heading), 1))

        return Done(True, then=follow)

    def headings(self, ctx: NavigationContext, pose: Pose) -> list[float]:
        """World yaw of each branch of the last plan (its end point seen from here)."""
        plan = ctx.plan
        if plan is None or not plan.ok:
            return []
        out = []
        for b in plan.branches:
            end = b.path_xy_m[-1]
            out.append(float(wrap_pi(pose.yaw_rad + bearing_of(float(end[0]), float(end[1])))))
        return out

    async def choose(self, ctx: NavigationContext, pose: Pose) -> float | None:
        """World yaw of a branch to try: the VLM's pick when configured, else the untried one nearest the goal."""
        rc = ctx.cfg.recovery
        assert ctx.map is not None
        headings = self.headings(ctx, pose)
        goal = ctx.goal.target_world()
        if ctx.vlm is not None:
            advised = await self._ask_vlm(ctx, pose, headings, goal)
            if advised is not None:
                return advised
        goal_yaw = math.atan2(goal[1] - pose.north_m, goal[0] - pose.east_m) if goal else pose.yaw_rad
        for h in sorted(headings, key=lambda h: abs(float(wrap_pi(h - goal_yaw)))):
            probe = (pose.east_m + rc.branch_probe_m * math.cos(h), pose.north_m + rc.branch_probe_m * math.sin(h))
            if ctx.map.was_tried(pose.east_m, pose.north_m, h, rc.same_place_m, rc.tried_heading_rad):
                continue
            if bool(ctx.map.is_dead(np.array(probe[0]), np.array(probe[1]))):
                continue
            return h
        return None

    async def _ask_vlm(
        self, ctx: NavigationContext, pose: Pose, headings: list[float], goal: tuple[float, float] | None
    ) -> float | None:
        assert ctx.vlm is not None
        situation = f"The robot is stuck ({ctx.stuck_history()})."
        if goal is not None:
            gx, gy = pose.to_robot(*goal)
            situation += (
                f" The goal is {math.hypot(gx, gy):.0f} m away, {math.degrees(bearing_of(gx, gy)):+.0f}° (left +)."
            )
        desc = [f"heading {math.degrees(wrap_pi(h - pose.yaw_rad)):+.0f}° (left +)" for h in headings]
        advice = await ctx.vlm.advise(list(ctx.recent_frames), situation, desc)
        ctx.event("vlm_advice", action=advice.action, branch=advice.branch, reason=advice.reason)
        if not advice.usable:
            return None
        if advice.action == "branch" and advice.branch is not None:
            return headings[advice.branch]
        return float(wrap_pi(pose.yaw_rad + VLM_TURNS[advice.action]))
