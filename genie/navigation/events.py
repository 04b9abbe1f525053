"""The navigator's event log: every event is kept in the run result and handed to an optional listener."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import Any

from genie.navigation.clock import Clock


class EventLog:
    """Events as ``{"t": seconds since the run started, "event": kind, **data}``; a listener's error never
    reaches the control loop."""

    def __init__(self, clock: Clock, events: list[dict], listener: Callable[[dict], None] | None = None) -> None:
        self.clock, self.events, self.listener = clock, events, listener
        self.t0: float | None = None

    def __call__(self, kind: str, **data: Any) -> None:
        now = self.clock.now()
        ev = {"t": round(now - (now if self.t0 is None else self.t0), 2), "event": kind, **data}
        self.events.append(ev)
        if self.listener is not None:
            with contextlib.suppress(Exception):
                self.listener(ev)
