"""Where the robot is heading: the checkpoints, the current one, the route to it over the remembered map,
and a recovery's subgoal. The BEV planner aims at :meth:`GoalTracker.goal_world`."""

from __future__ import annotations

import math

from genie.navigation.clock import Clock
from genie.navigation.config import NavigatorConfig
from genie.navigation.localization import Localizer
from genie.navigation.mapping.local_map import LocalMap
from genie.navigation.mapping.route import Route, RoutePlanner
from genie.navigation.stuck import StuckDetector
from genie.navigation.types import Target


class GoalTracker:
    def __init__(self, cfg: NavigatorConfig, loc: Localizer, clock: Clock, stuck: StuckDetector) -> None:
        self.cfg, self.loc, self.clock, self.stuck = cfg, loc, clock, stuck
        self.router = RoutePlanner(cfg.route)
        self.targets: list[Target] = []
        self.index = 0  #: the checkpoint driven to (= checkpoints reached so far)
        self.radius_known: float | None = None  #: the radius the SDK said it uses
        self.reset()

    def reset(self) -> None:
        self.subgoal: tuple[float, float] | None = None
        self.subgoal_until = 0.0
        self.route: Route | None = None  #: to the current checkpoint over the remembered map
        self.route_t = -math.inf

    @property
    def done(self) -> bool:
        return self.index >= len(self.targets)

    def target_world(self, i: int | None = None) -> tuple[float, float] | None:
        """Checkpoint ``i`` (default: the current one) in the navigator's ENU frame; None before a GPS fix."""
        i = self.index if i is None else i
        if self.loc.frame is None or i >= len(self.targets):
            return None
        t = self.targets[i]
        e, n = self.loc.frame.to_enu(t.latitude, t.longitude)
        return float(e), float(n)

    def set_subgoal(self, xy: tuple[float, float], until: float) -> None:
        self.subgoal, self.subgoal_until = xy, until

    def expire_subgoal(self, now: float) -> None:
        """The subgoal is dropped once reached or timed out."""
        sg, pose = self.subgoal, self.loc.pose
        if sg is None or pose is None:
            return
        near = math.hypot(sg[0] - pose.east_m, sg[1] - pose.north_m) < self.cfg.recovery.subgoal_reached_m
        if near or now > self.subgoal_until:
            self.subgoal = None

    def goal_world(self) -> tuple[float, float] | None:
        """Where the BEV planner aims: a recovery subgoal, else a point along the route, else the checkpoint."""
        if self.subgoal is not None:
            return self.subgoal
        target, pose = self.target_world(), self.loc.pose
        if self.route is None or target is None or pose is None:
            return target
        look = self.cfg.route.lookahead_m
        if self.target_distance() <= look:
            return target
        return self.route.ahead_of((pose.east_m, pose.north_m), look)

    def update_route(self, local_map: LocalMap | None) -> None:
        """Replan the route to the checkpoint on the remembered map (at most every ``route.replan_s``)."""
        rc, pose, target = self.cfg.route, self.loc.pose, self.target_world()
        now = self.clock.now()
        if not rc.enabled or pose is None or target is None or local_map is None or now - self.route_t < rc.replan_s:
            return
        self.route_t = now
        here = (pose.east_m, pose.north_m)
        before = self.route.remaining_m(here) if self.route is not None else None
        self.route = self.router.plan(local_map, here, target, previous=self.route)
        grew = (
            self.route is not None
            and before is not None
            and self.route.length_m > before + self.cfg.recovery.route_rebase_m
        )
        if grew:
            # the map learnt that the way was longer (a blocked path, a dead end): progress counts from here
            self.stuck.rebase(self.route.length_m)

    def target_distance(self) -> float | None:
        """Straight-line distance to the current checkpoint."""
        pose, goal = self.loc.pose, self.target_world()
        if pose is None or goal is None:
            return None
        return math.hypot(goal[0] - pose.east_m, goal[1] - pose.north_m)

    def distance_to_go(self) -> float | None:
        """Distance still to go: along the route when there is one, else straight to the checkpoint."""
        pose = self.loc.pose
        if self.route is not None and pose is not None:
            return self.route.remaining_m((pose.east_m, pose.north_m))
        return self.target_distance()

    def radius(self) -> float:
        t = self.targets[self.index]
        return t.radius_m or self.radius_known or self.cfg.checkpoints.radius_m
