"""The live WebSocket and its backpressure: unit tests of ``Client`` / ``LiveHub`` (what a full queue drops,
newest frame per kind), then a real run streamed to a fast browser and to a slow one that reads nothing:
the slow one costs neither the control loop nor the fast one its fresh frames."""

from __future__ import annotations

import asyncio
import base64
import json
import os
import socket
import threading
import time
from collections.abc import Iterator

import cv2
import numpy as np
import pytest
from websockets.sync.client import ClientConnection, connect

from backend.services.live import DROPPABLE, Client, LiveHub
from tests.server.conftest import LiveServer

# -- Client / LiveHub units ---------------------------------------------------------------------------


def _types(c: Client) -> list[str]:
    return [f"{m['type']}:{m.get('n')}" for m in c.messages]


def test_full_queue_drops_telemetry_and_plan_before_events():
    assert {"telemetry", "plan"} == DROPPABLE
    c = Client(max_messages=4)
    c.put({"type": "event", "n": 1})
    c.put({"type": "telemetry", "n": 2})
    c.put({"type": "plan", "n": 3})
    c.put({"type": "event", "n": 4})
    assert c.dropped == 0 and len(c.messages) == 4
    c.put({"type": "event", "n": 5})  # full: the oldest droppable (telemetry 2) goes
    assert _types(c) == ["event:1", "plan:3", "event:4", "event:5"] and c.dropped == 1
    c.put({"type": "score", "n": 6})  # then plan 3
    assert _types(c) == ["event:1", "event:4", "event:5", "score:6"] and c.dropped == 2
    c.put({"type": "telemetry", "n": 7})  # nothing droppable left: the oldest message goes, the bound holds
    assert _types(c) == ["event:4", "event:5", "score:6", "telemetry:7"] and c.dropped == 3
    for n in range(100):
        c.put({"type": "telemetry", "n": 100 + n})
    assert len(c.messages) == 4 and _types(c)[:3] == ["event:4", "event:5", "score:6"]  # events survive a flood
    assert _types(c)[3] == "telemetry:199"  # and the newest telemetry is the one kept


def test_only_the_newest_frame_of_each_kind_waits():
    c = Client()
    c.put_frame(1, b"cam-old")
    c.put_frame(2, b"bev-old")
    c.put_frame(1, b"cam-new")
    c.put_frame(1, b"cam-newest")
    c.put({"type": "telemetry"})
    assert c.dropped == 2 and len(c.frames) == 2

    async def go():
        return await c.next_batch()

    msgs, frames = asyncio.run(go())
    assert msgs == [{"type": "telemetry"}]
    assert frames == [(1, b"cam-newest"), (2, b"bev-old")]  # sorted by kind, newest of each
    assert not c.messages and not c.frames


def test_next_batch_waits_for_data_and_returns_on_close():
    async def go():
        c = Client()
        waiter = asyncio.create_task(c.next_batch())
        await asyncio.sleep(0.05)
        assert not waiter.done()  # nothing to send: it waits (no busy loop)
        c.put_frame(2, b"x")
        msgs, frames = await asyncio.wait_for(waiter, 2)
        assert (msgs, frames) == ([], [(2, b"x")])
        closing = asyncio.create_task(c.next_batch())
        await asyncio.sleep(0.05)
        c.closed = True
        c.wake.set()
        assert await asyncio.wait_for(closing, 2) == ([], [])

    asyncio.run(go())


def test_hub_delivers_from_other_threads_and_isolates_clients():
    async def go():
        hub = LiveHub()
        hub.publish(1, {"type": "event"})  # not bound yet: nothing happens, nothing breaks
        hub.bind(asyncio.get_running_loop())
        fast, slow, other = hub.subscribe(1), hub.subscribe(1), hub.subscribe(2)
        slow.max_messages = 8
        assert hub.watchers(1) == 2 and hub.watchers(2) == 1 and hub.watchers(3) == 0

        def control_loop() -> None:  # another thread, as the run's navigator is
            for i in range(50):
                hub.publish(1, {"type": "telemetry", "i": i})
                hub.publish_frame(1, 1, bytes([i]))
            hub.publish(1, {"type": "event", "kind": "checkpoint_reached"})

        t0 = time.monotonic()
        th = threading.Thread(target=control_loop)
        th.start()
        th.join()
        assert time.monotonic() - t0 < 1.0  # publishing never waits for a client
        got = []
        while len(got) < 51:
            msgs, _frames = await asyncio.wait_for(fast.next_batch(), 2)
            got += msgs
        assert [m.get("i") for m in got[:50]] == list(range(50)) and got[-1]["kind"] == "checkpoint_reached"
        # the slow client never read: bounded, the event kept, only the newest frame
        assert len(slow.messages) == 8 and slow.messages[-1]["type"] == "event"
        assert slow.frames == {1: bytes([49])} and slow.dropped == (51 - 8) + 49
        assert not other.messages and not other.frames  # another run's viewer sees nothing of run 1
        hub.unsubscribe(1, slow)
        assert slow.closed and hub.watchers(1) == 1
        hub.publish(1, {"type": "event"})
        await asyncio.sleep(0.05)
        assert len(slow.messages) == 8  # unsubscribed: no more deliveries
        hub.unsubscribe(1, fast)
        hub.unsubscribe(9, Client())  # unknown run / client: no error
        assert hub.watchers(1) == 0

    asyncio.run(go())


# -- a real run, streamed -------------------------------------------------------------------------------


class Reader:
    """A fast browser: a thread that reads every message of a live socket and keeps (time, message)."""

    def __init__(self, ws: ClientConnection) -> None:
        self.ws = ws
        self.items: list[tuple[float, str | bytes]] = []
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        try:
            for msg in self.ws:
                with self.lock:
                    self.items.append((time.monotonic(), msg))
        except Exception:
            pass

    def since(self, t0: float, t1: float | None = None) -> list[str | bytes]:
        with self.lock:
            return [m for t, m in self.items if t >= t0 and (t1 is None or t < t1)]

    def json_since(self, t0: float, kind: str, t1: float | None = None) -> list[dict]:
        out = []
        for m in self.since(t0, t1):
            if isinstance(m, str):
                d = json.loads(m)
                if d.get("type") == kind:
                    out.append(d)
        return out

    def frames_since(self, t0: float, kind: int, t1: float | None = None) -> list[bytes]:
        return [m[1:] for m in self.since(t0, t1) if isinstance(m, bytes) and m[0] == kind]

    def wait(self, pred, timeout_s: float, what: str):  # type: ignore[no-untyped-def]
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            got = pred()
            if got:
                return got
            time.sleep(0.1)
        raise AssertionError(f"live: timed out waiting for {what}")


def _slow_socket(server: LiveServer, path: str) -> socket.socket:
    """A WebSocket client that completes the handshake and then never reads (a tiny receive buffer)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.connect(("127.0.0.1", server.port))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(
        (
            f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
            f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        ).encode()
    )
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = s.recv(1)
        assert chunk, "the server closed the slow socket during the handshake"
        head += chunk
    assert head.startswith(b"HTTP/1.1 101"), head
    return s


def _decode(jpeg: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    assert img is not None, "not a JPEG"
    return img


def _commands(server: LiveServer) -> int:
    return int(server.sim_state()["counters"]["commands_received"])


@pytest.fixture
def streamed_run(server: LiveServer) -> Iterator[tuple[dict, dict]]:
    m, run = server.start_run("live")
    try:
        server.wait_run(run["id"], lambda r: r["status"] == "running", 90, "running")
        yield m, run
    finally:
        server.post(f"/api/runs/{run['id']}/stop")


@pytest.mark.slow
def test_live_stream_hello_telemetry_plan_frames_and_a_slow_client(server: LiveServer, streamed_run):
    m, run = streamed_run
    rid = run["id"]
    hub = server.manager.hub
    with connect(f"{server.ws_url}/api/runs/{rid}/live", open_timeout=10, max_size=None) as ws:
        hello = json.loads(ws.recv(timeout=10))  # hello first, before any stream
        assert hello["type"] == "hello" and hello["run"]["id"] == rid and hello["run"]["active"] is True
        assert hello["mission"]["id"] == m["id"] and len(hello["mission"]["checkpoints_enu"]) == 2
        reader = Reader(ws)
        t0 = time.monotonic()
        reader.wait(
            lambda: (
                min(len(reader.frames_since(t0, 1)), len(reader.frames_since(t0, 2))) >= 3
                and len(reader.json_since(t0, "telemetry")) >= 3
                and reader.json_since(t0, "plan")
            ),
            30,
            "frames, telemetry and plans",
        )
        # every JSON message the stream sent is one of the declared live message models
        from backend.live_messages import LIVE_MESSAGE

        LIVE_MESSAGE.validate_python(hello)
        for raw in reader.since(t0):
            if isinstance(raw, str):
                LIVE_MESSAGE.validate_python(json.loads(raw))
        # telemetry: the pose in the mission's map frame (the scenario origin: the start is at about -45, -38)
        tel = reader.json_since(t0, "telemetry")
        assert len(tel) >= 3
        last = tel[-1]
        for key in ("t", "east_m", "north_m", "yaw_rad", "heading_deg", "speed_mps", "position_sigma_m", "gps"):
            assert key in last, (key, last)
        for key in ("battery", "signal_level", "frame_age_s", "cycle_ms", "target_index", "distance_to_go_m"):
            assert key in last, (key, last)
        assert set(last["command"]) >= {"linear", "angular", "reason"}
        truth = server.sim_state()
        assert abs(last["east_m"] - truth["east_m"]) < 5 and abs(last["north_m"] - truth["north_m"]) < 5, last
        assert last["gps"] is None or abs(last["gps"]["east_m"] - truth["east_m"]) < 15
        assert [t["t"] for t in tel] == sorted(t["t"] for t in tel)
        plan = reader.json_since(t0, "plan")
        assert plan and set(plan[-1]) >= {"t", "status", "candidates", "branches", "chosen", "goal_xy_m", "route"}
        # the route to the checkpoint, in the mission's frame: it starts at the robot and ends at the checkpoint
        routes = [p["route"] for p in plan if p["route"]]
        assert routes, "no plan message carried the route"
        route, cps = np.asarray(routes[-1]), np.asarray(hello["mission"]["checkpoints_enu"], float)
        assert np.hypot(*(route[0] - [truth["east_m"], truth["north_m"]])) < 10
        assert np.min(np.hypot(*(cps[:, :2] - route[-1]).T)) < 2.0, (route[-1], cps)
        for kind in (1, 2):
            img = _decode(reader.frames_since(t0, kind)[-1])
            assert img.ndim == 3 and img.shape[0] >= 64 and img.shape[1] >= 64
        cam, bev = _decode(reader.frames_since(t0, 1)[-1]), _decode(reader.frames_since(t0, 2)[-1])
        assert cam.shape != bev.shape or not np.array_equal(cam, bev)

        # operator actions show up on the stream: a status event and the new state
        t1 = time.monotonic()
        assert server.post(f"/api/runs/{rid}/pause").status_code == 200
        ev = reader.wait(lambda: [e for e in reader.json_since(t1, "event") if e["kind"] == "status"], 10, "event")
        assert ev[0]["data"] == {"status": "paused", "reason": "operator"} and ev[0]["id"] > 0
        states = [s for k in ("run", "run_state") for s in reader.json_since(t1, k)]
        assert any(s.get("status") == "paused" for s in states), states
        assert server.post(f"/api/runs/{rid}/resume").status_code == 200

        # baseline: the control loop's command rate and the fast client's frame rate, with one client
        time.sleep(1.0)
        window = 4.0
        b0, c0 = time.monotonic(), _commands(server)
        time.sleep(window)
        b1, c1 = time.monotonic(), _commands(server)
        base_rate = (c1 - c0) / (b1 - b0)
        base_frames = len(reader.frames_since(b0, 1, b1))
        base_cycles = [t["cycle_ms"] for t in reader.json_since(b0, "telemetry", b1) if t["cycle_ms"] is not None]
        assert base_rate > 1 and base_frames >= 3, (base_rate, base_frames)

        # a slow browser: connects and reads nothing; the server's queue for it fills and drops
        slow = _slow_socket(server, f"/api/runs/{rid}/live")
        try:
            reader.wait(lambda: hub.watchers(rid) == 2, 10, "the slow client to subscribe")

            def slow_client_dropping():
                with hub._lock:
                    clients = list(hub._clients.get(rid, ()))
                return [c for c in clients if c.dropped > 0]

            stuck = reader.wait(slow_client_dropping, 20, "the slow client's queue to overflow")[0]
            s0, c2 = time.monotonic(), _commands(server)
            time.sleep(window)
            s1, c3 = time.monotonic(), _commands(server)
            slow_rate = (c3 - c2) / (s1 - s0)
            slow_frames = reader.frames_since(s0, 1, s1)
            # the control loop keeps its pace, the fast client its fresh frames and telemetry
            # (a 2-core CI box is noisy, more so with simulator runs beside it: a third of the pace is the
            # bar; a loop blocked by the slow client would be near zero)
            assert slow_rate > 0.33 * base_rate, (slow_rate, base_rate)
            assert len(slow_frames) >= max(2, base_frames // 2), (len(slow_frames), base_frames)
            tel = reader.json_since(s0, "telemetry", s1)
            assert len(tel) >= 0.5 * window * 5 * 0.5, len(tel)  # ~5 Hz
            assert tel[-1]["t"] - tel[0]["t"] > 0.5 * window
            # fresh: the newest telemetry the fast client holds is the run's present, not a backlog
            assert abs(server.run(rid)["elapsed_s"] - reader.json_since(s0, "telemetry")[-1]["t"]) < 3.0
            cycles = [t["cycle_ms"] for t in tel if t["cycle_ms"] is not None]
            assert cycles and base_cycles, (cycles, base_cycles)
            assert float(np.median(cycles)) < 3 * float(np.median(base_cycles)) + 100, (cycles, base_cycles)
            # what waits for the slow one stays bounded: at most max_messages JSON, one frame per kind
            assert stuck.dropped > 0 and len(stuck.messages) <= stuck.max_messages and len(stuck.frames) <= 2
            assert server.run(rid)["status"] == "running"
        finally:
            slow.close()
        # the server notices the slow browser is gone and forgets it; the run goes on
        reader.wait(lambda: hub.watchers(rid) == 1, 15, "the slow client to be dropped")
    reader.wait(lambda: hub.watchers(rid) == 0, 15, "the fast client to be dropped")
    assert server.run(rid)["status"] == "running"  # closing the tabs changes nothing about the run


@pytest.mark.slow
def test_live_of_a_finished_run_says_hello_and_nothing_else(server: LiveServer):
    finished = [r for r in server.get("/api/runs").json() if not r["active"]]
    if not finished:
        _m, run = server.start_run("finished")
        assert server.post(f"/api/runs/{run['id']}/stop").json()["active"] is False
        finished = [server.run(run["id"])]
    rid = finished[0]["id"]
    with connect(f"{server.ws_url}/api/runs/{rid}/live", open_timeout=10) as ws:
        hello = json.loads(ws.recv(timeout=10))
        assert hello["type"] == "hello" and hello["run"]["id"] == rid and hello["run"]["active"] is False
        with pytest.raises(TimeoutError):
            ws.recv(timeout=1.0)
