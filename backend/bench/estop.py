"""The e-stop phase: does API load slow the commands to the rover, and how soon does an e-stop stop it?

Judged from the commands the simulator itself took (its ``/sim/commands`` log), not from the server's
answers: an e-stop only counts once the rover got a stop and no drive command after it.
"""

from __future__ import annotations

import statistics
import time
from typing import TYPE_CHECKING, Any

from backend.bench.load import BackgroundLoad, estops
from backend.bench.report import summary

if TYPE_CHECKING:
    from multiprocessing.context import SpawnContext

    from backend.bench.server import Server

Window = tuple[float, float]  #: ``(time.time(), time.time())``, start and end


class CommandLog:
    """The commands the built-in simulator took, ``(time.time(), linear, angular)``, from its /sim/commands."""

    def __init__(self, sim_url: str) -> None:
        self.url, self.log = sim_url, []

    def fetch(self) -> None:
        import httpx

        self.log = [tuple(c) for c in httpx.get(f"{self.url}/sim/commands", timeout=30).json()["commands"]]

    def rate(self, t0: float, t1: float) -> float:
        return sum(1 for t, _l, _a in self.log if t0 <= t < t1) / max(1e-9, t1 - t0)

    def held_from(self, t: float, until: float) -> float | None:
        """When the rover took the first stop after ``t`` that no drive command followed before ``until``."""
        held = None
        for u, lin, ang in self.log:
            if u < t or u > until:
                continue
            if lin != 0.0 or ang != 0.0:
                held = None  # a drive command after a stop: that stop did not hold
            elif held is None:
                held = u
        return held


def estop_phase(
    ctx: SpawnContext, srv: Server, run_id: int, paths: list[str], clients: int, n: int, window_s: float, pairs: int = 3
) -> dict:
    """Command rate to the rover in alternating windows without and with load (8 polling clients + 1 MiB
    YAML uploads back to back), then ``n`` e-stops under the same load: latency = e-stop request sent → the
    first stop the rover took after which it got no drive command until the run was resumed 0.5 s later.
    Alternating windows, because the navigator's own rate changes along the route."""
    cmds = CommandLog(srv.app.state.manager.rovers["sim"].url)
    load = BackgroundLoad(ctx, srv.url, paths, clients)
    try:
        print(f"server bench: command rate, {pairs} x ({window_s:.0f} s idle, {window_s:.0f} s under load)")
        idle, loaded = _rate_windows(load, pairs, window_s)
        print(f"server bench: {n} e-stops under load")
        sent = _estops_under_load(ctx, srv.url, run_id, n)
    finally:
        uploads = load.close()
        cmds.fetch()
    return _figures(cmds, window_s, idle, loaded, sent, uploads)


def _rate_windows(load: BackgroundLoad, pairs: int, window_s: float) -> tuple[list[Window], list[Window]]:
    """``pairs`` x (an idle window, a window under load); leaves the load on for the e-stops."""
    idle, loaded = [], []
    for _ in range(pairs):
        load.active.clear()
        time.sleep(1.0)  # what the last window left in flight drains
        t0 = time.time()
        time.sleep(window_s)
        idle.append((t0, time.time()))
        load.active.set()
        time.sleep(1.0)
        t0 = time.time()
        time.sleep(window_s)
        loaded.append((t0, time.time()))
    return idle, loaded


def _estops_under_load(ctx: SpawnContext, url: str, run_id: int, n: int) -> list[tuple[float, float, int, float]]:
    """``(sent, answered, status, resumed)`` of each e-stop, from a process of its own (see :func:`estops`)."""
    es_q = ctx.Queue()
    es = ctx.Process(target=estops, args=(url, run_id, n, 1.0, es_q), daemon=True)
    es.start()
    sent = es_q.get(timeout=60 + n * 5)
    es.join(timeout=10)
    return sent


def _figures(
    cmds: CommandLog,
    window_s: float,
    idle: list[Window],
    loaded: list[Window],
    sent: list[tuple[float, float, int, float]],
    uploads: list[tuple[int, float]],
) -> dict[str, Any]:
    idle_rates = [cmds.rate(*w) for w in idle]
    load_rates = [cmds.rate(*w) for w in loaded]
    idle_rate, load_rate = statistics.fmean(idle_rates), statistics.fmean(load_rates)
    lat, never = [], 0
    for t_sent, _t_ans, _code, t_resume in sent:
        u = cmds.held_from(t_sent, t_resume)
        if u is None:
            never += 1
        else:
            lat.append((u - t_sent) * 1e3)
    return {
        "windows_s": window_s,
        "command_rate_idle_per_s": round(idle_rate, 2),
        "command_rate_under_load_per_s": round(load_rate, 2),
        "command_rate_windows": {"idle": [round(r, 2) for r in idle_rates], "load": [round(r, 2) for r in load_rates]},
        "command_rate_ratio": round(load_rate / idle_rate, 3) if idle_rate else None,
        "estops": len(sent),
        "estop_http_errors": sum(1 for s in sent if s[2] != 200),
        "estops_not_held": never,  #: e-stops after which the rover drove again before the resume
        "estop_to_stop": summary(lat),
        "estop_to_stop_ms": [round(v, 1) for v in lat],
        "estop_response": summary([(b - a) * 1e3 for a, b, _c, _r in sent]),
        "uploads": {
            "n": len(uploads),
            "statuses": sorted({c for c, _ms in uploads}),
            "answer": summary([ms for _c, ms in uploads]),
        },
    }
