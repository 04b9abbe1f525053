"""The SDK's link to the rover: command delivery, its latency and losses, and the dead-man watchdog.

A command reaches the rover one latency later (or is lost) and only a *delivered* command refreshes
the watchdog, exactly as the SDK's confirmed deliveries do. The link's random generator is shared
with the telemetry feed and the cameras (their messages cross the same link), so every draw from it
must stay in the order the simulation step makes them for a lock-step run to repeat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from genie.sim.drive_command import DriveCommand
from genie.sim.faults import FaultSchedule
from genie.sim.scenarios import Scenario


@dataclass
class Counters:
    commands_received: int = 0
    commands_delivered: int = 0
    commands_lost: int = 0
    watchdog_stops: int = 0
    frames_captured: int = 0
    frames_dropped: int = 0
    frames_late: int = 0
    telemetry_sent: int = 0
    telemetry_lost: int = 0
    #: the longest time between two commands reaching the SDK while the earlier one asked the rover to move:
    #: how long the rover ran on a stale command (the watchdog's concern), in simulated seconds
    longest_moving_gap_s: float = 0.0


class SimulatedLink:
    """Commands in flight to the rover and the one it is executing."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator, faults: FaultSchedule, counters: Counters) -> None:
        self.scenario = scenario
        self.rng = rng
        self.faults = faults
        self.counters = counters
        self.cmd = DriveCommand()
        self.pending: list[tuple[float, DriveCommand]] = []
        self.last_delivered_t: float | None = None
        self.last_received_t: float | None = None
        self.last_received_moving = False
        self.stop_pending = False

    def received(self, cmd: DriveCommand, t: float) -> None:
        """A command reached the SDK at ``t``: note it, and how long the rover drove on the one before."""
        if self.last_received_t is not None and self.last_received_moving:
            gap = t - self.last_received_t
            self.counters.longest_moving_gap_s = max(self.counters.longest_moving_gap_s, round(gap, 4))
        self.last_received_t = t
        self.last_received_moving = cmd.moving

    def down(self, t: float) -> bool:
        return self.faults.active("link_down", t) is not None

    def latency(self, now: float) -> float:
        """One trip's delay in seconds; a latency spike is judged at ``now``, when the message is sent."""
        lk = self.scenario.link
        lat = lk.latency_ms + self.rng.uniform(-1, 1) * lk.jitter_ms
        spike = self.faults.active("latency_spike", now)
        if spike:
            lat += spike.latency_ms
        return max(0.0, lat) / 1000.0

    def deliver(self, t: float, down: bool) -> None:
        """The commands that reach the rover by ``t``, then the SDK's watchdog, in simulation time."""
        if self.pending and not down:
            keep = []
            for arrival, c in self.pending:
                if arrival <= t:
                    self.cmd = c
                    self.last_delivered_t = arrival
                    self.counters.commands_delivered += 1
                else:
                    keep.append((arrival, c))
            self.pending = keep
        wd = self.scenario.watchdog_s
        if wd > 0 and self.cmd.moving and self.last_delivered_t is not None and t - self.last_delivered_t >= wd:
            self.cmd = DriveCommand(0.0, 0.0, self.cmd.lamp)
            self.counters.watchdog_stops += 1
            self.stop_pending = down
        if self.stop_pending and not down:
            self.stop_pending = False
            self.last_delivered_t = t

    def send(self, c: DriveCommand, now: float) -> None:
        """Queue a command the SDK accepted (it may still be lost on the way)."""
        if self.rng.random() < self.scenario.link.loss:
            self.counters.commands_lost += 1
        else:
            # the SDK's link to the rover is an ordered channel: jitter delays, never reorders
            arrival = now + self.latency(now)
            if self.pending:
                arrival = max(arrival, self.pending[-1][0])
            self.pending.append((arrival, c))

    def confirm_stop(self, now: float) -> bool:
        """The SDK's own stop before the final checkpoint / end of mission; False when it cannot be confirmed."""
        if self.down(now):
            return False
        self.cmd = DriveCommand(0.0, 0.0, self.cmd.lamp)
        self.pending = []
        self.last_delivered_t = now
        self.stop_pending = False
        return True
