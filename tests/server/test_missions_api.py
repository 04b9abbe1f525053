"""Missions over real HTTP: every bundled example format uploads; bad uploads name their problem and store
nothing; list / show / original file / delete (and 409 while an active run uses the mission)."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from tests.server.conftest import LiveServer, short_mission_yaml
from tests.server.procs import REPO

EXAMPLES = REPO / "missions" / "examples"
#: file → (format, checkpoints); counted from the files, so a reader that drops a point fails here
EXPECTED = {
    "campus_loop.yaml": ("yaml", 4),
    "campus_loop.gpx": ("gpx", 4),
    "campus_loop.csv": ("csv", 4),
    "campus_loop.plan": ("qgc-plan", 4),
    "campus_loop_checkpoints.json": ("sdk-json", 4),
    "city_junctions.yaml": ("yaml", None),
    "park_dead_end.yaml": ("yaml", None),
}


def _yaml_count(path: Path) -> int:
    import yaml

    return len(yaml.safe_load(path.read_text())["checkpoints"])


def _ids(server: LiveServer) -> list[int]:
    r = server.get("/api/missions")
    assert r.status_code == 200, r.text
    return [m["id"] for m in r.json()]


def _db_missions(server: LiveServer) -> int:
    """Rows in the mission table of the real SQLite file (deleted ones included)."""
    with sqlite3.connect(server.db_file) as con:
        return con.execute("select count(*) from mission").fetchone()[0]


def test_every_bundled_example_uploads_with_its_checkpoints(server: LiveServer):
    assert server.db_file.is_file() and server.db_file.parent == server.settings.data_dir
    bundled = sorted(p.name for p in EXAMPLES.iterdir() if p.suffix in (".yaml", ".gpx", ".csv", ".plan", ".json"))
    assert bundled == sorted(EXPECTED), "a new example file: add it to EXPECTED"
    for name, (fmt, count) in EXPECTED.items():
        path = EXAMPLES / name
        count = count if count is not None else _yaml_count(path)
        r = server.upload(name, path.read_bytes())
        assert r.status_code == 201, (name, r.text)
        m = r.json()
        assert m["format"] == fmt and m["filename"] == name, m
        assert len(m["checkpoints"]) == count and len(m["checkpoints_enu"]) == count, (name, m)
        assert [c["sequence"] for c in m["checkpoints"]] == list(range(1, count + 1))
        assert all(-90 <= c["lat"] <= 90 and -180 <= c["lon"] <= 180 for c in m["checkpoints"])
        assert m["runs"] == 0 and m["created_at"].endswith(("Z", "+00:00"))
        assert server.get(f"/api/missions/{m['id']}").json() == m
    # the same campus loop in every format: the same points, whatever the file
    campus = [m for m in server.get("/api/missions").json() if m["filename"].startswith("campus_loop")]
    assert len(campus) == 5
    first = [(round(c["lat"], 7), round(c["lon"], 7)) for c in campus[0]["checkpoints"]]
    for m in campus[1:]:
        assert [(round(c["lat"], 7), round(c["lon"], 7)) for c in m["checkpoints"]] == first, m["filename"]
    # a simulator mission's map frame starts at the scenario's origin: the start corner is east/north < 0
    yaml_row = next(m for m in campus if m["format"] == "yaml")
    assert yaml_row["scenario"] == "01_campus_loop"
    assert yaml_row["checkpoints_enu"][0][0] > 30 and yaml_row["checkpoints_enu"][3][0] < -30


def test_list_is_newest_first_and_show_404s(server: LiveServer):
    a = server.upload("a.yaml", short_mission_yaml("A")).json()
    b = server.upload("b.yaml", short_mission_yaml("B")).json()
    ids = _ids(server)
    assert ids.index(b["id"]) < ids.index(a["id"])
    r = server.get("/api/missions/999999")
    assert r.status_code == 404 and "999999" in r.json()["detail"]
    assert server.get("/api/missions/not-a-number").status_code == 422


def test_file_is_byte_identical(server: LiveServer):
    raw = (EXAMPLES / "campus_loop.plan").read_bytes()
    # odd bytes the readers accept: a BOM, CRLF line ends, trailing spaces
    csv = b"\xef\xbb\xbflat,lon,name\r\n51.49845403,-0.17424602,A  \r\n51.49914597,-0.17424601,B\r\n"
    for name, data in (("x.plan", raw), ("crlf.csv", csv)):
        m = server.upload(name, data).json()
        r = server.get(f"/api/missions/{m['id']}/file")
        assert r.status_code == 200 and r.content == data
        assert name in r.headers["content-disposition"]
    assert server.get("/api/missions/999999/file").status_code == 404


def test_uploaded_name_is_made_safe(server: LiveServer):
    m = server.upload("../../etc/evil name?.csv", "51.5,-0.17\n").json()
    assert m["filename"] == "evil name_.csv", m
    assert not (server.settings.data_dir.parent / "etc").exists()


LAT_BAD = "lat,lon,name\n51.5,-0.17,ok\n51.6,-0.17,ok\n95.0,-0.17,bad\n"

BAD_UPLOADS = [
    # (file name, content, status, words the message must hold)
    ("empty.yaml", b"", 422, ["empty.yaml", "empty"]),
    ("blank.csv", b"  \n\n", 422, ["blank.csv", "empty"]),
    ("mission.exe", b"51.5,-0.17\n", 422, ["mission.exe", ".exe"]),
    ("mission", b"51.5,-0.17\n", 422, ["mission", "unknown mission file type"]),
    ("bad_lat.csv", LAT_BAD.encode(), 422, ["bad_lat.csv:4", "latitude 95", "[-90, 90]"]),
    (
        "bad_lat.yaml",
        b"name: x\ncheckpoints:\n  - {lat: 51.5, lon: -0.17}\n  - {lat: -91, lon: -0.17}\n",
        422,
        ["bad_lat.yaml:4", "latitude -91"],
    ),
    (
        "etc.yaml",
        b"name: x\nrules: /etc/passwd\ncheckpoints:\n  - {lat: 51.5, lon: -0.17}\n",
        422,
        ["etc.yaml", "rules", "/etc/passwd", "bundled"],
    ),
    (
        "up.yaml",
        b"name: x\nscenario: ../x\ncheckpoints:\n  - {lat: 51.5, lon: -0.17}\n",
        422,
        ["up.yaml", "scenario", "../x"],
    ),
    (
        "nosuch.yaml",
        b"name: x\nscenario: no_such_world\ncheckpoints:\n  - {lat: 51.5, lon: -0.17}\n",
        422,
        ["scenario", "no_such_world", "01_campus_loop"],
    ),
    ("junk.gpx", bytes(range(256)) * 8, 422, ["junk.gpx", "UTF-8"]),
    ("nul.yaml", b"name: x\x00\x01\x02\n", 422, ["nul.yaml", "binary"]),
    ("bad.yaml", b"checkpoints: [\n", 422, ["bad.yaml", "YAML"]),
    ("list.json", b"[1, 2]", 422, ["list.json"]),
    ("none.json", b'{"checkpoints_list": []}', 422, ["none.json", "no checkpoints"]),
    ("nan.csv", b"nan,nan\n", 422, ["nan.csv:1", "finite"]),
    ("plan.plan", b'{"fileType": "nope"}', 422, ["plan.plan", "Plan"]),
]


@pytest.mark.parametrize(("name", "content", "status", "words"), BAD_UPLOADS, ids=[b[0] for b in BAD_UPLOADS])
def test_bad_upload_names_the_problem_and_stores_nothing(server: LiveServer, name, content, status, words):
    before, rows = _ids(server), _db_missions(server)
    r = server.upload(name, content)
    assert r.status_code == status, r.text
    detail = r.json()["detail"]
    assert isinstance(detail, str)
    for w in words:
        assert w in detail, (w, detail)
    assert _ids(server) == before and _db_missions(server) == rows


def test_over_the_size_limit_is_413_and_stores_nothing(server: LiveServer):
    limit = server.settings.max_upload_bytes
    before, rows = _ids(server), _db_missions(server)
    body = short_mission_yaml().encode()
    big = body + b"#" * (limit + 1 - len(body))  # valid YAML, one byte too many
    r = server.upload("big.yaml", big)
    assert r.status_code == 413, r.text
    assert "too large" in r.json()["detail"] and str(limit) in r.json()["detail"]
    huge = server.upload("huge.yaml", body + b"#" * (4 * limit))
    assert huge.status_code == 413
    assert _ids(server) == before and _db_missions(server) == rows
    exact = body + b"#" * (limit - len(body))  # exactly at the limit is fine
    ok = server.upload("exact.yaml", exact)
    assert ok.status_code == 201, ok.text
    assert server.get(f"/api/missions/{ok.json()['id']}/file").content == exact


def test_malformed_multipart_is_4xx_and_stores_nothing(server: LiveServer):
    before = _ids(server)
    no_file = server.post("/api/missions", files={"other": ("a.csv", b"51.5,-0.17\n")})
    assert no_file.status_code == 422 and "file" in no_file.json()["detail"], no_file.text
    as_text = server.post("/api/missions", data={"file": "51.5,-0.17"})
    assert as_text.status_code == 422 and "file" in as_text.json()["detail"], as_text.text
    as_json = server.post("/api/missions", json={"file": "x"})
    assert as_json.status_code == 422, as_json.text
    no_body = server.post("/api/missions")
    assert no_body.status_code == 422, no_body.text
    broken = server.post(
        "/api/missions",
        content=b"--xx\r\nContent-Disposition: form-data; name=file; filename=a.csv\r\n\r\n51.5,-0.17",
        headers={"Content-Type": "multipart/form-data; boundary=xx"},
    )
    assert 400 <= broken.status_code < 500, broken.text
    assert _ids(server) == before


def test_delete_hides_the_mission_and_then_404s(server: LiveServer):
    m = server.upload("gone.yaml", short_mission_yaml("gone")).json()
    assert server.delete(f"/api/missions/{m['id']}", auth=False).status_code == 401
    r = server.delete(f"/api/missions/{m['id']}")
    assert r.status_code == 204 and r.content == b""
    assert m["id"] not in _ids(server)
    for path in (f"/api/missions/{m['id']}", f"/api/missions/{m['id']}/file"):
        assert server.get(path).status_code == 404
    assert server.delete(f"/api/missions/{m['id']}").status_code == 404
    # a deleted mission cannot be run
    r = server.post("/api/runs", json={"mission_id": m["id"], "rover": "sim"})
    assert r.status_code == 404 and "not found" in r.json()["detail"]


@pytest.mark.slow
def test_delete_is_409_while_an_active_run_uses_it(server: LiveServer):
    m = server.upload("busy.yaml", short_mission_yaml("busy")).json()
    run = server.post("/api/runs", json={"mission_id": m["id"]})
    assert run.status_code == 201, run.text
    rid = run.json()["id"]
    try:
        r = server.delete(f"/api/missions/{m['id']}")
        assert r.status_code == 409 and str(rid) in r.json()["detail"], r.text
        assert m["id"] in _ids(server)
        assert server.get(f"/api/missions/{m['id']}").json()["runs"] == 1
    finally:
        stopped = server.post(f"/api/runs/{rid}/stop")
    assert stopped.status_code == 200 and stopped.json()["active"] is False, stopped.text
    assert server.delete(f"/api/missions/{m['id']}").status_code == 204
    # the finished run keeps its record of the (now hidden) mission
    assert server.run(rid)["mission_name"] == "busy"
