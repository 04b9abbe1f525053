"""``genie bench server``: API latency under a bounded loopback load, and camera frame → WebSocket latency.

Registered in the ``genie.benchmarks`` entry-point group (``genie`` never imports ``backend`` by name).

Method (all on one machine, over loopback):

* The real app (``create_app``) under uvicorn in a thread of this process, SQLite in a temp folder, the
  built-in simulator, the demo mission and ``history`` finished runs seeded into the database (so
  ``GET /api/runs`` returns a realistic list, not an empty one).
* **API latency**: a separate process (so the load generator does not share the server's interpreter) runs
  ``clients`` concurrent httpx clients, each sending ``requests`` requests one after the other (a closed
  loop: at most ``clients`` requests in flight), alternating ``GET /api/runs`` and ``GET /api/missions/{id}``.
  Latency = request sent → response body read, per request. Measured with one client (no queueing: the
  cost of one request), then with ``clients`` clients twice: idle (no run), and while a run
  drives the simulator with one live viewer connected (the navigator, the simulator and the live encoding
  share the CPU with the API).
* **Frame latency**: ``LiveHub.publish_frame`` is wrapped to note ``time.time()`` and a SHA-1 of every
  camera / BEV JPEG the run's media thread publishes; a live WebSocket client in another process notes
  ``time.time()`` and the SHA-1 of every binary message it receives. Matched by hash, latency = publish →
  received by the client (the hub's hand-off to the event loop, per-client queueing, the WebSocket send and
  the client's read). JPEG encoding happens before ``publish_frame`` and is not included. Frames a slow
  client never got (replaced by newer ones) are counted as ``superseded``. Same host, same clock.
"""

from __future__ import annotations

import contextlib
import hashlib
import multiprocessing as mp
import os
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from backend.bench.estop import estop_phase
from backend.bench.load import api_load, big_yaml, ws_client
from backend.bench.report import PHASES, plot, summary, table
from backend.bench.server import TOKEN, Server, seed

if TYPE_CHECKING:
    from multiprocessing.context import SpawnContext

    import httpx

    from backend.services.live import LiveHub

__all__ = ["PHASES", "TOKEN", "big_yaml", "run", "table"]

_AUTH = {"Authorization": f"Bearer {TOKEN}"}

Published = list[tuple[int, str, float]]  #: ``(kind, SHA-1, time.time())`` of each frame the hub published


def run(
    out_dir: Path,
    repeats: int = 5,
    *,
    clients: int = 8,
    requests: int | None = None,
    history: int = 50,
    quiet_s: float = 8.0,
    estops: int = 30,
    rate_window_s: float = 8.0,
) -> dict:
    """Run the benchmark, print a table, write ``bench_server.png`` into ``out_dir``; returns the figures."""
    import httpx

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    requests = requests or max(10, 10 * repeats)
    ctx = mp.get_context("spawn")
    result: dict[str, Any] = {
        "method": (__doc__ or "").split("Method", 1)[-1].strip(),
        "machine": {"cpus": os.cpu_count(), "loadavg_at_start": [round(v, 2) for v in os.getloadavg()]},
    }
    with tempfile.TemporaryDirectory(prefix="genie-bench-") as tmp, Server(Path(tmp)) as srv:
        api = httpx.Client(base_url=srv.url, timeout=30)
        mission_id, paths = _prepare(srv, api, history, result)
        print(f"server bench: 1 client, then {clients} clients x {requests} requests, idle server ({history} runs)")
        result["api_single_client"] = _api_phase(ctx, srv.url, paths, 1, requests)
        result["api_idle"] = _api_phase(ctx, srv.url, paths, clients, requests)
        with _frames_published(srv.app.state.manager.hub) as published:
            got = _during_run(
                ctx,
                srv,
                api,
                mission_id,
                paths,
                clients=clients,
                requests=requests,
                quiet_s=quiet_s,
                estops=estops,
                rate_window_s=rate_window_s,
                result=result,
            )
            api.close()
    cam_quiet, cam_load = _frame_latencies(result, published, got)
    return _finish(result, out_dir, cam_quiet, cam_load)


def _prepare(srv: Server, api: httpx.Client, history: int, result: dict[str, Any]) -> tuple[int, list[str]]:
    """Seeds ``history`` finished runs; returns the demo mission's id and the two API paths under test."""
    missions = api.get("/api/missions").json()
    if not missions:
        raise RuntimeError("the demo mission did not load (GENIE_DEMO_MISSION)")
    mid = missions[0]["id"]
    seed(srv.app.state.engine, mid, history)
    result["history_runs"] = history
    paths = ["/api/runs", f"/api/missions/{mid}"]
    runs_body = api.get("/api/runs").content
    result["response_bytes"] = {
        "GET /api/runs": len(runs_body),
        "GET /api/missions/{id}": len(api.get(paths[1]).content),
    }
    return mid, paths


def _api_phase(ctx: SpawnContext, url: str, paths: list[str], clients: int, requests: int) -> dict:
    q = ctx.Queue()
    p = ctx.Process(target=api_load, args=(url, paths, clients, requests, q), daemon=True)
    t0 = time.time()
    p.start()
    res = q.get(timeout=600)
    t1 = time.time()
    p.join(timeout=30)
    recs = res["records"]
    out: dict[str, Any] = {
        "clients": clients,
        "requests_per_client": requests,
        "throughput_rps": round(len(recs) / res["wall_s"], 1),
        "errors": sum(1 for r in recs if r[2] != 200),
        "all": summary([r[1] for r in recs]),
        "window": (t0, t1),
    }
    for path in paths:
        key = "GET /api/missions/{id}" if path.startswith("/api/missions/") else f"GET {path}"
        out[key] = summary([r[1] for r in recs if r[0] == path])
    return out


@contextlib.contextmanager
def _frames_published(hub: LiveHub) -> Iterator[Published]:
    """Notes every frame ``hub.publish_frame`` hands on (after the JPEG encoding, which is not measured)."""
    published: Published = []
    orig = hub.publish_frame

    def hooked(run_id: int, kind: int, data: bytes) -> None:
        t = time.time()
        published.append((kind, hashlib.sha1(data).hexdigest(), t))
        orig(run_id, kind, data)

    hub.publish_frame = hooked  # type: ignore[method-assign]
    try:
        yield published
    finally:
        hub.publish_frame = orig  # type: ignore[method-assign]


def _start_run(api: httpx.Client, mission_id: int) -> int:
    r = api.post("/api/runs", headers=_AUTH, json={"mission_id": mission_id, "rover": "sim"})
    r.raise_for_status()
    run_id = r.json()["id"]
    deadline = time.monotonic() + 90
    while api.get(f"/api/runs/{run_id}").json()["status"] != "running":
        if time.monotonic() > deadline:
            raise RuntimeError("the bench run did not start")
        time.sleep(0.2)
    return run_id


def _during_run(
    ctx: SpawnContext,
    srv: Server,
    api: httpx.Client,
    mission_id: int,
    paths: list[str],
    *,
    clients: int,
    requests: int,
    quiet_s: float,
    estops: int,
    rate_window_s: float,
    result: dict[str, Any],
) -> dict[str, Any]:
    """A run on the simulator with one live viewer: quiet, the API load, then the e-stops; returns what the
    viewer received."""
    run_id = _start_run(api, mission_id)
    stop, q = ctx.Event(), ctx.Queue()
    ws = ctx.Process(
        target=ws_client, args=(f"{srv.url.replace('http', 'ws')}/api/runs/{run_id}/live", stop, q), daemon=True
    )
    ws.start()
    print(f"server bench: a run on the simulator with one live viewer: {quiet_s:.0f} s quiet, then the API load")
    time.sleep(quiet_s)
    result["api_during_run"] = _api_phase(ctx, srv.url, paths, clients, requests)
    time.sleep(2.0)
    if estops:
        result["estop"] = estop_phase(ctx, srv, run_id, paths, clients, estops, rate_window_s)
    stop.set()
    got = q.get(timeout=60)
    ws.join(timeout=10)
    api.post(f"/api/runs/{run_id}/stop", headers=_AUTH)
    return got


def _frame_latencies(
    result: dict[str, Any], published: Published, got: dict[str, Any]
) -> tuple[list[float], list[float]]:
    """Frame latencies matched by hash, quiet and under the API load; returns the camera's two for the plot."""
    recv = {(k, h): t for k, h, t in got["frames"]}
    t_load = result["api_during_run"]["window"]
    frames: dict[str, Any] = {}
    lat_quiet: list[float] = []
    lat_load: list[float] = []
    for kind, name in ((1, "camera"), (2, "bev")):
        pubs = [(h, t) for k, h, t in published if k == kind]
        lat = [(recv[(kind, h)] - t) * 1e3 for h, t in pubs if (kind, h) in recv]
        quiet = [(recv[(kind, h)] - t) * 1e3 for h, t in pubs if (kind, h) in recv and not t_load[0] <= t <= t_load[1]]
        load = [(recv[(kind, h)] - t) * 1e3 for h, t in pubs if (kind, h) in recv and t_load[0] <= t <= t_load[1]]
        frames[name] = {
            "published": len(pubs),
            "received": len(lat),
            "superseded": len(pubs) - len(lat),
            "all": summary(lat),
            "quiet": summary(quiet),
            "under_api_load": summary(load),
        }
        if kind == 1:
            lat_quiet, lat_load = quiet, load
    frames["json_messages_received"] = got["messages"]
    result["frames"] = frames
    return lat_quiet, lat_load


def _finish(result: dict[str, Any], out_dir: Path, cam_quiet: list[float], cam_load: list[float]) -> dict:
    for k in PHASES:
        result[k].pop("window")  # wall-clock times that only split the frames into quiet and under load
    print(table(result))
    with contextlib.suppress(Exception):  # without a plot the figures still count
        plot(result, out_dir / "bench_server.png", cam_quiet, cam_load)
        result["plot"] = str(out_dir / "bench_server.png")
    return result
