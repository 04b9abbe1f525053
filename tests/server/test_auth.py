"""Auth on every route, found by walking ``app.routes``: each mutating route answers 401 without a token and
403 with a wrong one (before it looks at the body or the path); reads are open with GENIE_PUBLIC_READ and
closed without it; WebSockets take the token as ``?token=``."""

from __future__ import annotations

import json
import re

import pytest
from fastapi.routing import APIRoute, APIWebSocketRoute
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from tests.server.conftest import AUTH, TOKEN, LiveServer, serve, settings_for, short_mission_yaml, walk_routes

#: reads that stay open whatever GENIE_PUBLIC_READ says: the health check (load balancers poll it) and the
#: dashboard page itself (it asks for the token)
ALWAYS_OPEN = {"/api/health", "/", "/api/docs"}  #: /api/docs: a static page (Swagger UI from local files)
#: GET routes that check the token even with public reads (the page's token check)
ALWAYS_TOKEN = {"/api/auth"}


#: reads of things a finished run without kept frames does not have: no frame 1, no labelled set "1", no job 1
NOT_THERE = {
    "/api/runs/{run_id}/frames/{index}/image",
    "/api/runs/{run_id}/frames/{index}/proposal",
    "/api/labels/{name}",
    "/api/labels/{name}/runs/{run_id}/frames/{index}/mask",
    "/api/finetune/{job_id}",
}

#: routes whose required query parameters the walk fills in (a path parameter becomes 1)
REQUIRED_QUERY = {"/api/runs/compare/viewer": "?ids=1&ids=1", "/api/runs/compare": "?ids=1,2"}


def _fill(path: str) -> str:
    return re.sub(r"\{[^}]+\}", "1", path) + REQUIRED_QUERY.get(path, "")


def _routes(app, want_get: bool) -> list[tuple[str, str]]:
    out = []
    for r, path, methods in walk_routes(app):
        if not isinstance(r, APIRoute):
            continue
        for method in sorted(methods - {"HEAD", "OPTIONS"}):
            if (method == "GET") == want_get:
                out.append((method, path))
    return out


@pytest.mark.slow
def test_every_mutating_route_needs_the_token(fresh_server: LiveServer):
    routes = _routes(fresh_server.app, want_get=False)
    # the walk finds them all (a route added without a test of its auth would still be walked)
    assert len(routes) >= 10, routes
    assert ("POST", "/api/missions") in routes and ("DELETE", "/api/missions/{mission_id}") in routes
    assert ("POST", "/api/runs/{run_id}/teleop") in routes and ("POST", "/api/rovers/{rover_id}/estop") in routes
    bodies = [None, {"json": {"linear": 0.5, "angular": 0, "mission_id": 1}}]
    for method, path in routes:
        url = _fill(path)
        for kw in bodies:
            kw = kw or {}
            none = fresh_server.client.request(method, url, **kw)
            assert none.status_code == 401, (method, path, none.status_code, none.text)
            assert none.headers.get("www-authenticate") == "Bearer"
            assert "token" in none.json()["detail"]
            wrong = fresh_server.client.request(method, url, headers={"Authorization": "Bearer nope"}, **kw)
            assert wrong.status_code == 403, (method, path, wrong.status_code, wrong.text)
            assert wrong.json()["detail"] == "wrong token"
            for bad in () if kw else ("Basic dGVzdA==", "Bearer", f"Token {TOKEN}", f"Bearer {TOKEN}x", "Bearer test"):
                r = fresh_server.client.request(method, url, headers={"Authorization": bad})
                assert r.status_code in (401, 403), (method, path, bad, r.status_code)
            ok = fresh_server.client.request(method, url, headers=AUTH, **kw)
            assert ok.status_code not in (401, 403, 500), (method, path, ok.status_code, ok.text)
    # nothing got through: no mission, no run
    assert fresh_server.get("/api/missions").json() == []
    assert fresh_server.get("/api/runs").json() == []


def test_reads_are_public_by_default(fresh_server: LiveServer):
    gets = _routes(fresh_server.app, want_get=True)
    assert len(gets) >= 10, gets
    for _method, path in gets:
        r = fresh_server.get(_fill(path))
        if path in ALWAYS_TOKEN:
            assert r.status_code == 401, (path, r.text)
            assert fresh_server.get(path, headers={"Authorization": "Bearer nope"}).status_code == 403
            assert fresh_server.get(path, headers=AUTH).json() == {"ok": True}
        else:
            assert r.status_code in (200, 404), (path, r.status_code, r.text)
    cfg = fresh_server.get("/api/config").json()
    assert cfg["public_read"] is True and cfg["auth_required"] is True
    assert fresh_server.get("/api/openapi.json").status_code == 200


def _finished_run(srv: LiveServer) -> int:
    """Mission 1 (uploaded) and finished runs 1 and 2 of it (written straight to the database: no simulator)."""
    from sqlmodel import Session

    from backend.models import Run

    assert srv.upload("m.yaml", short_mission_yaml("m")).json()["id"] == 1
    with Session(srv.app.state.engine) as s:
        run = Run(mission_id=1, rover="sim", status="stopped", checkpoints_total=2)
        s.add(run)
        s.add(Run(mission_id=1, rover="sim", status="stopped", checkpoints_total=2))  # for the comparison
        s.commit()
        return int(run.id)  # type: ignore[arg-type]


@pytest.mark.slow
def test_reads_need_the_token_without_public_read(tmp_path):
    settings = settings_for(tmp_path, public_read=False, cors_origins="http://ok.example")
    with serve(settings, start_simulator=False) as srv:
        assert _finished_run(srv) == 1
        gets = _routes(srv.app, want_get=True)
        for _method, path in gets:
            url = _fill(path)
            r = srv.get(url)
            if path in ALWAYS_OPEN:
                assert r.status_code == 200, (path, r.text)
                continue
            assert r.status_code == 401, (path, r.status_code, r.text)
            assert srv.get(url, headers={"Authorization": "Bearer nope"}).status_code == 403, path
            ok = srv.get(url, headers=AUTH)
            want = 404 if path.endswith("/recording") or path in NOT_THERE else 200  # run 1 has no .rrd
            assert ok.status_code == want, (path, ok.status_code, ok.text)
        assert srv.get("/api/config", headers=AUTH).json()["public_read"] is False
        # the live view needs the token too (run 1 exists: with the token it says hello)
        for path in ("/api/runs/1/live", "/api/runs/1/live?token=nope"):
            assert _ws_close(srv, path) in (403, 4401), path
        with connect(f"{srv.ws_url}/api/runs/1/live?token={TOKEN}", open_timeout=10) as ws:
            hello = json.loads(ws.recv(timeout=10))
        assert hello["type"] == "hello" and hello["run"]["id"] == 1 and hello["mission"]["id"] == 1
        with connect(f"{srv.ws_url}/api/runs/1/live", additional_headers=AUTH, open_timeout=10) as ws:
            assert json.loads(ws.recv(timeout=10))["type"] == "hello"
        # CORS: the configured origin only
        pre = {"Access-Control-Request-Method": "POST", "Access-Control-Request-Headers": "authorization"}
        ok = srv.client.options("/api/missions", headers={"Origin": "http://ok.example", **pre})
        assert ok.headers.get("access-control-allow-origin") == "http://ok.example"
        bad = srv.client.options("/api/missions", headers={"Origin": "http://evil.example", **pre})
        assert "access-control-allow-origin" not in bad.headers


def _ws_close(srv: LiveServer, path: str) -> int | None:
    """The close code a WebSocket gets (or None when it is accepted and stays open)."""
    try:
        with connect(f"{srv.ws_url}{path}", open_timeout=10) as ws:
            try:
                ws.recv(timeout=1.0)
            except TimeoutError:
                return None
            except Exception:
                pass
            return ws.close_code
    except InvalidStatus as exc:  # closed before the handshake completed: HTTP 403
        return exc.response.status_code


def test_websockets_check_the_token(fresh_server: LiveServer):
    ws_routes = [path for r, path, _m in walk_routes(fresh_server.app) if isinstance(r, APIWebSocketRoute)]
    assert sorted(ws_routes) == ["/api/runs/{run_id}/control", "/api/runs/{run_id}/live"]
    # control: a token is required, wrong ones are refused
    assert _ws_close(fresh_server, "/api/runs/1/control") in (403, 4401)
    assert _ws_close(fresh_server, "/api/runs/1/control?token=nope") in (403, 4401)
    with connect(f"{fresh_server.ws_url}/api/runs/1/control?token={TOKEN}", open_timeout=10) as ws:
        ws.send('{"linear": 0.2, "angular": 0}')
        assert "not active" in ws.recv(timeout=10)
    with connect(
        f"{fresh_server.ws_url}/api/runs/1/control", additional_headers=AUTH, open_timeout=10
    ) as ws:  # or as a header
        ws.send('{"estop": true}')
        assert "error" in ws.recv(timeout=10)
    # live is public by default; an unknown run is refused
    assert _ws_close(fresh_server, "/api/runs/999/live") in (403, 4404)


def test_cors_is_off_unless_configured(fresh_server: LiveServer):
    r = fresh_server.client.options(
        "/api/missions", headers={"Origin": "http://evil.example", "Access-Control-Request-Method": "POST"}
    )
    assert "access-control-allow-origin" not in r.headers


def test_a_refused_small_body_is_read_so_the_refusal_is_not_reset_away(fresh_server: LiveServer):
    """A 401 sent while the client's small body sits unread makes the close a TCP reset, which can wipe the
    answer out of the client's buffer: the guard reads (and drops) a small body first, then keeps the
    connection open for the next request."""
    import socket
    import time

    host, port = fresh_server.url.removeprefix("http://").split(":")
    body = json.dumps({"linear": 0.5, "angular": 0, "pad": "x" * 8000}).encode()
    head = (
        f"POST /api/rovers/sim/estop HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
        f"Content-Length: {len(body)}\r\n\r\n"
    ).encode()
    with socket.create_connection((host, int(port)), timeout=5) as s:
        for _ in range(2):  # the same connection twice: the drained request left it reusable
            s.sendall(head + body)
            time.sleep(0.3)  # the server has answered (and, before the fix, closed) by now
            out = b""
            while b'"detail"' not in out or not out.rstrip().endswith(b"}"):
                chunk = s.recv(65536)
                assert chunk, out
                out += chunk
            assert out.startswith(b"HTTP/1.1 401") and b"missing bearer token" in out, out[:300]
            assert b"connection: close" not in out.lower()
