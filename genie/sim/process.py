"""The simulator in a process of its own, serving the Earth Rovers SDK API on a loopback port.

Why a process: a simulated rover shares nothing with whoever drives it, as a real one does. In the driver's
interpreter its rendering and physics would compete with the driver for one lock, and a busy driver (a
server under load) would slow the world's answers — frames late, commands late — in a way no real rover
behaves. Scenarios are loaded over its HTTP API (``POST /sim/scenario``); it exits when its parent does.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
from multiprocessing.connection import Connection
from typing import Any

import httpx


def _serve(scenario_json: dict[str, Any], host: str, conn: Connection) -> None:
    """Child: build the simulator, serve it, report the URL, then live as long as the parent holds the pipe."""
    from genie.sim.scenarios import parse_scenario
    from genie.sim.server import ServerThread
    from genie.sim.simulator import Simulator

    with contextlib.suppress(OSError):  # a simulated rover's CPU is its own, as a real one's would be
        os.nice(-5)
    try:
        server = ServerThread(Simulator(parse_scenario(scenario_json, "parent")), host=host).start()
    except Exception as exc:
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
        return
    conn.send(("ok", server.url))
    with contextlib.suppress(EOFError, OSError):
        conn.recv()  # returns (EOF) when the parent closes its end or dies
    server.stop()


class SimProcess:
    """Start with a scenario; ``url`` is the SDK base URL; ``load`` switches the scenario; ``stop`` ends it."""

    def __init__(self, scenario: Any, host: str = "127.0.0.1", start_timeout_s: float = 90.0) -> None:
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self.proc = ctx.Process(
            target=_serve, args=(scenario.model_dump(mode="json"), host, child), daemon=True, name="genie-sim"
        )
        self.proc.start()
        child.close()
        if not self._conn.poll(start_timeout_s):
            self.proc.kill()
            raise RuntimeError(f"the simulator did not start within {start_timeout_s:g} s")
        status, value = self._conn.recv()
        if status != "ok":
            self.proc.join(5)
            raise RuntimeError(f"the simulator did not start: {value}")
        self.url: str = value

    def load(self, scenario: Any, warm: bool = True, timeout_s: float = 120.0) -> dict:
        body = {"scenario": scenario.model_dump(mode="json"), "warm": warm}
        r = httpx.post(f"{self.url}/sim/scenario", json=body, timeout=timeout_s)
        if r.status_code != 200:
            raise RuntimeError(f"the simulator refused the scenario: HTTP {r.status_code}: {r.text[:300]}")
        return r.json()

    def alive(self) -> bool:
        return self.proc.is_alive()

    def stop(self) -> None:
        with contextlib.suppress(OSError):
            self._conn.close()
        self.proc.join(10)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(5)
