"""Stuck detection: no path for several plans, no progress along the route for a while, repeated
collision-guard stops, or a collision the camera missed (the stall watch saw the robot held)."""

from __future__ import annotations

import math
from collections import deque

from genie.navigation.config import RecoveryConfig


class StuckDetector:
    """Fed every cycle; :meth:`check` names the reason when the robot is stuck."""

    def __init__(self, cfg: RecoveryConfig) -> None:
        self.cfg = cfg
        self.reset(0.0)

    def reset(self, now: float) -> None:
        self.no_path = 0
        self.best_dist = math.inf
        self.best_t = now
        self.guard_times: deque[float] = deque()
        self.collided = False

    def rebase(self, goal_dist_m: float) -> None:
        """The way to the goal turned out longer than thought: measure progress from this distance
        (the no-progress clock keeps running)."""
        self.best_dist = goal_dist_m

    def on_plan(self, ok: bool) -> None:
        self.no_path = 0 if ok else self.no_path + 1

    def on_guard(self, now: float) -> None:
        self.guard_times.append(now)

    def on_collision(self) -> None:
        """A collision the camera missed: stuck at once."""
        self.collided = True

    def check(self, now: float, goal_dist_m: float | None) -> str | None:
        c = self.cfg
        if self.collided:
            self.collided = False
            return "collision"
        if self.no_path >= c.no_path_cycles:
            return "no_path"
        while self.guard_times and now - self.guard_times[0] > c.guard_window_s:
            self.guard_times.popleft()
        if len(self.guard_times) >= c.guard_trips:
            return "collision_guard"
        if goal_dist_m is not None:
            if goal_dist_m < self.best_dist - c.progress_m:
                self.best_dist, self.best_t = goal_dist_m, now
            elif now - self.best_t > c.no_progress_s:
                return "no_progress"
        return None
