"""The load generators: API clients, the live WebSocket viewer, 1 MiB uploads and e-stops.

Each runs in a spawned process, so that it does not share the server's interpreter: module-level functions
with light imports (what spawn can start), their figures sent back through a queue.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import os
import time
from typing import TYPE_CHECKING, Any

from backend.bench.server import TOKEN

if TYPE_CHECKING:
    from multiprocessing.context import SpawnContext


def _load_generator() -> None:
    """Load generators stand in for clients on other machines: they send as much as before, but their own
    CPU (building requests, reading answers) yields to the processes under test on this small machine."""
    with contextlib.suppress(OSError):
        os.nice(10)


def api_load(
    url: str, paths: list[str], clients: int, requests: int, out: Any, active: Any = None, stop: Any = None
) -> None:
    """``clients`` closed-loop clients; with ``active`` / ``stop`` (a background load) they poll while
    ``active`` is set until ``stop``, at a lower CPU priority (see :func:`_load_generator`)."""
    import httpx

    if active is not None:
        _load_generator()

    async def one(i: int) -> list[tuple[str, float, int]]:
        rec = []
        async with httpx.AsyncClient(base_url=url, timeout=30) as c:
            await c.get(paths[0])  # connect + warm
            for k in range(requests):
                if stop is not None and stop.is_set():
                    break
                if active is not None and not active.is_set():
                    await asyncio.sleep(0.02)
                    continue
                p = paths[(i + k) % len(paths)]
                t0 = time.perf_counter()
                r = await c.get(p)
                _ = r.content
                rec.append((p, (time.perf_counter() - t0) * 1e3, r.status_code))
        return rec

    async def main() -> dict:
        t0 = time.perf_counter()
        per = await asyncio.gather(*(one(i) for i in range(clients)))
        return {"wall_s": time.perf_counter() - t0, "records": [r for rs in per for r in rs]}

    out.put(asyncio.run(main()))


def ws_client(url: str, stop: Any, out: Any) -> None:
    """A live viewer: ``(kind, SHA-1, time.time())`` of every binary frame and a count of the JSON messages."""
    from websockets.sync.client import connect

    frames, messages = [], 0
    with connect(url, open_timeout=20, max_size=None) as ws:
        while not stop.is_set():
            try:
                m = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except Exception:
                break
            t = time.time()
            if isinstance(m, bytes):
                frames.append((m[0], hashlib.sha1(m[1:]).hexdigest(), t))
            else:
                messages += 1
    out.put({"frames": frames, "messages": messages})


def big_yaml(size: int = 1_040_000) -> bytes:
    """A plain YAML mission just under 1 MiB: a long flat list of checkpoints (no aliases)."""
    head = b"name: big\nrules: erc\ncheckpoints:\n"
    row = b"  - {lat: 22.30000001, lon: 114.1700001}\n"
    return head + row * ((size - len(head)) // len(row))


def upload_load(url: str, stop: Any, active: Any, out: Any) -> None:
    """Upload a 1 MiB YAML mission again and again (one at a time) while ``active``, until told to stop."""
    import httpx

    _load_generator()
    body, answers = big_yaml(), []
    with httpx.Client(base_url=url, timeout=60, headers={"Authorization": f"Bearer {TOKEN}"}) as c:
        while not stop.is_set():
            if not active.is_set():
                time.sleep(0.02)
                continue
            t0 = time.perf_counter()
            r = c.post("/api/missions", files={"file": ("big.yaml", body, "application/x-yaml")})
            answers.append((r.status_code, (time.perf_counter() - t0) * 1e3))
    out.put(answers)


def estops(url: str, run_id: int, n: int, gap_s: float, out: Any) -> None:
    """``n`` e-stops, each followed by a resume: ``time.time()`` just before each e-stop request is sent."""
    import httpx

    sent = []
    with httpx.Client(base_url=url, timeout=30, headers={"Authorization": f"Bearer {TOKEN}"}) as c:
        for _ in range(n):
            time.sleep(gap_s)
            t = time.time()
            r = c.post("/api/rovers/sim/estop")
            answered = time.time()
            time.sleep(0.5)
            sent.append((t, answered, r.status_code, time.time()))  # the last: just before the resume
            c.post(f"/api/runs/{run_id}/resume")
    out.put(sent)


class BackgroundLoad:
    """Polling clients and back-to-back 1 MiB uploads, two processes that send only while ``active`` is set,
    so the e-stop phase can switch the same load on and off between its windows."""

    def __init__(self, ctx: SpawnContext, url: str, paths: list[str], clients: int) -> None:
        self.stop, self.active = ctx.Event(), ctx.Event()
        self._up_q, self._poll_q = ctx.Queue(), ctx.Queue()
        self._up = ctx.Process(target=upload_load, args=(url, self.stop, self.active, self._up_q), daemon=True)
        self._polls = ctx.Process(
            target=api_load, args=(url, paths, clients, 10**9, self._poll_q, self.active, self.stop), daemon=True
        )
        self._up.start()
        self._polls.start()

    def close(self) -> list[tuple[int, float]]:
        """Stop both processes; returns the uploads' ``(status, ms)``."""
        self.stop.set()
        self.active.set()
        uploads = self._up_q.get(timeout=120)
        self._up.join(timeout=30)
        with contextlib.suppress(Exception):
            self._poll_q.get(timeout=60)
        self._polls.join(timeout=30)
        if self._polls.is_alive():
            self._polls.kill()
        return uploads
