"""The SDK HTTP API of the simulator: status codes, fields, error bodies, gating, control semantics."""

from __future__ import annotations

import base64
import math

import cv2
import numpy as np
import pytest
from fastapi.testclient import TestClient

from genie.sim.mission import GATE_DETAIL
from genie.sim.server import create_app
from tests.sim_helpers import exact_sim, flat_world

GATED = [
    ("POST", "/control", {"command": {"linear": 0, "angular": 0}}),
    ("POST", "/control-legacy", {"command": {"linear": 0, "angular": 0}}),
    ("GET", "/data", None),
    ("GET", "/v2/front", None),
    ("GET", "/v2/rear", None),
    ("GET", "/v2/screenshot", None),
    ("GET", "/screenshot", None),
    ("GET", "/checkpoints-list", None),
    ("POST", "/checkpoints-list", None),
    ("POST", "/checkpoint-reached", {}),
    ("POST", "/interventions/start", None),
    ("POST", "/interventions/end", None),
    ("POST", "/speak", {"text": "hi"}),
]


@pytest.fixture
def sim():
    return exact_sim()


@pytest.fixture
def client(sim):
    with TestClient(create_app(sim)) as c:
        yield c


def step(client: TestClient, seconds: float) -> dict:
    r = client.post("/sim/step", json={"seconds": seconds})
    assert r.status_code == 200, r.text
    return r.json()


def started(client: TestClient) -> dict:
    r = client.post("/start-mission")
    assert r.status_code == 200, r.text
    return r.json()


@pytest.mark.parametrize(("method", "path", "body"), GATED)
def test_gated_until_start_mission(client, method, path, body):
    r = client.request(method, path, json=body)
    assert r.status_code == 400
    assert r.json() == {"detail": GATE_DETAIL}


@pytest.mark.parametrize("path", ["/missions", "/missions-history", "/interventions/history", "/status"])
def test_never_gated(client, path):
    assert client.get(path).status_code == 200


def test_start_mission_nested_body_and_string_coordinates(client, sim):
    body = started(client)
    assert body["message"] == "Mission started successfully"
    inner = body["checkpoints_list"]
    assert inner["latest_scanned_checkpoint"] == 0
    items = inner["checkpoints_list"]
    assert [c["sequence"] for c in items] == [1, 2]
    for c, (x, y) in zip(items, sim.world.checkpoints_xy, strict=True):
        assert isinstance(c["latitude"], str) and isinstance(c["longitude"], str)
        assert isinstance(c["id"], int)
        e, n = sim.world.frame.to_enu(float(c["latitude"]), float(c["longitude"]))
        assert math.hypot(e - x, n - y) < 0.01  # 8 decimals ≈ 1 mm
    listed = client.get("/checkpoints-list").json()
    assert listed == inner
    assert client.post("/checkpoints-list").json() == inner
    m = client.get("/missions").json()["missions"]
    assert m[0]["slug"] == "sim-test" and m[0]["checkpoints_count"] == 2
    assert m[0]["distance_in_m"] == pytest.approx(10.0, abs=0.1)


def test_no_mission_configured_nothing_gated_mission_endpoints_fail():
    sim = exact_sim(mission=None)
    with TestClient(create_app(sim)) as c:
        assert c.post("/control", json={"command": {"linear": 0.1, "angular": 0}}).status_code == 200
        assert c.get("/data").status_code == 200
        r = c.post("/start-mission")
        assert r.status_code == 400 and "Missing required environment variables" in r.json()["detail"]
        assert c.post("/end-mission").status_code == 400
        assert c.post("/checkpoint-reached").status_code == 500
        assert c.get("/missions").json() == {"missions": []}


def test_control_bad_bodies(client):
    started(client)
    r = client.post("/control", content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code == 500 and r.text == "Internal Server Error"
    for body in ({}, {"command": None}, {"command": {}}, {"cmd": {"linear": 1}}):
        r = client.post("/control", json=body)
        assert r.status_code == 400 and r.json() == {"detail": "Command not provided"}, body
    r = client.post("/control", json={"command": {"linear": "fast", "angular": 0}})
    assert r.status_code == 400 and "linear" in r.json()["detail"]
    r = client.post("/control", json={"command": {"linear": 0, "angular": 0, "lamp": 7}})
    assert r.status_code == 400 and "lamp" in r.json()["detail"]
    r = client.post("/control", json={"command": {"linear": 5, "angular": -9}})  # SDK: no range check, clamped
    assert r.status_code == 200 and r.json() == {"message": "Command sent successfully"}
    s = step(client, 0.1)
    assert s["command"]["linear"] == 1.0 and s["command"]["angular"] == -1.0


def test_strict_control_rejects_out_of_range():
    sim = exact_sim(strict_control=True)
    with TestClient(create_app(sim)) as c:
        started(c)
        r = c.post("/control", json={"command": {"linear": 1.5, "angular": 0}})
        assert r.status_code == 400 and "linear" in r.json()["detail"]


def test_last_command_persists_then_watchdog_stops(client):
    started(client)
    assert client.post("/control", json={"command": {"linear": 1, "angular": 0}}).status_code == 200
    s1 = step(client, 2.0)
    assert s1["speed_mps"] > 1.0  # still executing the single command after 2 s
    s2 = step(client, 1.2)  # past 3 s without a new command
    assert s2["watchdog_stops"] == 1 and s2["command"]["linear"] == 0.0
    s3 = step(client, 3.0)
    assert s3["speed_mps"] == 0.0
    s4 = step(client, 5.0)
    assert (s4["east_m"], s4["north_m"]) == (s3["east_m"], s3["north_m"])  # never moving past the watchdog


def test_zero_commands_refresh_watchdog_and_streaming_keeps_moving(client):
    started(client)
    for _ in range(60):  # 6 s of streaming at 10 Hz
        client.post("/control", json={"command": {"linear": 0.5, "angular": 0}})
        step(client, 0.1)
    s = step(client, 0.0)
    assert s["watchdog_stops"] == 0 and s["speed_mps"] > 0.4
    assert s["north_m"] > 2.5


def test_data_fields_and_types(client, sim):
    started(client)
    assert client.get("/data").json() == {}  # no telemetry yet
    client.post("/control", json={"command": {"linear": 0.6, "angular": 0.2, "lamp": 1}})
    step(client, 2.5)
    d = client.get("/data").json()
    number = (int, float)
    for key in ("battery", "signal_level", "orientation", "speed", "gps_signal", "latitude", "longitude", "vibration"):
        assert isinstance(d[key], number) and not isinstance(d[key], bool), key
    assert d["lamp"] == 1
    assert 0 <= d["orientation"] < 360 and 0 <= d["signal_level"] <= 5
    assert d["timestamp"] == pytest.approx(sim.epoch(), abs=0.3)
    assert len(d["accels"]) == 100 and all(len(r) == 4 for r in d["accels"])
    assert len(d["gyros"]) == 1 and len(d["gyros"][0]) == 4 and len(d["mags"][0]) == 4
    assert all(len(r) == 5 for r in d["rpms"])
    assert np.mean([r[0] for r in d["accels"]]) == pytest.approx(1.0, abs=0.05)  # x up: gravity
    assert d["gyros"][0][0] > 5  # turning left: positive yaw rate in deg/s
    lat, lon = d["latitude"], d["longitude"]
    e, n = sim.world.frame.to_enu(lat, lon)
    st = step(client, 0.0)
    assert math.hypot(e - st["east_m"], n - st["north_m"]) < 2.0  # exact GPS, ≤ 1 s old at ~1 m/s


def _decode(b64: str) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(base64.b64decode(b64), np.uint8), cv2.IMREAD_COLOR)
    assert img is not None
    return img


def test_frames_v2(client, sim):
    started(client)
    step(client, 0.6)
    r = client.get("/v2/front")
    assert r.status_code == 200
    body = r.json()
    assert set(body) == {"front_frame", "timestamp"}
    raw = base64.b64decode(body["front_frame"])
    assert raw[:2] == b"\xff\xd8"  # JPEG
    assert _decode(body["front_frame"]).shape == (576, 1024, 3)
    assert isinstance(body["timestamp"], float) and body["timestamp"] <= sim.epoch()
    r = client.get("/v2/rear")
    assert r.status_code == 404 and r.json() == {"detail": "Rear camera is not available"}
    shot = client.get("/v2/screenshot").json()
    assert {"front_frame", "front_timestamp", "timestamp"} <= set(shot) and "rear_frame" not in shot
    # a fresh frame keeps coming at the frame rate; its timestamp moves on
    step(client, 1.0)
    assert client.get("/v2/front").json()["timestamp"] > body["timestamp"]


def test_rear_camera_on_mini():
    sim = exact_sim(robot={"profile": "earth_rover_mini"})
    with TestClient(create_app(sim)) as c:
        started(c)
        step(c, 0.5)
        body = c.get("/v2/rear").json()
        assert _decode(body["rear_frame"]).shape == (270, 480, 3)
        shot = c.get("/v2/screenshot").json()
        assert {"front_frame", "rear_frame", "front_timestamp", "rear_timestamp", "timestamp"} <= set(shot)
        assert shot["timestamp"] == max(shot["front_timestamp"], shot["rear_timestamp"])


def test_frames_503_fault_and_link_down(client):
    started(client)
    step(client, 0.5)
    assert client.post("/sim/faults", json={"kind": "frames_503", "duration_s": 1.0}).status_code == 200
    r = client.get("/v2/front")
    assert r.status_code == 503 and "detail" in r.json()
    step(client, 1.2)
    assert client.get("/v2/front").status_code == 200
    client.post("/sim/faults", json={"kind": "link_down", "duration_s": 5.0})
    r = client.post("/control", json={"command": {"linear": 1, "angular": 0}})
    assert r.status_code == 500 and r.json()["detail"].startswith("Failed to send control command")
    assert client.get("/status").json()["rtm"]["ready"] is False
    step(client, 2.5)  # no frame for > V2_FRAME_TIMEOUT_S
    assert client.get("/v2/front").status_code == 503
    r = client.post("/sim/faults", json={"kind": "nope"})
    assert r.status_code == 400


def test_watchdog_stops_robot_during_link_outage(client):
    started(client)
    client.post("/control", json={"command": {"linear": 1, "angular": 0}})
    step(client, 0.5)
    client.post("/sim/faults", json={"kind": "link_down", "duration_s": 10.0})
    s = step(client, 3.0)  # 3 s after the last delivered command: the watchdog fires, decelerating
    assert s["watchdog_stops"] == 1 and s["command"]["linear"] == 0.0 and s["stop_pending"] is True
    assert step(client, 1.2)["speed_mps"] == 0.0
    r = client.post("/control", json={"command": {"linear": 1, "angular": 0}})
    assert r.status_code == 500
    s = step(client, 8.0)
    assert s["stop_pending"] is False and s["speed_mps"] == 0.0


def test_screenshot_legacy_png(client):
    started(client)
    step(client, 0.5)
    r = client.get("/screenshot")
    assert r.status_code == 404 and r.json() == {"detail": "Views not available: rear"}
    r = client.get("/screenshot", params={"view_types": "front,bogus"})
    assert r.status_code == 400 and r.json() == {"detail": "Invalid view type: bogus"}
    body = client.get("/screenshot", params={"view_types": "front,map"}).json()
    assert {"front_frame", "map_frame", "timestamp"} <= set(body)
    assert base64.b64decode(body["front_frame"])[:8] == b"\x89PNG\r\n\x1a\n"


def test_checkpoint_reached_too_far_then_sequence_to_completion(client, sim):
    started(client)
    step(client, 1.5)
    r = client.post("/checkpoint-reached", json={})
    assert r.status_code == 400
    detail = r.json()["detail"]
    assert detail["error"] == "Bot is not within 15 meters from the checkpoint"
    assert detail["proximate_distance_to_checkpoint"] == pytest.approx(20.0, abs=0.5)
    client.post("/sim/teleport", json={"east_m": 0.0, "north_m": 12.0, "heading_deg": 0})
    step(client, 1.5)
    r = client.post("/checkpoint-reached", json={})
    assert r.status_code == 200, r.text
    assert r.json() == {
        "message": "Checkpoint reached successfully",
        "next_checkpoint_sequence": 2,
        "mission_completed": False,
    }
    assert client.get("/checkpoints-list").json()["latest_scanned_checkpoint"] == 1
    client.post("/sim/teleport", json={"east_m": 9.0, "north_m": 20.0, "heading_deg": 90})
    client.post("/control", json={"command": {"linear": 0.3, "angular": 0}})
    step(client, 1.5)
    r = client.post("/checkpoint-reached", json={})
    assert r.status_code == 200 and r.json()["mission_completed"] is True
    s = step(client, 0.5)
    assert s["command"]["linear"] == 0.0 and s["speed_mps"] == 0.0  # the SDK's own confirmed stop
    r = client.post("/control", json={"command": {"linear": 0, "angular": 0}})
    assert r.status_code == 400 and r.json() == {"detail": GATE_DETAIL}  # session over
    rides = client.get("/missions-history").json()["mission_rides"]
    assert rides[-1]["success"] is True and rides[-1]["latest_scanned_checkpoint"] == 2
    assert set(rides[-1]) == {
        "id",
        "mission_slug",
        "success",
        "latest_scanned_checkpoint",
        "status",
        "start_time",
        "end_time",
    }


def test_interventions(client):
    started(client)
    step(client, 1.2)
    r = client.post("/interventions/end")
    assert r.status_code == 400 and r.json() == {"detail": "No active intervention found"}
    r = client.post("/interventions/start")
    assert r.status_code == 200
    body = r.json()
    assert body["message"] == "Intervention started successfully" and len(body["intervention_id"]) == 36
    r = client.post("/interventions/end")
    assert r.status_code == 200 and r.json() == {"message": "Intervention ended successfully"}
    hist = client.get("/interventions/history").json()["interventions"]
    assert len(hist) == 1
    assert set(hist[0]) == {"ride_id", "start_time", "end_time", "mission_name", "mission_slug", "bot_name", "bot_slug"}
    assert hist[0]["end_time"] is not None


def test_end_mission(client):
    r = client.post("/end-mission")
    assert r.status_code == 503 and r.json()["detail"].startswith("Cannot end the mission")
    started(client)
    client.post("/control", json={"command": {"linear": 1, "angular": 0}})
    step(client, 0.5)
    assert client.post("/end-mission").json() == {"message": "Mission ended successfully"}
    assert step(client, 0.5)["speed_mps"] == 0.0
    assert client.get("/data").status_code == 400


def test_status_speak_and_http_errors(client):
    s = client.get("/status").json()
    for key in (
        "browser_ready",
        "browser_error",
        "mission_started",
        "rtm",
        "video",
        "ingest_connected",
        "ingest_connections",
        "telemetry_age_s",
    ):
        assert key in s
    assert set(s["rtm"]) == {"ready", "aborted", "dispatched", "delivered", "failed", "last_error", "last_delivered_at"}
    assert set(s["video"]["front"]) == {
        "loop_running",
        "latest_frame_age_s",
        "captures_total",
        "failures_total",
        "last_error",
    }
    started(client)
    assert client.get("/status").json()["mission_started"] is True
    assert client.post("/speak", json={"text": "hello"}).json() == {"message": "Speech sent to rover"}
    assert client.post("/speak", json={}).json() == {"detail": "Text not provided"}
    assert client.get("/nowhere").json() == {"detail": "Not Found"}
    r = client.get("/control")
    assert r.status_code == 405 and r.json() == {"detail": "Method Not Allowed"}
    r = client.get("/feed", params={"view": "side"})
    assert r.status_code == 400 and r.json() == {"detail": "Invalid view: side. Use front or rear"}


def test_sim_endpoints_validate(client):
    r = client.post("/sim/scenario", json={"scenario": {"world": {"sed": 3}}})
    assert r.status_code == 400 and "world.sed" in r.json()["detail"]
    assert client.post("/sim/step", json={"seconds": -1}).status_code == 400
    started(client)
    step(client, 0.5)
    gt = client.get("/sim/groundtruth").json()
    mask = cv2.imdecode(np.frombuffer(base64.b64decode(gt["mask_png"]), np.uint8), cv2.IMREAD_UNCHANGED)
    assert mask.shape == (576, 1024) and set(np.unique(mask)) <= {0, 255} and mask[-1, 512] == 255
    assert gt["bev"]["rows"] == 240


def test_world_reset_restores_start():
    sim = exact_sim(world=flat_world())
    with TestClient(create_app(sim)) as c:
        started(c)
        c.post("/control", json={"command": {"linear": 1, "angular": 0}})
        step(c, 1.0)
        assert c.post("/sim/reset").status_code == 200
        s = step(c, 0.0)
        assert s["north_m"] == 0.0 and s["sim_time_s"] == 0.0
