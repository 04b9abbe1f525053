"""The operator dashboard (frontend/) in Debian's Chromium against a real ``genie serve`` on the simulator.

Flow: token from the URL fragment → a bad upload shows the server's error next to the file → a good mission
is listed and previewed → a run starts → camera / BEV frames and plans keep arriving → e-stop pauses the run
→ an intervention with teleop (W held, released, window blur) → stop → the run and its score in the history.
Also: controls locked without a valid token; the live socket reconnects by itself and stale frames are
flagged; the layout fits a tablet. Screenshots go to out/screenshots/.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest

from tests.browser.conftest import REPO, TOKEN, UI_TIMEOUT_MS, Server, screenshot

pytestmark = [pytest.mark.browser, pytest.mark.slow]

GOOD_MISSION = REPO / "missions" / "examples" / "campus_loop.yaml"
BAD_CSV = "lat,lon,name\n51.4985,-0.1742,CP1\n95.0,-0.1742,CP2\n"
#: the first frames need the simulator, perception and the planner warmed up on a 2-core machine
FIRST_FRAME_MS = 120_000


def tid(name: str, extra: str = "") -> str:
    return f"[data-testid={name}]{extra}"


def open_dashboard(page, server: Server, route: str = "#/missions", token: str | None = TOKEN) -> None:
    frag = route
    if token is not None:
        frag = f"{route}&token={token}" if route not in ("", "#") else f"#token={token}"
    page.goto(f"{server.base_url}/{frag}")
    page.wait_for_selector("body[data-ready=true]")


def upload_via_api(server: Server, path: Path = GOOD_MISSION) -> dict:
    with server.client() as c:
        r = c.post("/api/missions", files={"file": (path.name, path.read_bytes(), "application/octet-stream")})
        assert r.status_code == 201, r.text
        return r.json()


def start_run_via_api(server: Server, mission_id: int) -> dict:
    with server.client() as c:
        r = c.post(
            "/api/runs",
            json={"mission_id": mission_id, "rover": "sim", "strategy": "fusion", "control": "continuous"},
        )
        assert r.status_code == 201, r.text
        return r.json()


def get_json(server: Server, path: str):
    with server.client() as c:
        r = c.get(path)
        assert r.status_code == 200, f"{path}: {r.status_code} {r.text}"
        return r.json()


def frame_count(page, name: str) -> int:
    return int(page.get_attribute(tid(name), "data-frame") or 0)


def wait_frames(page, at_least: int, timeout: float = FIRST_FRAME_MS) -> None:
    page.wait_for_function(
        """(n) => ['camera-img', 'bev-img'].every(id => {
             const img = document.querySelector(`[data-testid=${id}]`);
             return Number(img.dataset.frame || 0) >= n && img.complete && img.naturalWidth > 0;
           })""",
        arg=at_least,
        timeout=timeout,
    )


def wait_status(page, status: str, reason: str | None = None, timeout: float = UI_TIMEOUT_MS) -> None:
    sel = tid("run-status", f"[data-status='{status}']")
    if reason is not None:
        sel += f"[data-reason='{reason}']"
    page.wait_for_selector(sel, timeout=timeout)


def poll(fn, timeout: float = 30.0, interval: float = 0.3, what: str = "condition"):
    """Server-side checks: the API answers from another process, so poll rather than sleep once."""
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        last = fn()
        if last:
            return last
        time.sleep(interval)
    raise AssertionError(f"timed out waiting for {what} (last: {last!r})")


# ----------------------------------------------------------------------------------------------------------


def test_operator_flow(page, server: Server) -> None:
    local = []
    page.on("request", lambda req: local.append(req.url))

    # -- the token comes from the fragment, is kept, and leaves the address bar
    open_dashboard(page, server, "#")
    assert "token" not in page.url, page.url
    assert page.evaluate("localStorage.getItem('genie.token')") == TOKEN
    page.wait_for_selector(tid("auth-state", "[data-state=ok]"))
    assert page.is_hidden(tid("locked-banner"))
    page.wait_for_selector(tid("view-missions"))
    before = len(get_json(server, "/api/missions"))

    # -- a bad file, dropped on the drop zone: the server's error next to the file, nothing stored
    dt = page.evaluate_handle(
        """(text) => { const dt = new DataTransfer();
                       dt.items.add(new File([text], 'bad_mission.csv', {type: 'text/csv'})); return dt; }""",
        BAD_CSV,
    )
    page.dispatch_event(tid("upload-drop"), "drop", {"dataTransfer": dt})
    bad = page.wait_for_selector(tid("upload-item", "[data-file='bad_mission.csv'][data-state=error]"))
    error = bad.query_selector(tid("upload-error")).inner_text()
    assert "bad_mission.csv" in error and "95" in error, error
    assert len(get_json(server, "/api/missions")) == before
    assert page.locator(tid("mission-row")).count() == before

    # -- a good mission through the file picker: listed, previewed on the map
    page.set_input_files(tid("upload-input"), str(GOOD_MISSION))
    page.wait_for_selector(tid("upload-item", "[data-file='campus_loop.yaml'][data-state=ok]"))
    page.wait_for_function("(n) => document.querySelectorAll('[data-testid=mission-row]').length === n", arg=before + 1)
    missions = get_json(server, "/api/missions")
    mission = next(m for m in missions if m["filename"] == "campus_loop.yaml")
    page.wait_for_selector(tid("mission-row", f"[data-mission-id='{mission['id']}'].selected"))
    assert page.inner_text(tid("mission-title")) == mission["name"]
    assert page.locator(tid("mission-cp")).count() == len(mission["checkpoints"])
    page.wait_for_function("Number(document.querySelector('[data-testid=mission-map]').dataset.drawn || 0) > 0")
    screenshot(page, "missions")

    # -- start a run on the simulator
    page.select_option(tid("run-rover"), "sim")
    page.select_option(tid("run-strategy"), "fusion")
    page.select_option(tid("run-control"), "continuous")
    page.click(tid("btn-start-run"))
    page.wait_for_function("/^#\\/runs\\/\\d+$/.test(location.hash)")
    run_id = int(page.evaluate("location.hash.split('/').pop()"))
    run = get_json(server, f"/api/runs/{run_id}")
    assert run["mission_id"] == mission["id"] and run["rover"] == "sim" and run["strategy"] == "fusion"

    # -- camera and BEV frames arrive and keep changing; plans and telemetry too
    wait_frames(page, 2)
    cam_src, cam_n = page.get_attribute(tid("camera-img"), "src"), frame_count(page, "camera-img")
    bev_n = frame_count(page, "bev-img")
    wait_frames(page, max(cam_n, bev_n) + 2, timeout=UI_TIMEOUT_MS)
    assert page.get_attribute(tid("camera-img"), "src") != cam_src
    page.wait_for_function("Number(document.querySelector('[data-testid=plan-count]').textContent) > 0")
    page.wait_for_function("document.querySelector('[data-testid=tm-speed]').textContent.includes('m/s')")
    wait_status(page, "running")
    assert page.inner_text(tid("camera-frames")) == str(frame_count(page, "camera-img"))
    screenshot(page, "live_run")

    # -- the emergency stop (always in the top bar) pauses the run with reason e-stop
    page.click(tid("estop"))
    wait_status(page, "paused", "e-stop")
    poll(lambda: get_json(server, f"/api/runs/{run_id}")["reason"] == "e-stop", what="run paused by e-stop")
    assert get_json(server, f"/api/runs/{run_id}")["status"] == "paused"
    page.click(tid("btn-resume"))
    wait_status(page, "running")

    # -- an intervention needs a reason; then teleop by keyboard reaches the rover
    sent: list[dict] = []

    def on_ws(ws) -> None:
        if "/control" in ws.url:
            ws.on("framesent", lambda payload: sent.append(json.loads(payload)))

    page.on("websocket", on_ws)
    page.on(
        "request",
        lambda req: sent.append(json.loads(req.post_data)) if req.url.endswith("/teleop") and req.post_data else None,
    )
    page.click(tid("btn-intervention-start"))
    page.wait_for_selector(tid("intervention-reason", ".need"))
    assert get_json(server, f"/api/runs/{run_id}/interventions") == []
    page.fill(tid("intervention-reason"), "test: sidewalk blocked")
    page.press(tid("intervention-reason"), "Enter")
    page.wait_for_selector("#view-run[data-intervention=active]")
    ivs = get_json(server, f"/api/runs/{run_id}/interventions")
    assert len(ivs) == 1 and ivs[0]["reason"] == "test: sidewalk blocked" and ivs[0]["ended_at"] is None
    page.wait_for_selector(tid("teleop-state", "[data-state=ready]"))
    page.evaluate("document.activeElement && document.activeElement.blur()")

    page.keyboard.down("w")
    page.wait_for_selector(tid("teleop-state", "[data-state=driving]"))
    # accepted by the server (202 / {"ok": true}) and in effect: the rover's command is the teleop one
    page.wait_for_function("Number(document.querySelector('[data-testid=teleop-cmd]').dataset.accepted) >= 3")
    page.wait_for_function(
        """() => { const t = document.querySelector('[data-testid=tm-command]').textContent;
                   const m = t.match(/lin (-?[0-9.]+)/); return m && Number(m[1]) > 0 && /teleop/.test(t); }""",
        timeout=UI_TIMEOUT_MS,
    )
    held = [c for c in sent if c.get("linear", 0) > 0]
    assert len(held) >= 3, sent
    page.keyboard.up("w")
    page.wait_for_selector(tid("teleop-state", "[data-state=ready]"))
    assert sent[-1] == {"linear": 0, "angular": 0}, sent[-5:]
    page.wait_for_function(
        """() => { const m = document.querySelector('[data-testid=tm-command]').textContent.match(/lin (-?[0-9.]+)/);
                   return m && Number(m[1]) === 0; }""",
        timeout=UI_TIMEOUT_MS,
    )
    # dead-man on window blur: keys held, the window loses focus → zeros at once
    page.keyboard.down("a")
    page.wait_for_selector(tid("teleop-state", "[data-state=driving]"))
    n = len(sent)
    page.evaluate("window.dispatchEvent(new Event('blur'))")
    page.wait_for_selector(tid("teleop-state", "[data-state=ready]"))
    poll(lambda: len(sent) > n and sent[-1] == {"linear": 0, "angular": 0}, timeout=5, what="zeros on blur")
    page.keyboard.up("a")
    screenshot(page, "live_intervention")

    page.click(tid("btn-intervention-end"))
    page.wait_for_selector("#view-run[data-intervention=none]")
    poll(
        lambda: get_json(server, f"/api/runs/{run_id}/interventions")[0]["ended_at"] is not None,
        what="intervention ended on the server",
    )

    # -- stop
    page.click(tid("btn-stop"))
    wait_status(page, "stopped")
    final = poll(
        lambda: (r := get_json(server, f"/api/runs/{run_id}")) and not r["active"] and r,
        what="run stopped on the server",
    )
    assert final["status"] == "stopped" and final["interventions"] == 1

    # -- the history lists the run with its score, interventions and events
    page.click(tid("nav-history"))
    row = page.wait_for_selector(tid("history-row", f"[data-run-id='{run_id}']"))
    assert "stopped" in row.inner_text()
    row.click()
    page.wait_for_function(
        "(id) => document.querySelector('[data-testid=hist-title]').textContent.startsWith(`Run ${id}`)", arg=run_id
    )
    score = get_json(server, f"/api/runs/{run_id}/score")
    page.wait_for_selector(tid("hist-intervention"))
    shown = page.inner_text(tid("hist-score"))
    assert shown.startswith(f"{score['score']:.2f} / "), (shown, score)
    assert page.inner_text(tid("hist-lines")).strip()
    assert "test: sidewalk blocked" in page.inner_text(tid("hist-interventions"))
    assert page.locator(f"{tid('hist-events')} {tid('event')}").count() > 0
    assert page.get_attribute(tid("hist-rrd"), "href") == f"/api/runs/{run_id}/recording"
    if get_json(server, f"/api/runs/{run_id}")["has_recording"]:
        with page.expect_download() as dl:
            page.click(tid("hist-rrd"))
        assert dl.value.suggested_filename.endswith(".rrd"), dl.value.suggested_filename
        assert Path(dl.value.path()).stat().st_size > 0
    screenshot(page, "history")

    # -- nothing came from anywhere but the server (no CDN, no tiles without a tile URL)
    foreign = [u for u in local if not u.startswith((server.base_url, "data:", "blob:"))]
    assert not foreign, foreign

    # -- the Rerun viewer (its own port on the server's host) in an iframe, or the reason there is none
    page.click(tid("hist-viewer"))
    page.wait_for_selector(f"{tid('viewer-frame')}, {tid('viewer-error')}")
    if page.locator(tid("viewer-frame")).count():
        url = get_json(server, f"/api/runs/{run_id}/viewer")["url"]
        assert page.get_attribute(tid("viewer-frame"), "src") == url
        assert page.get_attribute(tid("viewer-link"), "href") == url
    assert not page.js_errors, page.js_errors


def test_controls_locked_without_valid_token(browser, server: Server) -> None:
    page = browser.pages[0] if browser.pages else browser.new_page()
    open_dashboard(page, server, "#/missions", token=None)
    page.wait_for_selector(tid("auth-state", "[data-state=missing]"))
    assert page.is_visible(tid("locked-banner"))
    assert "locked" in page.inner_text(tid("locked-banner")).lower()
    assert page.is_disabled(tid("upload-input")) and page.is_disabled(tid("btn-start-run"))
    assert page.is_visible(tid("estop"))

    open_dashboard(page, server, "#/missions", token="wrong-token")
    assert "token" not in page.url
    page.wait_for_selector(tid("auth-state", "[data-state=invalid]"))
    assert page.is_visible(tid("locked-banner"))
    screenshot(page, "locked")

    page.click(tid("auth-state"))
    page.fill(tid("token-input"), TOKEN)
    page.click(tid("token-save"))
    page.wait_for_selector(tid("auth-state", "[data-state=ok]"))
    page.wait_for_selector(tid("locked-banner"), state="hidden")
    assert not page.is_disabled(tid("upload-input"))
    page.reload()
    page.wait_for_selector(tid("auth-state", "[data-state=ok]"))


def test_live_reconnects_and_flags_stale_frames(page, server: Server) -> None:
    mission = upload_via_api(server)
    run = start_run_via_api(server, mission["id"])
    sockets: list = []
    drop_frames = {"on": False}

    def handler(ws) -> None:
        upstream = ws.connect_to_server()

        def from_server(message) -> None:
            if drop_frames["on"] and isinstance(message, bytes):
                return
            ws.send(message)

        upstream.on_message(from_server)
        sockets.append(ws)

    page.route_web_socket(re.compile(r".*/api/runs/\d+/live.*"), handler)
    open_dashboard(page, server, f"#/runs/{run['id']}")
    wait_frames(page, 2)
    assert page.get_attribute(tid("camera-panel"), "data-stale") == "false"

    # frames stop arriving (telemetry still does): after 2 s the camera view says STALE
    drop_frames["on"] = True
    page.wait_for_selector(tid("camera-panel", "[data-stale=true]"), timeout=20_000)
    assert page.is_visible(tid("camera-stale"))
    screenshot(page, "live_stale")
    drop_frames["on"] = False
    page.wait_for_selector(tid("camera-panel", "[data-stale=false]"), timeout=UI_TIMEOUT_MS)

    # the socket drops: a banner says so, the page reconnects by itself and frames flow again
    n = frame_count(page, "camera-img")
    sockets[-1].close(code=1011, reason="test: dropped")
    page.wait_for_function(
        "() => { const b = document.querySelector('[data-testid=conn-banner]');"
        " return !b.hidden && /reconnect/i.test(b.textContent); }",
        timeout=20_000,
    )
    page.wait_for_function("() => document.querySelector('#view-run').dataset.live === 'open'", timeout=UI_TIMEOUT_MS)
    assert len(sockets) >= 2
    wait_frames(page, n + 2, timeout=UI_TIMEOUT_MS)
    page.wait_for_function(
        "() => { const b = document.querySelector('[data-testid=conn-banner]');"
        " return b.hidden || !/reconnecting/i.test(b.textContent); }",
    )

    # shortcuts: P pauses and resumes, Esc is the e-stop
    page.keyboard.press("p")
    wait_status(page, "paused", "operator")
    page.keyboard.press("p")
    wait_status(page, "running")
    page.keyboard.press("Escape")
    wait_status(page, "paused", "e-stop")
    assert not page.js_errors, page.js_errors


def test_tablet_layout(browser, server: Server) -> None:
    page = browser.pages[0] if browser.pages else browser.new_page()
    page.set_viewport_size({"width": 820, "height": 1180})
    if not get_json(server, "/api/missions"):
        upload_via_api(server)
    open_dashboard(page, server, "#/missions")
    page.wait_for_selector(tid("mission-row"))
    runs = get_json(server, "/api/runs")
    views = [("#/missions", "missions"), ("#/history", "history")]
    if runs:
        views.append((f"#/runs/{runs[0]['id']}", "run"))
    for route, view in views:
        page.evaluate("(r) => { location.hash = r; }", route)
        page.wait_for_selector(tid(f"view-{view}"), state="visible")
        page.wait_for_function("document.body.dataset.ready === 'true'")
        overflow = page.evaluate("document.documentElement.scrollWidth - window.innerWidth")
        assert overflow <= 1, f"{route}: {overflow}px of horizontal overflow"
        box = page.locator(tid("estop")).bounding_box()
        assert box and box["y"] >= 0 and box["x"] + box["width"] <= 820
        screenshot(page, f"tablet_{view}")
    assert "e-stop" in page.inner_text(tid("shortcuts"))


def test_api_docs_load_offline_from_this_server(page, server: Server) -> None:
    """/api/docs is Swagger UI from this machine's files: every request stays on this origin, and it renders
    the API (a CDN at run time would fail here, and would run its scripts where the page keeps the token)."""
    foreign: list[str] = []

    def route(r) -> None:  # r: playwright's Route
        if r.request.url.startswith(server.base_url):
            r.continue_()
        else:
            foreign.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    page.goto(f"{server.base_url}/api/docs")
    page.wait_for_selector(".swagger-ui .info .title", timeout=UI_TIMEOUT_MS)
    assert "GeNIE Mission Control" in page.inner_text(".swagger-ui .info .title")
    page.wait_for_selector('[data-path="/api/rovers/{rover_id}/estop"]', timeout=UI_TIMEOUT_MS)
    assert foreign == [], foreign
    assert page.js_errors == []
    screenshot(page, "api_docs")
