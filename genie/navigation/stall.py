"""Stall watch: commanded to move, but neither rolling nor turning — something the camera did not see
holds the robot (see :class:`~genie.navigation.config.StallConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

from genie.navigation.config import StallConfig
from genie.navigation.control.commands import Command


@dataclass(frozen=True)
class Stall:
    driving: bool  #: a forward drive stalled (else a turn in place, or a drive, that moves nothing: pinned)


class StallWatch:
    def __init__(self, cfg: StallConfig) -> None:
        self.cfg = cfg
        self.since: float | None = None

    def reset(self) -> None:
        self.since = None

    def check(self, now: float, cmd: Command, speed_mps: float, speed_t: float, yaw_rate_rps: float) -> Stall | None:
        """A stall when the robot has been held this long, else None."""
        c = self.cfg
        fresh = now - speed_t < c.speed_fresh_s
        driving = cmd.linear >= c.cmd_mps
        turning = abs(cmd.angular) >= c.pinned_angular and cmd.linear >= 0.0
        still = speed_mps < c.speed_mps and abs(yaw_rate_rps) < c.pinned_yaw_rps
        if not fresh or not (driving or turning) or not still:
            self.since = None
            return None
        if self.since is None:
            self.since = now
            return None
        if now - self.since < c.stall_s:
            return None
        self.since = None
        return Stall(driving)
