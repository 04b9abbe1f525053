"""The operator alerts (``backend.services.alerts``, ``GET /api/alerts``): each condition is raised while it
holds and cleared when it ends, with its one action; the stale-camera threshold comes from the settings.

A real supervisor of a run that has no worker (it is never started) is fed the worker's reports the way its
thread would feed them, so the alerts see exactly the state a live run has; time is passed in, not slept.
"""

from __future__ import annotations

import time

import pytest
from sqlmodel import Session

from backend.core.settings import Settings
from backend.models import Run
from backend.services.alerts import current_alerts
from backend.services.run import RunSupervisor, Supervision
from backend.services.run import channel as ch
from genie.evaluation.options import RunOptions
from missions import Mission, MissionCheckpoint
from tests.server.conftest import AUTH, LiveServer, short_mission_yaml


def _kinds(alerts: list[dict]) -> list[str]:
    return [a["kind"] for a in alerts]


@pytest.fixture
def sup(fresh_server: LiveServer):
    """An active run 1 on rover ``sim``, registered with the manager, whose worker never starts."""
    srv = fresh_server
    assert srv.upload("m.yaml", short_mission_yaml("m")).status_code == 201
    with Session(srv.app.state.engine) as s:
        s.add(Run(mission_id=1, rover="sim", status="starting", checkpoints_total=2))
        s.commit()
    manager = srv.app.state.manager
    mission = Mission(name="m", checkpoints=[MissionCheckpoint(1, 22.3, 114.17), MissionCheckpoint(2, 22.31, 114.17)])
    slot = manager.rovers["sim"]
    s = RunSupervisor(manager, 1, mission, (22.3, 114.17), slot, RunOptions(), Supervision())
    slot.active_run_id = 1
    manager.active[1] = s
    try:
        yield s
    finally:
        manager.active.pop(1, None)
        slot.active_run_id = None


def _telemetry(frame_age_s: float) -> ch.HubMessage:
    return ch.HubMessage(
        {
            "type": "telemetry",
            "t": 1.0,
            "target_index": 0,
            "command": {"linear": 0.3, "angular": 0.0, "reason": "drive"},
            "frame_age_s": frame_age_s,
            "cycle_ms": 50.0,
            "reports_dropped": 0,
            "distance_to_go_m": 10.0,
        }
    )


def test_intervention_request_is_raised_until_an_intervention_answers_it(fresh_server: LiveServer, sup):
    settings = fresh_server.settings
    sup._do(sup.state.worker_started())
    assert sup.status == "running" and current_alerts(settings, sup.m) == []
    sup._apply(ch.Attention(True, {"east_m": 1.0, "north_m": 2.0, "checkpoint": 2}))
    (alert,) = current_alerts(settings, sup.m)
    assert alert["kind"] == "intervention_request" and alert["level"] == "critical"
    assert alert["run_id"] == 1 and alert["rover"] == "sim" and alert["id"] == "intervention_request:1"
    assert (alert["action"], alert["action_label"]) == ("start_intervention", "Start intervention")
    assert "asks for an intervention" in alert["message"] and "checkpoint 2" in alert["message"]
    # over HTTP, as the page polls it
    body = fresh_server.get("/api/alerts").json()
    assert _kinds(body["alerts"]) == ["intervention_request"] and body["stale_camera_s"] == 3.0
    # the operator starts an intervention: answered (the worker still waits, until the intervention ends)
    sup.start_intervention(7)
    assert current_alerts(settings, sup.m) == []
    sup.end_intervention()
    sup._apply(ch.Attention(False))
    assert current_alerts(settings, sup.m) == []


def test_lost_link_is_raised_until_the_rover_answers(fresh_server: LiveServer, sup):
    settings = fresh_server.settings
    sup._do(sup.state.worker_started())
    sup._apply(ch.LinkLost("no answer for 8 s"))
    assert (sup.status, sup.pause_reason) == ("paused", "link_lost")
    (alert,) = current_alerts(settings, sup.m)
    assert alert["kind"] == "link_lost" and alert["level"] == "critical"
    assert (alert["action"], alert["action_label"]) == ("estop", "E-STOP")
    assert "lost the link to rover sim" in alert["message"]
    sup._apply(ch.LinkBack())  # the rover took a stop again: the operator resumes when ready
    assert current_alerts(settings, sup.m) == []


def test_stale_camera_follows_the_threshold_in_the_settings(fresh_server: LiveServer, sup, monkeypatch):
    monkeypatch.setenv("GENIE_ALERT_STALE_CAMERA_S", "1.5")
    settings = Settings(data_dir=fresh_server.settings.data_dir, database_url=fresh_server.settings.db_url)
    assert settings.alert_stale_camera_s == 1.5
    assert current_alerts(settings, sup.m) == []  # starting: no camera expected yet
    sup._do(sup.state.worker_started())
    t0 = time.monotonic()
    assert current_alerts(settings, sup.m, now=t0 + 1.0) == []  # grace from the start
    assert _kinds(current_alerts(settings, sup.m, now=t0 + 2.0)) == ["stale_camera"]  # never a frame
    sup._apply(_telemetry(0.2))
    t1 = time.monotonic()
    assert current_alerts(settings, sup.m, now=t1) == []
    (alert,) = current_alerts(settings, sup.m, now=t1 + 1.5)  # no report since: the frame keeps ageing
    assert alert["kind"] == "stale_camera" and alert["level"] == "warning"
    assert (alert["action"], alert["action_label"]) == ("pause_run", "Pause run")
    assert alert["age_s"] == pytest.approx(1.7, abs=0.1) and "limit 1.5 s" in alert["message"]
    sup._apply(_telemetry(2.0))  # a report of an old frame: stale at once
    assert _kinds(current_alerts(settings, sup.m)) == ["stale_camera"]
    # a larger threshold: the same frame is fine
    assert current_alerts(Settings(data_dir=settings.data_dir, alert_stale_camera_s=5.0), sup.m) == []
    sup._apply(_telemetry(0.1))  # frames again: cleared
    assert current_alerts(settings, sup.m) == []
    # paused: nothing drives blind (and "Pause run" would answer nothing)
    sup._apply(_telemetry(9.0))
    sup.pause()
    assert current_alerts(settings, sup.m) == []
    sup.resume()  # the age counts from the resume
    assert current_alerts(settings, sup.m) == []
    assert _kinds(current_alerts(settings, sup.m, now=time.monotonic() + 2.0)) == ["stale_camera"]


def test_degraded_database_is_raised_and_cleared(fresh_server: LiveServer):
    srv = fresh_server
    manager = srv.app.state.manager
    assert srv.get("/api/alerts").json()["alerts"] == []
    manager.writer.degraded = "disk I/O error"
    try:
        (alert,) = srv.get("/api/alerts").json()["alerts"]
    finally:
        manager.writer.degraded = None
    assert alert["kind"] == "database" and alert["run_id"] is None and alert["id"] == "database"
    assert (alert["action"], alert["action_label"]) == ("system_status", "System status")
    assert "writes failing (disk I/O error)" in alert["message"]
    assert srv.get("/api/alerts").json()["alerts"] == []
    # the SQLite file gone (moved away, as a careless clean-up would) and back
    db = srv.settings.data_dir / "genie.db"
    moved = db.with_name("genie.db.moved")
    db.rename(moved)
    try:
        (alert,) = srv.get("/api/alerts").json()["alerts"]
        assert alert["kind"] == "database" and "is missing" in alert["message"]
        assert srv.get("/api/health").json()["status"] == "degraded"
    finally:
        moved.rename(db)
    assert srv.get("/api/alerts").json()["alerts"] == []
    assert srv.get("/api/alerts", headers=AUTH).status_code == 200


def test_alerts_stack_critical_first(fresh_server: LiveServer, sup):
    settings, manager = fresh_server.settings, sup.m
    sup._do(sup.state.worker_started())
    sup._apply(_telemetry(10.0))
    manager.writer.degraded = "database is locked"
    try:
        sup._apply(ch.Attention(True, {"east_m": 0.0, "north_m": 0.0, "checkpoint": 1}))
        assert _kinds(current_alerts(settings, manager)) == ["intervention_request", "database", "stale_camera"]
    finally:
        manager.writer.degraded = None
