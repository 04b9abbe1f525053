"""The navigator's side of the rover link: one request at a time, what counts as alive, the command keeper,
and the last stop.

An answer proves the link alive only when it is new: an SDK keeps answering (cached telemetry, 503 for
frames) while its robot is gone. Transport failures and 5xx answers count toward the lost-link limit; other
errors are raised to the caller.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Awaitable, Callable
from typing import Any

from genie.navigation.clock import Clock
from genie.navigation.config import ExitConfig
from genie.navigation.control.commands import STOP, Command
from genie.navigation.types import RunResult
from genie.rover.base import MissionNotStarted, Rover, RoverError, RoverUnavailable


class RoverLink:
    def __init__(
        self,
        rover: Rover,
        clock: Clock,
        lamp: int | None,
        exits: ExitConfig,
        result: RunResult,
        event: Callable[..., None],
    ) -> None:
        self.rover, self.clock, self.lamp, self.exits = rover, clock, lamp, exits
        self.result, self.event = result, event
        self.send_lock = asyncio.Lock()  #: one command on the wire at a time (the loop, the keeper, stop_now)
        self.last_ok = clock.now()  #: when the rover last proved alive
        self.last_sent: Command | None = None
        self.last_sent_t = clock.now()
        self.cmd_decided_t = clock.now()  #: when the loop last decided a command (the keeper's hold limit)
        #: every command that went out, whoever sent it (the loop, the keeper, an e-stop, the last stop)
        self.on_sent: Callable[[Command], None] | None = None

    def reset(self) -> None:
        now = self.clock.now()
        self.last_ok = self.last_sent_t = self.cmd_decided_t = now
        self.last_sent = None

    def alive(self) -> None:
        self.last_ok = self.clock.now()

    def silent_s(self) -> float:
        return self.clock.now() - self.last_ok

    async def request(self, coro: Awaitable, proves_alive: bool = True) -> Any:
        """One rover request; None when the link failed (transport error, 5xx)."""
        try:
            out = await coro
        except MissionNotStarted:
            raise
        except RoverUnavailable:
            return None
        except RoverError as exc:
            if exc.status >= 500 or exc.status == 0:
                return None
            raise
        if proves_alive:
            self.alive()
        return out

    async def transmit(self, cmd: Command, unless_sent_within_s: float | None = None) -> bool:
        """Put one command on the link, in order; with ``unless_sent_within_s``, only if no other command
        went out that recently. True when sent."""
        async with self.send_lock:
            if unless_sent_within_s is not None and self.clock.now() - self.last_sent_t < unless_sent_within_s:
                return False
            await self.request(self.rover.control(cmd.linear, cmd.angular, self.lamp), proves_alive=False)
            self.last_sent_t = self.clock.now()
        self._sent(cmd)
        return True

    def _sent(self, cmd: Command) -> None:
        if self.on_sent is not None:
            with contextlib.suppress(Exception):  # a recorder's bug must not stop a command
                self.on_sent(cmd)

    async def keep_commands(self, period_s: float, hold_s: float) -> None:
        """Beside the loop: no gap longer than ``period_s`` between commands while the loop is busy — the
        last command again while it is younger than ``hold_s``, a stop after that."""
        while True:
            await asyncio.sleep(period_s / 2)
            now = self.clock.now()
            if now - self.last_sent_t < period_s or self.send_lock.locked():
                continue
            last = self.last_sent or STOP
            stale = last.moving and now - self.cmd_decided_t > hold_s
            cmd = Command(0.0, 0.0, "refresh: no fresh command") if stale else last
            if not await self.transmit(cmd, unless_sent_within_s=period_s):
                continue  # the loop sent one meanwhile
            self.result.commands_refreshed += 1
            if stale:
                self.last_sent = cmd

    async def final_stop(self) -> None:
        """The one exit: stop, whatever happened. Retries a little; never raises."""
        for _ in range(self.exits.final_stop_tries):
            try:
                await asyncio.wait_for(self.rover.control(0.0, 0.0, self.lamp), timeout=self.exits.final_stop_timeout_s)
                self.result.stop_sent = True
                self.last_sent = STOP
                self._sent(STOP)
                return
            except MissionNotStarted:
                # the SDK ended the session (final checkpoint): our stop went out before the report
                self.result.stop_sent = self.result.stopped_before_final_report
                return
            except BaseException as exc:  # the stop must be attempted whatever happened
                self.event("stop_failed", error=f"{type(exc).__name__}: {exc}")
                if isinstance(exc, KeyboardInterrupt):
                    return
                with contextlib.suppress(BaseException):
                    await asyncio.sleep(0.05)
