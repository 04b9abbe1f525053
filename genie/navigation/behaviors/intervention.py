"""Intervention request: the last resort. The robot stops and the operator is asked; when they take over
and hand back, dead ends near here are forgotten (their judgement wins) and the escalation starts afresh.
Nobody answering ends the run stuck."""

from __future__ import annotations

from genie.navigation.behaviors.base import ABORT, Done, NavigationContext, Outcome
from genie.navigation.control.commands import STOP
from genie.navigation.localization import Pose


class InterventionRequest:
    name = "intervention"

    def start(self, ctx: NavigationContext, pose: Pose) -> bool:
        return True

    async def tick(self, ctx: NavigationContext, pose: Pose) -> Outcome:
        info = {"east_m": pose.east_m, "north_m": pose.north_m, "checkpoint": ctx.goal.index + 1}
        ctx.count_intervention()
        ctx.event("intervention_requested", **info)
        await ctx.send(STOP)
        if not await ctx.ask_operator(info):
            return ABORT
        ctx.escalation.resolved()
        if ctx.map is not None:
            ctx.map.clear_dead_ends_near(pose.east_m, pose.north_m, ctx.cfg.recovery.intervention_clear_m)
        return Done(True)
