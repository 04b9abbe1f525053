"""The SDK's checkpoint protocol: which checkpoints a run drives, and reporting them.

Setup takes the SDK's own list when it has one (starting the mission when the SDK gates on it, resuming
after the last scanned checkpoint), with the mission file's radii; else the mission file's. A checkpoint
is reported once the fused pose is well inside its radius; a refusal that names the SDK's radius teaches
it. Before the final report the robot is stopped, because the SDK ends its session on success and
refuses commands after it.
"""

from __future__ import annotations

import re
from collections.abc import Awaitable, Callable
from typing import Any

from genie.navigation.clock import Clock
from genie.navigation.config import CheckpointConfig
from genie.navigation.control.commands import STOP, Command
from genie.navigation.goal import GoalTracker
from genie.navigation.types import NavigatorError, RunResult, Target
from genie.rover.base import CheckpointList, MissionNotStarted, Rover, RoverError, RoverUnavailable

_RADIUS_RE = re.compile(r"within\s+([0-9.]+)\s*met", re.I)


class CheckpointProtocol:
    def __init__(
        self,
        rover: Rover,
        goal: GoalTracker,
        cfg: CheckpointConfig,
        clock: Clock,
        result: RunResult,
        event: Callable[..., None],
        send: Callable[[Command], Awaitable[None]],
        on_reached: Callable[[], None],
    ) -> None:
        self.rover, self.goal, self.cfg, self.clock = rover, goal, cfg, clock
        self.result, self.event, self.send, self.on_reached = result, event, send, on_reached
        self.reset(clock.now())

    def reset(self, t0: float) -> None:
        """A new run, started at ``t0`` on the clock (reached times count from there)."""
        self.t0 = t0
        self.last_attempt = -float("inf")
        self.final_stopping_since: float | None = None  #: stopping before the final report since

    async def setup(self, mission_targets: list[Target], start_index: int) -> None:
        """Decide the checkpoints and the first one to drive to (raises :class:`NavigatorError`)."""
        cl = None
        try:
            cl = await self.rover.checkpoints()
        except MissionNotStarted:
            start = getattr(self.rover, "start_mission", None)
            if start is None:
                raise NavigatorError("the SDK gates on /start-mission but this rover cannot start it") from None
            cl = await start()
            self.event("mission_started")
        except RoverUnavailable:
            raise
        except RoverError as exc:  # no mission configured on the SDK: drive the mission file's checkpoints
            if not mission_targets:
                raise NavigatorError(f"the rover has no mission ({exc}) and no mission file was given") from None
        g = self.goal
        if cl is not None and cl.checkpoints:
            self.result.sdk_mission = True
            g.targets, g.index = self._sdk_targets(cl, mission_targets)
        else:
            if not mission_targets:
                raise NavigatorError("no checkpoints: the SDK lists none and no mission file was given")
            g.targets = list(mission_targets)
            g.index = min(max(0, start_index), len(g.targets))
        self.result.checkpoints_total = len(g.targets)
        self.result.checkpoints_reached = g.index
        self.event("setup", sdk_mission=self.result.sdk_mission, checkpoints=len(g.targets), start_index=g.index)

    @staticmethod
    def _sdk_targets(cl: CheckpointList, mission_targets: list[Target]) -> tuple[list[Target], int]:
        targets = [Target(c.sequence, c.latitude, c.longitude) for c in cl.checkpoints]
        index = next((i for i, t in enumerate(targets) if t.sequence > cl.latest_scanned_checkpoint), 0)
        if cl.latest_scanned_checkpoint >= len(targets):
            index = len(targets)
        if mission_targets:
            radii = {t.sequence: t.radius_m for t in mission_targets}
            targets = [Target(t.sequence, t.latitude, t.longitude, radii.get(t.sequence)) for t in targets]
        return targets, index

    async def step(self, recovering: bool, speed_mps: float) -> bool:
        """Report the checkpoint when inside its radius; True when the mission is complete."""
        g, cfg = self.goal, self.cfg
        d = g.target_distance()
        if d is None:
            return False
        radius = g.radius()
        margin = cfg.stuck_margin_m if recovering else cfg.margin_m
        attempt_at = max(radius - margin, min(cfg.min_attempt_m, radius * 0.5))
        if d > attempt_at:
            self.final_stopping_since = None
            return False
        if not self.result.sdk_mission:
            if d <= radius * cfg.local_reach_fraction:
                self.reached()
            return g.done
        now = self.clock.now()
        if now - self.last_attempt < cfg.retry_s:
            return False
        if g.index == len(g.targets) - 1 and not await self._stopped_for_final(now, speed_mps):
            return False
        self.last_attempt = now
        try:
            res = await self.rover.checkpoint_reached()
        except (RoverUnavailable, RoverError) as exc:
            if isinstance(exc, MissionNotStarted):
                raise
            self.event("checkpoint_error", error=str(exc))
            self.final_stopping_since = None
            return False
        if res.reached:
            self.reached(sdk_message=res.message)
            if res.mission_completed or g.done:
                g.index = len(g.targets)
                return True
            return False
        m = _RADIUS_RE.search(res.message or "")
        if m:
            g.radius_known = float(m.group(1))
        self.final_stopping_since = None
        self.event("checkpoint_too_far", sdk_distance_m=res.distance_m, fused_distance_m=round(d, 2))
        return False

    async def _stopped_for_final(self, now: float, speed_mps: float) -> bool:
        """Stop before the final report; True once stopped (or waited long enough)."""
        if self.final_stopping_since is None:
            self.final_stopping_since = now
            await self.send(STOP)
            return False
        await self.send(STOP)
        if speed_mps > self.cfg.stopped_speed_mps and now - self.final_stopping_since < self.cfg.final_stop_wait_s:
            return False
        self.result.stopped_before_final_report = True
        return True

    def reached(self, **info: Any) -> None:
        g = self.goal
        t = g.targets[g.index]
        self.result.reached_times_s.append(round(self.clock.now() - self.t0, 2))
        g.index += 1
        self.result.checkpoints_reached = g.index
        g.reset()
        self.on_reached()
        self.event("checkpoint_reached", sequence=t.sequence, **info)
