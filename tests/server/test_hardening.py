"""Hostile and faulty input over real sockets: every answer is a clear 4xx, fast, and the server stays
responsive; half-sent requests and connection floods are cut off; database faults are survived.

The app runs under the same uvicorn configuration as ``genie serve`` (``backend.core.http_protocol``), with its
limits shortened so the tests are quick.
"""

from __future__ import annotations

import contextlib
import json
import socket
import threading
import time

import httpx
import pytest
from sqlalchemy import event, text
from sqlalchemy.exc import OperationalError
from websockets.sync.client import connect

from backend.core.db import DatabaseMissing, make_engine, upgrade
from backend.main import create_app
from backend.services.run import DbWriter
from tests.server.conftest import AUTH, TOKEN, serve, settings_for

ALIAS_BOMB = (
    "a: &a [x, x, x, x, x, x, x, x, x]\n"
    "b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
    "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]\n"
    "d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
    "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]\n"
    "f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]\n"
    "g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]\n"
    "h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g]\n"
    "i: &i [*h, *h, *h, *h, *h, *h, *h, *h, *h]\n"
    "name: bomb\ncheckpoints: *i\n"
)

QGC_WITH_EXTRAS = {
    "fileType": "Plan",
    "version": 1,
    "groundStation": "QGroundControl",
    "mission": {
        "version": 2,
        "firmwareType": 12,
        "vehicleType": 10,
        "cruiseSpeed": 1,
        "hoverSpeed": 1,
        "plannedHomePosition": [22.3000, 114.1700, 0],
        "items": [
            {"type": "SimpleItem", "command": 22, "doJumpId": 1, "frame": 3, "autoContinue": True,
             "params": [0, 0, 0, None, 22.3000, 114.1700, 10]},
            {"type": "SimpleItem", "command": 16, "doJumpId": 2, "frame": 3, "autoContinue": True,
             "params": [0, 0, 0, None, 22.3001, 114.1701, 0]},
            {"type": "SimpleItem", "command": 178, "doJumpId": 3, "frame": 2, "autoContinue": True,
             "params": [1, 1.5, -1, 0, 0, 0, 0]},
            {"type": "SimpleItem", "command": 16, "doJumpId": 4, "frame": 3, "autoContinue": True,
             "params": [0, 0, 0, None, 22.3002, 114.1702, 0]},
            {"type": "SimpleItem", "command": 82, "doJumpId": 5, "frame": 3, "autoContinue": True,
             "params": [0, 0, 0, None, 22.3003, 114.1703, 0]},
            {"type": "SimpleItem", "command": 21, "doJumpId": 6, "frame": 3, "autoContinue": True,
             "params": [0, 0, 0, None, 22.3003, 114.1703, 0]},
            {"type": "SimpleItem", "command": 20, "doJumpId": 7, "frame": 2, "autoContinue": True,
             "params": [0, 0, 0, 0, 0, 0, 0]},
        ],
    },
    "geoFence": {"circles": [], "polygons": [], "version": 2},
    "rallyPoints": {"points": [[22.31, 114.18, 0]], "version": 2},
}  # fmt: skip


def _health_ms(url: str) -> float:
    t0 = time.perf_counter()
    r = httpx.get(f"{url}/api/health", timeout=10)
    assert r.status_code == 200
    return (time.perf_counter() - t0) * 1e3


@pytest.fixture(scope="module")
def srv(tmp_path_factory):
    settings = settings_for(
        tmp_path_factory.mktemp("hardening"), header_timeout_s=1.0, max_connections_per_client=24, demo_mission=""
    )
    with serve(settings, start_simulator=False) as live:
        yield live


def _timed_upload(srv, name: str, body: bytes | str) -> tuple[httpx.Response, float]:
    t0 = time.perf_counter()
    r = srv.upload(name, body)
    return r, time.perf_counter() - t0


def test_hostile_uploads_get_clear_4xx_fast_and_the_server_stays_responsive(srv):
    flat = "name: flat\ncheckpoints:\n" + "  - {lat: 22.30000001, lon: 114.1700001}\n" * 25_000
    assert 900_000 < len(flat) < srv.settings.max_upload_bytes
    deep = "[" * 200_000 + "]" * 200_000
    no_waypoints = {**QGC_WITH_EXTRAS, "mission": {**QGC_WITH_EXTRAS["mission"], "items": []}}
    corpus = [
        ("bomb.yaml", ALIAS_BOMB, "alias"),
        ("flat.yaml", flat, None),  # a plain 1 MiB list: an answer either way, in time
        ("deep.json", deep[: srv.settings.max_upload_bytes - 10], None),
        ("nowp.plan", json.dumps(no_waypoints), "waypoint"),
    ]  # fmt: skip
    latencies: list[float] = []
    stop = threading.Event()

    def probe() -> None:  # the API answers while the uploads are read
        while not stop.is_set():
            latencies.append(_health_ms(srv.url))
            time.sleep(0.05)

    t = threading.Thread(target=probe, daemon=True)
    t.start()
    try:
        for name, body, word in corpus:
            r, dt = _timed_upload(srv, name, body)
            limit_s = 7.0 if name == "flat.yaml" else 2.0  # the flat file may be read in full (5 s parse limit)
            assert dt < limit_s, (name, dt)
            assert r.status_code in ((201, 422) if word is None else (422,)), (name, r.status_code, r.text[:300])
            if word is not None:
                assert word in r.json()["detail"].lower(), r.text
    finally:
        stop.set()
        t.join(5)
    assert latencies and max(latencies) < 1000, f"health took up to {max(latencies):.0f} ms during the uploads"
    assert srv.get("/api/missions").status_code == 200


def test_qgc_plan_with_takeoff_land_rtl_home_gives_only_its_waypoints(srv):
    r = srv.upload("extras.plan", json.dumps(QGC_WITH_EXTRAS))
    assert r.status_code == 201, r.text
    cps = r.json()["checkpoints"]
    assert [(round(c["lat"], 4), round(c["lon"], 4)) for c in cps] == [
        (22.3001, 114.1701),
        (22.3002, 114.1702),
        (22.3003, 114.1703),
    ]
    bad = json.loads(json.dumps(QGC_WITH_EXTRAS))
    bad["mission"]["items"][1]["params"][4] = "north"
    r = srv.upload("bad.plan", json.dumps(bad))
    assert r.status_code == 422 and "items[1]" in r.json()["detail"], r.text


def _raw(url: str, data: bytes, read_s: float = 5.0) -> bytes:
    host, port = url.removeprefix("http://").split(":")
    with socket.create_connection((host, int(port)), timeout=read_s) as s:
        s.sendall(data)
        out = b""
        try:
            while chunk := s.recv(65536):
                out += chunk
                if b"\r\n\r\n" in out and b'"detail"' in out:
                    break
        except (TimeoutError, ConnectionResetError):
            pass
        return out


@pytest.mark.slow
def test_big_bodies_are_refused_before_they_are_read(srv):
    # a declared 300 MB: 413 before a byte of the body is sent, token or not
    head = (
        b"POST /api/missions HTTP/1.1\r\nHost: x\r\nContent-Type: multipart/form-data; boundary=b\r\n"
        b"Content-Length: 300000000\r\n\r\n"
    )
    assert _raw(srv.url, head).startswith(b"HTTP/1.1 413")
    # a chunked body without a token: 401 on the headers alone, nothing of the body is read
    chunked = (
        b"POST /api/missions HTTP/1.1\r\nHost: x\r\nContent-Type: multipart/form-data; boundary=b\r\n"
        b"Transfer-Encoding: chunked\r\n\r\n"
    )
    answer = _raw(srv.url, chunked)
    assert answer.startswith(b"HTTP/1.1 401") and b"missing bearer token" in answer, answer[:200]

    # a chunked body with the token is counted as it arrives and refused once past the limit
    def chunks():
        block = b"--b\r\nContent-Disposition: form-data; name=file; filename=x.yaml\r\n\r\n" + b"x" * 65536
        yield block
        for _ in range(200):  # 13 MB if nobody stopped it
            yield b"x" * 65536

    t0 = time.perf_counter()
    try:
        r = httpx.post(
            f"{srv.url}/api/missions",
            content=chunks(),
            headers={**AUTH, "Content-Type": "multipart/form-data; boundary=b"},
            timeout=20,
        )
        assert r.status_code == 413, r.text
        assert "too large" in r.json()["detail"]
    except httpx.HTTPError:
        pass  # the server may answer and close before the client has sent everything: also a refusal
    assert time.perf_counter() - t0 < 10
    assert _health_ms(srv.url) < 1000


def test_half_sent_requests_are_cut_off_and_one_client_cannot_take_every_connection(srv):
    host, port = srv.url.removeprefix("http://").split(":")
    s = socket.create_connection((host, int(port)), timeout=5)
    s.sendall(b"GET /api/health HTTP/1.1\r\nHost:")  # and nothing more
    t0 = time.monotonic()
    s.settimeout(5)
    assert s.recv(100) == b""  # closed by the server after its header timeout (1 s here)
    assert time.monotonic() - t0 < 3.5
    s.close()

    cap = srv.settings.max_connections_per_client
    idle = [socket.create_connection((host, int(port)), timeout=5) for _ in range(cap + 5)]
    try:
        time.sleep(0.3)
        closed = 0
        for c in idle:
            c.settimeout(0.05)
            with contextlib.suppress(TimeoutError):
                closed += c.recv(10) == b""
        assert closed >= 5, f"{closed} of {len(idle)} idle connections over the cap were closed"
    finally:
        for c in idle:
            c.close()
    time.sleep(0.3)
    assert _health_ms(srv.url) < 1000


def test_strict_bodies_and_sockets(srv):
    r = srv.post("/api/runs", json={"mission_id": True, "rover": "sim"})
    assert r.status_code == 422, r.text
    r = srv.post("/api/runs", json={"mission_id": "1", "rover": "sim"})
    assert r.status_code == 422, r.text
    r = srv.post("/api/runs/1/teleop", json={"linear": True, "angular": 0.0})
    assert r.status_code == 422, r.text
    # the control socket: deep JSON is an error message, not a dropped socket
    with connect(f"{srv.ws_url}/api/runs/1/control", subprotocols=["genie", f"genie.token.{TOKEN}"]) as ws:
        assert ws.subprotocol == "genie"
        ws.send("[" * 900 + "]" * 900)
        assert "error" in json.loads(ws.recv(timeout=10))
        ws.send(json.dumps({"linear": 0.1, "angular": 0.0}))  # still open; run 1 is not active
        assert "not active" in json.loads(ws.recv(timeout=10))["error"]
    for path, headers, code in (
        (f"/api/runs/{2**64}/live", {}, 4404),
        ("/api/runs/1/live", {"Origin": "http://evil.example"}, 4403),
    ):
        with connect(f"{srv.ws_url}{path}", additional_headers=headers, open_timeout=10) as ws:
            with pytest.raises(Exception):  # noqa: B017 - closed by the server: the close code says why
                ws.recv(timeout=10)
            assert ws.close_code == code, (path, ws.close_code)


def test_database_writes_retry_until_the_database_takes_them(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path / 'w.db'}")
    upgrade(engine)
    failing = {"on": True}

    @event.listens_for(engine, "before_cursor_execute")
    def _fail(conn, cursor, statement, *args):  # type: ignore[no-untyped-def]
        if failing["on"] and statement.lstrip().upper().startswith("INSERT"):
            raise OperationalError(statement, None, Exception("attempt to write a readonly database"))

    with engine.begin() as c:
        c.execute(text("CREATE TABLE mission_probe (k INTEGER)"))
    w = DbWriter(engine)
    try:
        for k in range(3):
            w.submit(lambda s, k=k: s.execute(text("INSERT INTO mission_probe VALUES (:k)"), {"k": k}))
        deadline = time.monotonic() + 5
        while w.degraded is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert w.degraded is not None and "readonly" in w.degraded
        failing["on"] = False  # the database is writable again
        assert w.flush(timeout_s=15)
        assert w.degraded is None
        with engine.connect() as c:
            assert [r[0] for r in c.execute(text("SELECT k FROM mission_probe ORDER BY rowid"))] == [0, 1, 2]
        # a write that is wrong in itself (no such table) is dropped, not retried for ever
        w.submit(lambda s: s.execute(text("INSERT INTO no_such_table VALUES (1)")))
        w.submit(lambda s: s.execute(text("INSERT INTO mission_probe VALUES (3)")))
        assert w.flush(timeout_s=5) and w.degraded is None
    finally:
        w.close()
        engine.dispose()


def test_a_deleted_database_is_reported_and_never_silently_replaced(tmp_path):
    settings = settings_for(tmp_path / "data", demo_mission="")
    with serve(settings, start_simulator=False) as live:
        assert live.get("/api/health").json()["status"] == "ok"
        r = live.upload("m.yaml", "name: m\ncheckpoints:\n  - {lat: 22.3, lon: 114.17}\n")
        assert r.status_code == 201, r.text
        live.app.state.engine.dispose()  # no pooled connection keeps the deleted file alive
        for p in live.db_file.parent.glob("genie.db*"):
            p.unlink()
        h = live.get("/api/health").json()
        assert h["status"] == "degraded" and any("missing" in p for p in h["problems"]), h
        r = live.get("/api/missions")
        assert r.status_code == 503 and "database" in r.json()["detail"], r.text
        assert not live.db_file.exists(), "a new empty database was made in place of the deleted one"
    with pytest.raises(DatabaseMissing, match="missing"):
        create_app(settings)
