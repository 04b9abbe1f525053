"""Signals end a headless run in a stop.

The rover keeps executing its last command until a new one arrives, so a process killed mid-run (Ctrl-C,
``kill``, ``docker stop``, systemd, a closed terminal) would leave it driving until the SDK's own watchdog.
:class:`SignalStop` turns SIGINT, SIGTERM and SIGHUP into :meth:`Navigator.cancel`, so the navigator leaves
through its one way out, which sends a stop; :func:`confirm_stop` then sends one more on a fresh connection
(the navigator's own client may be the thing that broke) and reports whether the SDK accepted it.
"""

from __future__ import annotations

import asyncio
import contextlib
import signal
import threading
from collections.abc import Callable, Iterable

import httpx

from genie.navigation import Navigator, RunResult
from genie.rover.stop import STOP, client_options

#: The signals a supervisor or a terminal sends to end a process.
STOP_SIGNALS: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def signal_name(signum: int) -> str:
    with contextlib.suppress(ValueError):
        return signal.Signals(signum).name
    return f"signal {signum}"


class SignalStop:
    """While entered (inside a running event loop), the given signals cancel the navigator instead of the process.

    The first signal asks the navigator to stop at its next tick. A second one while it is still driving
    cancels its task, cutting a long wait short (a slow frame, a hung request); the navigator's ``finally``
    still sends the stop. Signals after that only say that the rover is being stopped: none can skip the stop.
    Once a signal has stopped the run, these signals stay ignored after the block: the caller is expected
    to exit with 128 + :attr:`signum`.
    """

    def __init__(self, signals: Iterable[int] = STOP_SIGNALS, notice: Callable[[str], None] | None = None) -> None:
        self.signals = tuple(signals)
        self.notice = notice or (lambda _line: None)
        self.signum: int | None = None  #: the first signal received
        self._installed: list[int] = []
        self._nav: Navigator | None = None
        self._task: asyncio.Future | None = None
        self._hurried = False

    @property
    def name(self) -> str | None:
        return None if self.signum is None else signal_name(self.signum)

    def __enter__(self) -> SignalStop:
        # signal handlers can only be set from the main thread; elsewhere (a server's worker) the caller
        # owns the process's signals
        if not self.signals or threading.current_thread() is not threading.main_thread():
            return self
        loop = asyncio.get_running_loop()
        for s in self.signals:
            try:
                loop.add_signal_handler(s, self._on_signal, s)
            except (NotImplementedError, RuntimeError, ValueError):  # no such signal or no support here
                continue
            self._installed.append(s)
        return self

    def __exit__(self, *exc: object) -> None:
        loop = asyncio.get_running_loop()
        for s in self._installed:
            loop.remove_signal_handler(s)
            if self.signum is not None:
                # the run was stopped by a signal and the process is on its way out with 128 + its number:
                # a repeat (an impatient Ctrl-C, a supervisor's second TERM) must not kill it while it
                # prints the outcome, nor turn into a KeyboardInterrupt traceback
                signal.signal(s, signal.SIG_IGN)
        self._installed.clear()

    def _on_signal(self, signum: int) -> None:
        if self.signum is None:
            self.signum = signum
            self.notice(f"{signal_name(signum)} received: stopping the rover (send it again to cut the wait short)")
            if self._nav is not None:
                self._nav.cancel()
            return
        nav, task = self._nav, self._task
        # the navigator sets its result's message when it leaves its loop: from then on it is sending the
        # stop, and cancelling its task would only interrupt that
        if nav is not None and task is not None and not task.done() and not nav.result.message and not self._hurried:
            self._hurried = True
            self.notice(f"{signal_name(signum)} again: cutting the navigator's current step short; the stop still goes")
            task.cancel()
        else:
            self.notice(f"{signal_name(signum)} again: still stopping the rover")

    async def drive(self, nav: Navigator) -> RunResult:
        """``nav.run()``, cancelled by the signals; a run signalled before it began does not start at all."""
        # a signal that came during the synchronous setup (model, simulator) is only handled once the
        # loop polls again: let it, before anything is sent to the rover
        await asyncio.sleep(0.01)
        if self.signum is not None:
            # nothing was sent yet: starting now (an SDK mission start included) would go against the request
            nav.result.status, nav.result.message = "cancelled", f"stopped by {self.name} before the run began"
            return nav.result
        self._nav = nav
        self._task = asyncio.ensure_future(nav.run())
        try:
            result = await self._task
        except asyncio.CancelledError:
            me = asyncio.current_task()
            if not self._hurried or (me is not None and me.cancelling()):
                raise  # the caller was cancelled, not only the navigator
            result = nav.result
        finally:
            self._nav = self._task = None
        if self.signum is not None and result.status == "cancelled":
            result.message = f"stopped by {self.name}"
        return result


async def confirm_stop(url: str, timeout_s: float = 3.0, tries: int = 3) -> tuple[bool, str]:
    """POST a stop (linear 0, angular 0) on a fresh connection; returns (accepted with a 2xx, detail).

    The lamp is left out so the SDK keeps it as it is. A 4xx is final (the SDK ended its session, say);
    transport errors and 5xx are tried again.
    """
    detail = "not sent"
    for attempt in range(tries):
        if attempt:
            await asyncio.sleep(0.2)
        try:
            async with httpx.AsyncClient(base_url=url, **client_options(url, timeout_s)) as http:
                r = await http.post("/control", json=STOP)
        except httpx.HTTPError as exc:
            detail = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            continue
        if 200 <= r.status_code < 300:
            return True, f"HTTP {r.status_code} on POST /control"
        detail = f"HTTP {r.status_code} on POST /control: {r.text.strip()[:200]}"
        if r.status_code < 500:
            break
    return False, detail
