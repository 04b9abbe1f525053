"""Fixtures of the server's API tests: the real app under uvicorn on a loopback port, with its SQLite file
in a temporary folder, and helpers to upload missions and drive runs over real HTTP."""

from __future__ import annotations

import contextlib
import functools
import math
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest
import uvicorn

from backend.core.http_protocol import server_config
from backend.core.settings import Settings
from backend.main import create_app

TOKEN = "testtoken"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@dataclass
class LiveServer:
    """One running app: ``url`` (http://127.0.0.1:port), ``app``, its settings and an httpx client."""

    app: Any
    settings: Settings
    server: uvicorn.Server
    thread: threading.Thread
    client: httpx.Client
    _sim_url: str | None = None

    @property
    def port(self) -> int:
        return self.server.servers[0].sockets[0].getsockname()[1]

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def ws_url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    @property
    def db_file(self) -> Path:
        return self.settings.data_dir / "genie.db"

    @property
    def manager(self) -> Any:
        return self.app.state.manager

    # shorthands: every mutating call carries the token unless told otherwise
    def get(self, path: str, **kw: Any) -> httpx.Response:
        return self.client.get(path, **kw)

    def post(self, path: str, auth: bool = True, headers: dict | None = None, **kw: Any) -> httpx.Response:
        return self.client.post(path, headers={**(AUTH if auth else {}), **(headers or {})}, **kw)

    def delete(self, path: str, auth: bool = True, **kw: Any) -> httpx.Response:
        return self.client.delete(path, headers=AUTH if auth else None, **kw)

    def upload(self, name: str, content: bytes | str, auth: bool = True) -> httpx.Response:
        data = content.encode() if isinstance(content, str) else content
        return self.post("/api/missions", auth=auth, files={"file": (name, data, "application/octet-stream")})

    def sim_url(self) -> str:
        """The built-in simulator's SDK URL (from GET /api/rovers), once it is up; it never changes after."""
        if self._sim_url:
            return self._sim_url
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            sim = next(r for r in self.get("/api/rovers").json() if r["id"] == "sim")
            if sim["url"] and sim["connected"]:
                self._sim_url = sim["url"]
                return sim["url"]
            time.sleep(0.2)
        raise AssertionError("the built-in simulator did not come up")

    def sim(self, path: str, method: str = "GET", **kw: Any) -> dict:
        """A call to the simulator's own API (its SDK routes and the test-only /sim/...)."""
        r = httpx.request(method, f"{self.sim_url()}{path}", timeout=10, **kw)
        assert r.status_code == 200, r.text
        return r.json()

    def sim_state(self) -> dict:
        return self.sim("/sim/state")

    def wait_sim(self, pred: Callable[[dict], bool], timeout_s: float = 10.0, what: str = "") -> dict:
        deadline = time.monotonic() + timeout_s
        state = self.sim_state()
        while not pred(state):
            if time.monotonic() > deadline:
                raise AssertionError(f"simulator: timed out waiting for {what}: command {state['command']}")
            time.sleep(0.1)
            state = self.sim_state()
        return state

    def start_run(self, name: str, **body: Any) -> tuple[dict, dict]:
        """Upload a short campus mission (first checkpoint 6.5 m ahead, 5 m radius) and start it on the sim."""
        mission = self.upload(f"{name}.yaml", short_mission_yaml(name, ahead_m=(6.5, 60.0), radius_m=5.0))
        assert mission.status_code == 201, mission.text
        m = mission.json()
        r = self.post("/api/runs", json={"mission_id": m["id"], "rover": "sim", **body})
        assert r.status_code == 201, r.text
        return m, r.json()

    def run(self, run_id: int) -> dict:
        r = self.get(f"/api/runs/{run_id}")
        assert r.status_code == 200, r.text
        return r.json()

    def wait_run(self, run_id: int, pred: Callable[[dict], bool], timeout_s: float = 60, what: str = "") -> dict:
        deadline = time.monotonic() + timeout_s
        run = self.run(run_id)
        while not pred(run):
            if time.monotonic() > deadline:
                raise AssertionError(f"run {run_id}: timed out waiting for {what or pred}: {run}")
            time.sleep(0.2)
            run = self.run(run_id)
        return run

    def wait_event(self, run_id: int, kind: str, timeout_s: float = 60) -> dict:
        deadline = time.monotonic() + timeout_s
        while True:
            evs = self.get(f"/api/runs/{run_id}/events", params={"kind": kind}).json()
            if evs:
                return evs[0]
            if time.monotonic() > deadline:
                run = self.run(run_id)
                raise AssertionError(f"run {run_id}: no {kind!r} event within {timeout_s} s: {run}")
            time.sleep(0.25)


def walk_routes(app: Any) -> Iterator[tuple[Any, str, set[str]]]:
    """``(route, path, methods)`` of every route of the app, included routers' routes too.

    FastAPI >= 0.16x keeps an included router as one ``_IncludedRouter`` entry in ``app.routes``;
    ``fastapi.routing.iter_route_contexts`` flattens it (older versions list the routes directly)."""
    try:
        from fastapi.routing import iter_route_contexts
    except ImportError:  # older FastAPI: app.routes is already flat
        for r in app.routes:
            yield r, getattr(r, "path", ""), set(getattr(r, "methods", None) or ())
        return
    for ctx in iter_route_contexts(app.routes):
        yield ctx.original_route, ctx.path or "", set(ctx.methods or ())


def stopped(state: dict) -> bool:
    """The simulated rover's current command is a stop."""
    return state["command"]["linear"] == 0.0 and state["command"]["angular"] == 0.0


def settings_for(data_dir: Path, **overrides: Any) -> Settings:
    kw: dict[str, Any] = {
        "data_dir": data_dir,
        "token": TOKEN,
        "rerun": False,
        "demo_mission": "",
        "sim_clock": "realtime",
    }
    kw.update(overrides)
    return Settings(**kw)


@contextlib.contextmanager
def serve(settings: Settings, start_simulator: bool = True, send_buffer: int | None = None) -> Iterator[LiveServer]:
    """Run ``create_app(settings)`` with uvicorn on a free loopback port in a background thread.

    ``send_buffer``: SO_SNDBUF of the listening socket, which the connections inherit. Loopback lets the
    kernel buffer megabytes for a client that reads nothing; a network-sized buffer makes a slow client
    back up into the server within a second or two, as it would across a real link."""
    app = create_app(settings, start_simulator=start_simulator)
    config = server_config(app, settings, "127.0.0.1", 0, log_level="warning", lifespan="on", ws_ping_interval=None)
    server = uvicorn.Server(config)
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if send_buffer:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, send_buffer)
    sock.bind(("127.0.0.1", 0))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True, name="genie-test-server")
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise RuntimeError("the mission-control server did not start")
        time.sleep(0.02)
    live = LiveServer(app, settings, server, thread, httpx.Client(base_url="", timeout=30))
    live.client = httpx.Client(base_url=live.url, timeout=30)
    try:
        yield live
    finally:
        live.client.close()
        server.should_exit = True
        thread.join(timeout=30)
        sock.close()
        assert not thread.is_alive(), "the server did not shut down"


@pytest.fixture(scope="session")
def server(tmp_path_factory) -> Iterator[LiveServer]:
    """One server for the session (its own data folder and SQLite file); the simulator starts with it.
    Tests that use it leave no run active (each stops its own)."""
    with serve(settings_for(tmp_path_factory.mktemp("genie-server")), send_buffer=32768) as live:
        yield live


@pytest.fixture
def fresh_server(tmp_path) -> Iterator[LiveServer]:
    """A server of this test's own (tmp_path holds its database), without the simulator."""
    with serve(settings_for(tmp_path), start_simulator=False) as live:
        yield live


# -- missions near the simulator's start ------------------------------------------------------------


@functools.cache
def campus_start() -> tuple[float, float, float, Any]:
    """The campus-loop scenario's start ``(east_m, north_m, yaw_rad, frame)`` (building the world takes seconds)."""
    from genie.sim.catalog import resolve_scenario
    from genie.sim.simulator import build_world

    world = build_world(resolve_scenario("01_campus_loop"))
    x, y = world.start_xy
    return float(x), float(y), float(world.start_yaw), world.frame


def campus_point(ahead_m: float, left_m: float = 0.0) -> tuple[float, float]:
    """Lat/lon ``ahead_m`` metres ahead of the campus-loop scenario's start (along its first leg, east)."""
    x, y, yaw, frame = campus_start()
    e = x + ahead_m * math.cos(yaw) - left_m * math.sin(yaw)
    n = y + ahead_m * math.sin(yaw) + left_m * math.cos(yaw)
    lat, lon = frame.to_latlon(e, n)
    return float(lat), float(lon)


def short_mission_yaml(name: str = "short", ahead_m: tuple[float, ...] = (9.0, 60.0), radius_m: float = 6.0) -> str:
    """A native mission on scenario 01_campus_loop whose first checkpoint is a few metres from the start."""
    lines = [
        f"name: {name}",
        "scenario: 01_campus_loop",
        "points: 2",
        f"radius_m: {radius_m}",
        "rules: erc",
        "time_limit_s: 600",
        "checkpoints:",
    ]
    for i, d in enumerate(ahead_m, 1):
        lat, lon = campus_point(d)
        lines.append(f"  - {{name: P{i}, lat: {lat:.8f}, lon: {lon:.8f}}}")
    return "\n".join(lines) + "\n"
