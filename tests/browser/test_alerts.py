"""Operator alerts in the dashboard (frontend/js/alerts.js) against a real ``genie serve`` on the simulator.

Two conditions are provoked for real: the database degrades (its SQLite file is moved away while the server
runs) and the camera goes stale (the simulator's ``frames_503`` fault). Each raises a banner on every page
with its reason and its one action; the banners stack; acknowledging keeps a banner but silences it; the
mute switch survives a reload; the stale camera's action (Pause run) answers it, and the banners clear
themselves when their condition ends. The intervention request and the lost link are covered server-side
(tests/server/test_alerts.py): the simulator has no quick way to make the navigator give up.
"""

from __future__ import annotations

import httpx
import pytest

from tests.browser.conftest import Server, screenshot
from tests.browser.test_dashboard import GOOD_MISSION, get_json, open_dashboard, poll, start_run_via_api, tid

pytestmark = [pytest.mark.browser, pytest.mark.slow]

#: the simulator, perception and planner warm up slowly on a 2-core machine
RUN_START_S = 180.0
#: shorter than the navigator's stale_frame_abort_s (20 s), long enough for the checks below
FRAMES_FAULT_S = 15.0


def alert(kind: str, extra: str = "") -> str:
    return tid("alert", f"[data-kind={kind}]{extra}")


def _upload(server: Server) -> dict:
    """The example mission; read again when a loaded machine made the parse sandbox give up (5 s)."""
    for _ in range(3):
        with server.client() as c:
            r = c.post("/api/missions", files={"file": (GOOD_MISSION.name, GOOD_MISSION.read_bytes())})
        if r.status_code == 201:
            return r.json()
        assert r.status_code == 422 and "longer than" in r.text, r.text
    raise AssertionError(f"the mission upload timed out three times: {r.text}")


def _alerts(server: Server) -> list[dict]:
    return get_json(server, "/api/alerts")["alerts"]


def test_alerts_banner_sound_acknowledge_mute_and_clear(page, server: Server) -> None:
    mission = _upload(server)
    run = start_run_via_api(server, mission["id"])
    run_id = run["id"]
    poll(lambda: get_json(server, f"/api/runs/{run_id}")["status"] == "running", RUN_START_S, 1.0, "the run to start")
    # telemetry flows (no stale camera) before the faults go in
    poll(lambda: _alerts(server) == [] and len(get_json(server, f"/api/runs/{run_id}/events")) > 0, 60, 0.5, "calm")

    open_dashboard(page, server, "#/missions")
    assert page.is_hidden(tid("alert-banners"))
    assert page.get_attribute("body", "data-alert-sound") == "none"
    assert page.get_attribute(tid("alert-mute"), "aria-pressed") == "false"

    db = server.data_dir / "genie.db"
    moved = db.with_name("genie.db.moved")
    db.rename(moved)
    try:
        # -- degraded database: its reason and a link to the system status
        banner = page.wait_for_selector(alert("database"), timeout=15_000)
        assert "Database degraded" in banner.inner_text() and "missing" in banner.inner_text()
        link = banner.query_selector(tid("alert-action"))
        assert link.inner_text() == "System status" and link.get_attribute("href") == "/api/health"
        page.wait_for_selector("body[data-alert-sound=on]")

        # -- stale camera: the simulator's camera fails; "Pause run" is the action; the banners stack
        sim_url = next(r["url"] for r in get_json(server, "/api/rovers") if r["id"] == "sim")
        r = httpx.post(f"{sim_url}/sim/faults", json={"kind": "frames_503", "duration_s": FRAMES_FAULT_S}, timeout=10)
        assert r.status_code == 200, r.text
        stale = page.wait_for_selector(alert("stale_camera"), timeout=15_000)
        assert f"Run {run_id}" in stale.inner_text() and "camera frame" in stale.inner_text()
        assert stale.query_selector(tid("alert-action")).inner_text() == "Pause run"
        assert page.locator(tid("alert")).count() == 2
        # critical first, then by kind: both warnings here, the database (not per run) before the run's
        kinds = page.eval_on_selector_all(tid("alert"), "ns => ns.map(n => n.dataset.kind)")
        assert kinds == ["database", "stale_camera"], kinds
        assert page.title().startswith("⚠ (2)")
        screenshot(page, "alerts")

        # -- on every page
        page.click(tid("nav-history"))
        page.wait_for_selector("body[data-page=history][data-ready=true]")
        assert page.is_visible(alert("database")) and page.is_visible(alert("stale_camera"))

        # -- acknowledged: silent, still shown while the condition holds
        page.click(f"{alert('database')} {tid('alert-ack')}")
        page.wait_for_selector(alert("database", "[data-acked=true]"))
        assert page.inner_text(f"{alert('database')} {tid('alert-ack')}") == "Acknowledged"
        assert page.get_attribute("body", "data-alert-sound") == "on"  # the stale camera still sounds
        page.click(f"{alert('stale_camera')} {tid('alert-ack')}")
        page.wait_for_selector("body[data-alert-sound=acknowledged]")
        assert int(page.get_attribute("body", "data-alert-tones") or 0) >= 1  # the tone was played
        page.wait_for_timeout(2000)  # a few polls later: still there, still acknowledged
        assert page.is_visible(alert("database", "[data-acked=true]"))

        # -- the stale camera's action answers it: the run pauses and its banner goes (the fault still holds)
        page.click(f"{alert('stale_camera')} {tid('alert-action')}")
        poll(lambda: get_json(server, f"/api/runs/{run_id}")["status"] == "paused", 20, 0.3, "the pause")
        assert get_json(server, f"/api/runs/{run_id}")["reason"] == "operator"
        page.wait_for_selector(alert("stale_camera"), state="detached", timeout=15_000)
        active = httpx.get(f"{sim_url}/sim/faults", timeout=10).json()["active"]
        assert [f["kind"] for f in active] == ["frames_503"], active

        # -- mute: kept in localStorage, across a reload (the database is still degraded: its banner comes back)
        page.click(tid("alert-mute"))
        assert page.get_attribute(tid("alert-mute"), "aria-pressed") == "true"
        assert page.evaluate("localStorage.getItem('genie.alerts_muted')") == "true"
        page.reload()
        page.wait_for_selector("body[data-ready=true]")
        page.wait_for_selector(alert("database", "[data-acked=false]"), timeout=15_000)
        assert page.get_attribute(tid("alert-mute"), "aria-pressed") == "true"
        page.wait_for_selector("body[data-alert-sound=muted]")

    finally:
        if moved.exists():
            moved.rename(db)

    # -- the database is back: its banner clears by itself; nothing left, nothing sounds
    page.wait_for_selector(alert("database"), state="detached", timeout=15_000)
    page.wait_for_selector("body[data-alerts='0']")
    assert page.is_hidden(tid("alert-banners"))
    assert page.get_attribute("body", "data-alert-sound") == "none"
    assert not page.title().startswith("⚠")
    page.click(tid("alert-mute"))
    assert page.evaluate("localStorage.getItem('genie.alerts_muted')") == "false"
    assert page.js_errors == [], page.js_errors
