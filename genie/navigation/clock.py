"""Where the navigator gets time from: real time, or a simulator's lock-step clock in evaluation."""

from __future__ import annotations

import asyncio
import time
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float: ...

    async def sleep(self, seconds: float) -> None: ...


class RealClock:
    """Monotonic wall time. The command keeper and concurrent perception run only on this clock: with a
    stepped clock simulated time must never depend on how fast this machine computes."""

    def now(self) -> float:
        return time.monotonic()

    async def sleep(self, seconds: float) -> None:
        await asyncio.sleep(max(0.0, seconds))
