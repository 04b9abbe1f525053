"""Driving the built-in simulator's lock-step clock from the navigator's sleeps (evaluation only).

In lock-step mode only ``POST /sim/step`` moves simulation time, so a navigator whose ``sleep`` steps the
simulator sees exactly the timing of a real-time run (10 Hz commands, 4–5 fps frames, latency), while
its own compute time costs no simulated time: a run is repeatable and as fast as the host allows. This
is a clock, not ground truth; the navigator never reads the simulator's state through it.
"""

from __future__ import annotations

import httpx


class SimStepClock:
    """``now()`` = simulated seconds stepped so far; ``sleep(s)`` steps the simulator by ``s``."""

    def __init__(self, base_url: str, min_step_s: float = 0.02, client: httpx.AsyncClient | None = None) -> None:
        """``client``: a client to the simulator's app that the caller owns (e.g. in process); else one of its own."""
        self.base_url = base_url.rstrip("/")
        self._own = client is None
        self.http = client or httpx.AsyncClient(base_url=self.base_url, timeout=httpx.Timeout(30.0))
        self.t = 0.0
        self.min_step_s = min_step_s

    def now(self) -> float:
        return self.t

    async def sleep(self, seconds: float) -> None:
        if seconds < self.min_step_s:
            seconds = self.min_step_s  # time must move, or a loop that never sleeps would freeze the world
        r = await self.http.post("/sim/step", json={"seconds": float(seconds)})
        r.raise_for_status()
        self.t += seconds

    async def aclose(self) -> None:
        if self._own:
            await self.http.aclose()
