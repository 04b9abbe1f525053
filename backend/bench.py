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

import asyncio
import contextlib
import hashlib
import json
import multiprocessing as mp
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

TOKEN = "bench-token"
PHASES = ("api_single_client", "api_idle", "api_during_run")


# -- child processes (spawned: module-level functions, light imports) ---------------------------------------


def _load_generator() -> None:
    """Load generators stand in for clients on other machines: they send as much as before, but their own
    CPU (building requests, reading answers) yields to the processes under test on this small machine."""
    with contextlib.suppress(OSError):
        os.nice(10)


def _api_load(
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


def _ws_client(url: str, stop: Any, out: Any) -> None:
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


def _upload_load(url: str, stop: Any, active: Any, out: Any) -> None:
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


def _estops(url: str, run_id: int, n: int, gap_s: float, out: Any) -> None:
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


# -- statistics ------------------------------------------------------------------------------------------------


def _pct(a: list[float], q: float) -> float:
    s = sorted(a)
    if not s:
        return float("nan")
    k = (len(s) - 1) * q / 100.0
    lo, hi = int(k), min(int(k) + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


def _summary(ms: list[float]) -> dict[str, float]:
    if not ms:
        return {"n": 0}
    return {
        "n": len(ms),
        "p50_ms": round(_pct(ms, 50), 2),
        "p90_ms": round(_pct(ms, 90), 2),
        "p99_ms": round(_pct(ms, 99), 2),
        "max_ms": round(max(ms), 2),
        "mean_ms": round(statistics.fmean(ms), 2),
    }


# -- the server ------------------------------------------------------------------------------------------------


class _Server:
    def __init__(self, data_dir: Path) -> None:
        import uvicorn

        from backend.core.http_protocol import server_config
        from backend.core.settings import Settings
        from backend.main import create_app

        # public reads unthrottled: the load here is the full load eight clients can make, not what the
        # per-client rate limit would let through
        settings = Settings(data_dir=data_dir, token=TOKEN, rerun=False, sim_clock="realtime", read_rate_per_s=1e6)
        self.app = create_app(settings)
        cfg: uvicorn.Config = server_config(self.app, settings, "127.0.0.1", 0, log_level="warning", lifespan="on")
        self.server = uvicorn.Server(cfg)
        self.thread = threading.Thread(target=self.server.run, daemon=True, name="genie-bench-server")

    def __enter__(self) -> _Server:
        self.thread.start()
        deadline = time.monotonic() + 60
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("the server did not start")
            time.sleep(0.02)
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.servers[0].sockets[0].getsockname()[1]}"


def _seed(engine: Any, mission_id: int, n: int) -> None:
    """``n`` finished runs of the mission, each with a score, an intervention and a few events."""
    from sqlmodel import Session

    from backend.models import Intervention, Run, RunEvent, utcnow
    from backend.services.scoring import run_score

    score = run_score(
        rules_name="erc",
        points=1,
        checkpoints_total=4,
        reached_times_s=[60.0, 130.0],
        interventions=1,
        flipped=False,
        elapsed_s=300.0,
        time_limit_s=1800,
    )
    with Session(engine) as s:
        for _ in range(n):
            now = utcnow()
            run = Run(mission_id=mission_id, rover="sim", status="stopped", reason="operator", started_at=now)
            run.ended_at, run.elapsed_s, run.checkpoints_total, run.checkpoints_reached = now, 300.0, 4, 2
            run.score = score
            s.add(run)
            s.flush()
            s.add(Intervention(run_id=run.id, reason="bench", who="bench", ended_at=now))
            for k in range(10):
                s.add(RunEvent(run_id=run.id, t=float(k), kind="bench", data={"k": k}))
        s.commit()


def _api_phase(ctx: Any, url: str, paths: list[str], clients: int, requests: int) -> dict:
    q = ctx.Queue()
    p = ctx.Process(target=_api_load, args=(url, paths, clients, requests, q), daemon=True)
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
        "all": _summary([r[1] for r in recs]),
        "window": (t0, t1),
    }
    for path in paths:
        key = "GET /api/missions/{id}" if path.startswith("/api/missions/") else f"GET {path}"
        out[key] = _summary([r[1] for r in recs if r[0] == path])
    return out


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

    from backend.services.live import LiveHub

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    requests = requests or max(10, 10 * repeats)
    ctx = mp.get_context("spawn")
    auth = {"Authorization": f"Bearer {TOKEN}"}
    result: dict[str, Any] = {
        "method": (__doc__ or "").split("Method", 1)[-1].strip(),
        "machine": {"cpus": os.cpu_count(), "loadavg_at_start": [round(v, 2) for v in os.getloadavg()]},
    }
    published: list[tuple[int, str, float]] = []
    with tempfile.TemporaryDirectory(prefix="genie-bench-") as tmp, _Server(Path(tmp)) as srv:
        api = httpx.Client(base_url=srv.url, timeout=30)
        missions = api.get("/api/missions").json()
        if not missions:
            raise RuntimeError("the demo mission did not load (GENIE_DEMO_MISSION)")
        mid = missions[0]["id"]
        _seed(srv.app.state.engine, mid, history)
        result["history_runs"] = history
        paths = ["/api/runs", f"/api/missions/{mid}"]
        runs_body = api.get("/api/runs").content
        result["response_bytes"] = {
            "GET /api/runs": len(runs_body),
            "GET /api/missions/{id}": len(api.get(paths[1]).content),
        }

        print(f"server bench: 1 client, then {clients} clients x {requests} requests, idle server ({history} runs)")
        result["api_single_client"] = _api_phase(ctx, srv.url, paths, 1, requests)
        result["api_idle"] = _api_phase(ctx, srv.url, paths, clients, requests)

        hub: LiveHub = srv.app.state.manager.hub
        orig = hub.publish_frame

        def hooked(run_id: int, kind: int, data: bytes) -> None:
            t = time.time()
            published.append((kind, hashlib.sha1(data).hexdigest(), t))
            orig(run_id, kind, data)

        hub.publish_frame = hooked  # type: ignore[method-assign]
        r = api.post("/api/runs", headers=auth, json={"mission_id": mid, "rover": "sim"})
        r.raise_for_status()
        run_id = r.json()["id"]
        deadline = time.monotonic() + 90
        while api.get(f"/api/runs/{run_id}").json()["status"] != "running":
            if time.monotonic() > deadline:
                raise RuntimeError("the bench run did not start")
            time.sleep(0.2)
        stop, q = ctx.Event(), ctx.Queue()
        ws = ctx.Process(
            target=_ws_client, args=(f"{srv.url.replace('http', 'ws')}/api/runs/{run_id}/live", stop, q), daemon=True
        )
        ws.start()
        print(f"server bench: a run on the simulator with one live viewer: {quiet_s:.0f} s quiet, then the API load")
        time.sleep(quiet_s)
        result["api_during_run"] = _api_phase(ctx, srv.url, paths, clients, requests)
        time.sleep(2.0)
        if estops:
            result["estop"] = _estop_phase(ctx, srv, run_id, paths, clients, estops, rate_window_s)
        stop.set()
        got = q.get(timeout=60)
        ws.join(timeout=10)
        api.post(f"/api/runs/{run_id}/stop", headers=auth)
        api.close()
        hub.publish_frame = orig  # type: ignore[method-assign]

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
            "all": _summary(lat),
            "quiet": _summary(quiet),
            "under_api_load": _summary(load),
        }
        if kind == 1:
            lat_quiet, lat_load = quiet, load
    frames["json_messages_received"] = got["messages"]
    result["frames"] = frames
    for k in PHASES:
        result[k].pop("window")
    print(table(result))
    with contextlib.suppress(Exception):
        _plot(result, out_dir / "bench_server.png", lat_quiet, lat_load)
        result["plot"] = str(out_dir / "bench_server.png")
    return result


class _CommandLog:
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


def _estop_phase(
    ctx: Any, srv: _Server, run_id: int, paths: list[str], clients: int, n: int, window_s: float, pairs: int = 3
) -> dict:
    """Command rate to the rover in alternating windows without and with load (8 polling clients + 1 MiB
    YAML uploads back to back), then ``n`` e-stops under the same load: latency = e-stop request sent → the
    first stop the rover took after which it got no drive command until the run was resumed 0.5 s later.
    Alternating windows, because the navigator's own rate changes along the route."""
    cmds = _CommandLog(srv.app.state.manager.rovers["sim"].url)
    stop, active = ctx.Event(), ctx.Event()
    up_q, poll_q, es_q = ctx.Queue(), ctx.Queue(), ctx.Queue()
    up = ctx.Process(target=_upload_load, args=(srv.url, stop, active, up_q), daemon=True)
    polls = ctx.Process(target=_api_load, args=(srv.url, paths, clients, 10**9, poll_q, active, stop), daemon=True)
    up.start()
    polls.start()
    idle, loaded = [], []
    try:
        print(f"server bench: command rate, {pairs} x ({window_s:.0f} s idle, {window_s:.0f} s under load)")
        for _ in range(pairs):
            active.clear()
            time.sleep(1.0)  # what the last window left in flight drains
            t0 = time.time()
            time.sleep(window_s)
            idle.append((t0, time.time()))
            active.set()
            time.sleep(1.0)
            t0 = time.time()
            time.sleep(window_s)
            loaded.append((t0, time.time()))
        print(f"server bench: {n} e-stops under load")
        es = ctx.Process(target=_estops, args=(srv.url, run_id, n, 1.0, es_q), daemon=True)
        es.start()
        sent = es_q.get(timeout=60 + n * 5)
        es.join(timeout=10)
    finally:
        stop.set()
        active.set()
        uploads = up_q.get(timeout=120)
        up.join(timeout=30)
        with contextlib.suppress(Exception):
            poll_q.get(timeout=60)
        polls.join(timeout=30)
        if polls.is_alive():
            polls.kill()
        cmds.fetch()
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
        "estop_to_stop": _summary(lat),
        "estop_to_stop_ms": [round(v, 1) for v in lat],
        "estop_response": _summary([(b - a) * 1e3 for a, b, _c, _r in sent]),
        "uploads": {
            "n": len(uploads),
            "statuses": sorted({c for c, _ms in uploads}),
            "answer": _summary([ms for _c, ms in uploads]),
        },
    }


def table(result: dict) -> str:
    from genie.bench.stats import table as fmt

    rows = []
    for phase in PHASES:
        r = result[phase]
        for key in ("GET /api/runs", "GET /api/missions/{id}"):
            s = r[key]
            rows.append(
                (
                    phase.replace("api_", ""),
                    key,
                    str(s["n"]),
                    f"{s['p50_ms']:.1f}",
                    f"{s['p99_ms']:.1f}",
                    f"{r['throughput_rps']:.0f}",
                )
            )
    out = fmt(rows, ("API", "endpoint", "n", "p50 ms", "p99 ms", "req/s (all)"))
    frows = []
    for name in ("camera", "bev"):
        f = result["frames"][name]
        for w in ("quiet", "under_api_load"):
            s = f[w]
            if s.get("n"):
                frows.append((name, w, str(s["n"]), f"{s['p50_ms']:.1f}", f"{s['p99_ms']:.1f}", str(f["superseded"])))
    out += "\n\n" + fmt(frows, ("frame → WebSocket", "window", "n", "p50 ms", "p99 ms", "superseded (all)"))
    e = result.get("estop")
    if e:
        lat, up = e["estop_to_stop"], e["uploads"]
        erows = [
            ("commands/s to the rover, idle", f"{e['command_rate_idle_per_s']:.2f}"),
            ("commands/s under load (8 pollers + 1 MiB uploads)", f"{e['command_rate_under_load_per_s']:.2f}"),
            ("ratio load / idle", f"{e['command_rate_ratio']}"),
            (
                f"e-stop → stop at the rover, n={lat.get('n', 0)}",
                f"p50 {lat.get('p50_ms')} ms, p99 {lat.get('p99_ms')} ms",
            ),
            (f"1 MiB uploads answered, n={up['n']}", f"p50 {up['answer'].get('p50_ms')} ms, statuses {up['statuses']}"),
        ]
        out += "\n\n" + fmt(erows, ("e-stop under load", "figure"))
    return out


def _plot(result: dict, path: Path, cam_quiet: list[float], cam_load: list[float]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    names, p50, p99 = [], [], []
    for phase in PHASES:
        for key in ("GET /api/runs", "GET /api/missions/{id}"):
            names.append(f"{phase.replace('api_', '')}\n{key.replace('GET ', '')}")
            p50.append(result[phase][key]["p50_ms"])
            p99.append(result[phase][key]["p99_ms"])
    y = range(len(names))
    a.barh([i + 0.2 for i in y], p99, height=0.4, color="tab:gray", label="p99")
    a.barh([i - 0.2 for i in y], p50, height=0.4, color="tab:blue", label="p50")
    a.set_yticks(list(y), names)
    a.set_xlabel(f"ms per request (1, then {result['api_idle']['clients']} concurrent clients)")
    a.legend()
    for data, label in ((cam_quiet, "quiet"), (cam_load, "under API load")):
        if data:
            s = sorted(data)
            b.plot(s, [(i + 1) / len(s) for i in range(len(s))], label=f"{label} (n={len(s)})")
    b.set_xlabel("camera frame: publish → WebSocket client (ms)")
    b.set_ylabel("fraction of frames")
    b.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(run(Path("out/bench")), indent=2))
