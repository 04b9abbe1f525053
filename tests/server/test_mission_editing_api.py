"""Missions from the map editor and from a rover, over real HTTP: create (POST /new) and update (PUT) with the
readers' checks, export in every format (and the export uploads back to the same checkpoints), import of a
rover's ``/checkpoints-list`` from the built-in simulator and from a fake SDK that misbehaves."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import httpx
import pytest

from missions import FORMATS, parse_mission
from tests.server.conftest import AUTH, LiveServer, serve, settings_for

CPS = [
    {"lat": 51.49845403, "lon": -0.17424602, "name": "Start, gate “A”", "radius_m": 4.0},
    {"lat": 51.49914597, "lon": -0.17424601, "name": "<corner> & co"},
    {"lat": 51.49914597, "lon": -0.17555399, "name": "北 corner", "radius_m": 12.5},
]
BODY = {"name": "Drawn loop", "description": "drawn on the map", "radius_m": 6.0, "points": 3, "checkpoints": CPS}


class FakeSdk:
    """An Earth Rovers SDK that answers ``/checkpoints-list`` with whatever the test sets."""

    def __init__(self) -> None:
        self.status, self.body = 200, b"{}"
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:
                self.send_response(fake.status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(fake.body)))
                self.end_headers()
                self.wfile.write(fake.body)

            def log_message(self, *_args) -> None:
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    def answer(self, status: int, body: object) -> None:
        self.status = status
        self.body = body if isinstance(body, bytes) else json.dumps(body).encode()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture(scope="module")
def fake_sdk() -> Iterator[FakeSdk]:
    sdk = FakeSdk()
    yield sdk
    sdk.close()


@pytest.fixture(scope="module")
def srv(tmp_path_factory, fake_sdk: FakeSdk) -> Iterator[LiveServer]:
    """A server whose real rover ("real") is the fake SDK; no simulator."""
    settings = settings_for(tmp_path_factory.mktemp("genie-edit"), rover_url=fake_sdk.url)
    with serve(settings, start_simulator=False) as live:
        yield live


def _put(srv: LiveServer, mission_id: int, body: object, auth: bool = True) -> httpx.Response:
    return srv.client.put(f"/api/missions/{mission_id}", json=body, headers=AUTH if auth else None)


def test_create_stores_the_checkpoints_and_a_yaml_original(srv: LiveServer):
    r = srv.post("/api/missions/new", json=BODY)
    assert r.status_code == 201, r.text
    m = r.json()
    assert (m["name"], m["format"], m["filename"], m["points"], m["radius_m"]) == (
        "Drawn loop",
        "yaml",
        "drawn_loop.yaml",
        3,
        6.0,
    )
    assert [(c["lat"], c["lon"], c["name"], c["radius_m"]) for c in m["checkpoints"]] == [
        (c["lat"], c["lon"], c["name"], c.get("radius_m")) for c in CPS
    ]
    assert m["checkpoints_enu"][0] == [0.0, 0.0] and m["checkpoints_enu"][1][1] > 70  # ~77 m north
    assert srv.get(f"/api/missions/{m['id']}").json() == m
    # the original file is the native YAML, which reads back to the same mission
    raw = srv.get(f"/api/missions/{m['id']}/file").text
    back = parse_mission(raw, "yaml", "drawn_loop.yaml")
    assert back.name == "Drawn loop" and back.description == "drawn on the map" and back.radius_m == 6.0
    assert [c.radius_m for c in back.checkpoints] == [4.0, None, 12.5]


BAD_BODIES = [
    # (what changes, words the 422 must hold)
    ({"checkpoints": []}, ["no checkpoints"]),
    ({"checkpoints": [{"lat": 95.0, "lon": 0.0}]}, ["checkpoints[0].latitude", "latitude 95", "[-90, 90]"]),
    ({"checkpoints": [*CPS, {"lat": 1.0, "lon": 181.0}]}, ["checkpoints[3].longitude", "181"]),
    ({"checkpoints": [{"lat": 1.0, "lon": 2.0, "radius_m": 0.0}]}, ["checkpoints[0].radius_m", "(0, 500]"]),
    ({"checkpoints": [{"lat": 1.0, "lon": 2.0, "radius_m": 501}]}, ["radius_m", "(0, 500]"]),
    ({"checkpoints": [{"lat": "51.5", "lon": 2.0}]}, ["checkpoints.0.lat", "number"]),
    ({"checkpoints": [{"lat": True, "lon": 2.0}]}, ["checkpoints.0.lat"]),
    ({"checkpoints": [{"lat": 1.0}]}, ["checkpoints.0.lon", "required"]),
    ({"checkpoints": [{"lat": 1.0, "lon": 2.0, "alt": 3}]}, ["checkpoints.0.alt", "not permitted"]),
    ({"checkpoints": [{"lat": 1.0 + i * 1e-5, "lon": 2.0} for i in range(501)]}, ["too many checkpoints", "500"]),
    ({"name": "   "}, ["name", "must not be empty"]),
    ({"radius_m": -1.0}, ["radius_m", "(0, 500]"]),
    ({"time_limit_s": 0.0}, ["time_limit_s"]),
    ({"points": 11}, ["points"]),
    ({"rules": "/etc/passwd"}, ["rules", "/etc/passwd", "bundled"]),
    ({"rules": "no_such_rules"}, ["rules", "no_such_rules"]),
    ({"scenario": "../x"}, ["scenario", "../x"]),
    ({"scenario": "no_such_world"}, ["scenario", "no_such_world", "bundled"]),
    ({"extra": 1}, ["extra", "not permitted"]),
]


@pytest.mark.parametrize(("change", "words"), BAD_BODIES, ids=[str(i) for i in range(len(BAD_BODIES))])
def test_create_refuses_bad_missions_naming_the_problem(srv: LiveServer, change: dict, words: list[str]):
    before = len(srv.get("/api/missions").json())
    r = srv.post("/api/missions/new", json={**BODY, **change})
    assert r.status_code == 422, r.text
    detail = r.json()["detail"]
    assert isinstance(detail, str)
    for w in words:
        assert w in detail, (w, detail)
    assert len(srv.get("/api/missions").json()) == before  # nothing stored


def test_create_and_update_need_the_token(srv: LiveServer):
    assert srv.post("/api/missions/new", json=BODY, auth=False).status_code == 401
    assert srv.post("/api/missions/new", json=BODY, headers={"Authorization": "Bearer nope"}).status_code == 403
    m = srv.post("/api/missions/new", json=BODY).json()
    assert _put(srv, m["id"], BODY, auth=False).status_code == 401
    assert srv.post("/api/missions/import-rover", json={"rover": "real"}, auth=False).status_code == 401


def test_update_replaces_checkpoints_and_fields(srv: LiveServer):
    m = srv.post("/api/missions/new", json=BODY).json()
    moved = [{**CPS[2], "lat": 51.4999}, CPS[0]]  # reordered, one moved, one deleted
    r = _put(srv, m["id"], {**BODY, "name": "Edited", "rules": "erc", "checkpoints": moved})
    assert r.status_code == 200, r.text
    e = r.json()
    assert e["id"] == m["id"] and e["name"] == "Edited" and e["filename"] == "edited.yaml"
    assert [(c["lat"], c["name"], c["radius_m"]) for c in e["checkpoints"]] == [
        (51.4999, "北 corner", 12.5),
        (51.49845403, "Start, gate “A”", 4.0),
    ]
    assert [c["sequence"] for c in e["checkpoints"]] == [1, 2]
    assert srv.get(f"/api/missions/{m['id']}").json()["checkpoints"] == e["checkpoints"]
    assert "Edited" in srv.get(f"/api/missions/{m['id']}/file").text
    # bad input leaves it as it was
    bad = _put(srv, m["id"], {**BODY, "checkpoints": [{"lat": -91.0, "lon": 0.0}]})
    assert bad.status_code == 422 and "latitude -91" in bad.json()["detail"]
    assert srv.get(f"/api/missions/{m['id']}").json()["name"] == "Edited"
    assert _put(srv, 999999, BODY).status_code == 404
    assert _put(srv, m["id"], {"name": "x"}).status_code == 422


def test_update_is_refused_once_a_run_used_the_mission(srv: LiveServer):
    from sqlmodel import Session

    from backend.models import Run

    m = srv.post("/api/missions/new", json=BODY).json()
    with Session(srv.app.state.engine) as s:
        s.add(Run(mission_id=m["id"], rover="sim", status="stopped", checkpoints_total=3))
        s.commit()
    r = _put(srv, m["id"], {**BODY, "name": "changed"})
    assert r.status_code == 409 and "new mission" in r.json()["detail"], r.text
    assert srv.get(f"/api/missions/{m['id']}").json()["name"] == "Drawn loop"


@pytest.mark.parametrize("fmt", FORMATS)
def test_export_in_every_format_uploads_back_to_the_same_checkpoints(srv: LiveServer, fmt: str):
    m = srv.post("/api/missions/new", json=BODY).json()
    r = srv.get(f"/api/missions/{m['id']}/export", params={"format": fmt})
    assert r.status_code == 200, r.text
    ext = {"sdk-json": "json", "gpx": "gpx", "qgc-plan": "plan", "csv": "csv", "yaml": "yaml"}[fmt]
    assert r.headers["content-disposition"] == f'attachment; filename="drawn_loop.{ext}"'
    want_type = {
        "sdk-json": "application/json",
        "qgc-plan": "application/json",
        "gpx": "application/gpx+xml",
        "csv": "text/csv",
        "yaml": "application/yaml",
    }[fmt]
    assert r.headers["content-type"].startswith(want_type), r.headers["content-type"]
    up = srv.upload(f"drawn_loop.{ext}", r.content)
    assert up.status_code == 201, up.text
    back = up.json()
    assert back["format"] == fmt
    assert [(c["lat"], c["lon"]) for c in back["checkpoints"]] == [(c["lat"], c["lon"]) for c in CPS]
    radii = [c["radius_m"] if c["radius_m"] is not None else back["radius_m"] for c in back["checkpoints"]]
    if fmt == "sdk-json":  # carries no radius: every checkpoint gets the default
        assert radii == [15.0, 15.0, 15.0]
    else:
        assert radii == [4.0, 6.0, 12.5]
    if fmt != "qgc-plan":  # QGC waypoints have no names
        assert [c["name"] for c in back["checkpoints"]] == [c["name"] for c in CPS]


def test_export_errors(srv: LiveServer):
    m = srv.post("/api/missions/new", json=BODY).json()
    r = srv.get(f"/api/missions/{m['id']}/export", params={"format": "kml"})
    assert r.status_code == 422 and "format" in r.json()["detail"], r.text
    assert srv.get("/api/missions/999999/export").status_code == 404
    # the default is the native YAML
    default = srv.get(f"/api/missions/{m['id']}/export")
    assert default.status_code == 200 and default.headers["content-disposition"].endswith('drawn_loop.yaml"')
    # an uploaded mission exports too
    up = srv.upload("rows.csv", "lat,lon,name\n1.5,2.5,a\n1.6,2.5,b\n").json()
    gpx = srv.get(f"/api/missions/{up['id']}/export", params={"format": "gpx"})
    assert (
        gpx.status_code == 200
        and 'lat="1.5" lon="2.5"' in gpx.text
        and 'filename="rows.gpx"' in str(gpx.headers["content-disposition"])
    )


def test_import_from_a_fake_sdk(srv: LiveServer, fake_sdk: FakeSdk):
    items = [
        {"id": 1001, "sequence": 2, "latitude": "51.49914597", "longitude": "-0.17424601"},
        {"id": 1000, "sequence": 1, "latitude": "51.49845403", "longitude": "-0.17424602"},
    ]
    fake_sdk.answer(200, {"checkpoints_list": items, "latest_scanned_checkpoint": 0})
    r = srv.post("/api/missions/import-rover", json={"rover": "real", "name": "From the SDK"})
    assert r.status_code == 201, r.text
    m = r.json()
    assert m["name"] == "From the SDK" and m["format"] == "sdk-json"
    assert [(c["sequence"], c["lat"], c["lon"]) for c in m["checkpoints"]] == [
        (1, 51.49845403, -0.17424602),
        (2, 51.49914597, -0.17424601),
    ]
    assert json.loads(srv.get(f"/api/missions/{m['id']}/file").content)["checkpoints_list"] == items
    unnamed = srv.post("/api/missions/import-rover", json={"rover": "real"}).json()
    assert unnamed["name"].endswith("checkpoints") and fake_sdk.url in unnamed["name"]


FAKE_FAULTS = [
    # (status, body, HTTP status mission control answers, words)
    (400, {"detail": "Call /start-mission endpoint to start a mission"}, 409, ["no started mission", "start-mission"]),
    (500, {"detail": "Failed to retrieve checkpoints list"}, 502, ["500", "Failed to retrieve"]),
    (200, b"not json", 502, ["not valid", "JSON"]),
    (200, {"checkpoints_list": []}, 502, ["not valid", "no checkpoints"]),
    (200, {"checkpoints_list": [{"latitude": "95", "longitude": "0"}]}, 502, ["latitude 95"]),
    (200, {"checkpoints_list": [{"latitude": "1"}]}, 502, ["longitude", "missing"]),
    (200, b"[" * 5000, 502, ["nested too deeply"]),
    (200, b" " * 2_000_000, 502, ["larger than"]),
]


@pytest.mark.parametrize(
    ("status", "body", "want", "words"), FAKE_FAULTS, ids=[str(i) for i in range(len(FAKE_FAULTS))]
)
def test_import_refuses_what_a_rover_gets_wrong(srv: LiveServer, fake_sdk: FakeSdk, status, body, want, words):
    before = len(srv.get("/api/missions").json())
    fake_sdk.answer(status, body)
    r = srv.post("/api/missions/import-rover", json={"rover": "real"})
    assert r.status_code == want, r.text
    for w in words:
        assert w in r.json()["detail"], (w, r.json())
    assert len(srv.get("/api/missions").json()) == before


def test_import_bad_requests(srv: LiveServer):
    r = srv.post("/api/missions/import-rover", json={"rover": "moon"})
    assert r.status_code == 404 and "moon" in r.json()["detail"] and "real" in r.json()["detail"]
    assert srv.post("/api/missions/import-rover", json={}).status_code == 422
    assert srv.post("/api/missions/import-rover", json={"rover": 1}).status_code == 422


def test_import_from_an_unreachable_rover(tmp_path):
    with serve(settings_for(tmp_path, rover_url="http://127.0.0.1:9"), start_simulator=False) as live:
        r = live.post("/api/missions/import-rover", json={"rover": "real"})
        assert r.status_code == 502 and "not reachable" in r.json()["detail"], r.text


@pytest.mark.slow
def test_import_from_the_built_in_simulator(server: LiveServer):
    # the SDK lists checkpoints once a mission is started (as the real one does)
    server.sim("/start-mission", "POST")
    listed = server.sim("/checkpoints-list")["checkpoints_list"]
    r = server.post("/api/missions/import-rover", json={"rover": "sim", "name": "sim import"})
    assert r.status_code == 201, r.text
    m = r.json()
    assert len(m["checkpoints"]) == len(listed) >= 1
    for c, item in zip(m["checkpoints"], listed, strict=True):
        assert c["lat"] == pytest.approx(float(item["latitude"]), abs=1e-8)
        assert c["lon"] == pytest.approx(float(item["longitude"]), abs=1e-8)
