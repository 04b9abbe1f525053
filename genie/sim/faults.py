"""Injected faults: the windows of simulation time in which the link, the GPS or the cameras misbehave.

``POST /sim/faults`` schedules them; the link, the telemetry feed and the cameras ask, step by step,
whether one of a kind is active, so a fault takes effect in simulation time like everything else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from genie.sim.mission import SdkError

FAULT_KINDS = ("link_down", "frames_503", "gps_loss", "latency_spike")


@dataclass
class Fault:
    kind: str
    start: float
    end: float
    latency_ms: float = 0.0


def check_fault_request(kind: str, duration_s: float) -> None:
    """The 400 for an unknown kind or a duration that is not a positive finite number."""
    if kind not in FAULT_KINDS:
        raise SdkError(400, f"unknown fault kind {kind!r}; known: {', '.join(FAULT_KINDS)}")
    if not (duration_s > 0 and math.isfinite(duration_s)):
        raise SdkError(400, f"duration_s must be a positive number, got {duration_s!r}")


class FaultSchedule:
    """Every fault injected since the scenario was loaded, active or not."""

    def __init__(self) -> None:
        self.faults: list[Fault] = []

    def add(self, kind: str, start: float, duration_s: float, latency_ms: float) -> Fault:
        fault = Fault(kind, start, start + duration_s, latency_ms)
        self.faults.append(fault)
        return fault

    def active(self, kind: str, t: float) -> Fault | None:
        """The first fault of ``kind`` whose window holds ``t``."""
        return next((f for f in self.faults if f.kind == kind and f.start <= t < f.end), None)

    def active_at(self, t: float) -> list[Fault]:
        return [f for f in self.faults if f.start <= t < f.end]
