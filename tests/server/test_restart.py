"""Server killed mid-run and restarted: every mission, run, event, intervention and score is still there, the
interrupted run is marked ``interrupted`` and the rover was sent a stop; nothing half-written.

Real processes: a standalone ``genie sim`` (it outlives the server, as a real rover does), and ``genie serve``
driving it as rover ``real``, killed with SIGKILL in the middle of a run and started again on the same data
folder. The simulator's watchdog is switched off, so after the kill only mission control can stop the rover:
the run's worker process does (the server's end of its pipe closed), and the restarted server sends one more.
"""

from __future__ import annotations

import sqlite3
import time
from pathlib import Path

import httpx
import pytest

from tests.server.procs import (
    REPO,
    Proc,
    free_port,
    scenario_without_watchdog,
    sdk_server_env,
    start_server,
    start_sim,
    wait_for,
)

pytestmark = pytest.mark.slow

TOKEN = "restart-test-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def _state(sim: Proc) -> dict:
    return httpx.get(f"{sim.url}/sim/state", timeout=10).json()


def _check_db(path: Path) -> tuple[list, list]:
    con = sqlite3.connect(path)
    try:
        return con.execute("PRAGMA integrity_check").fetchall(), con.execute("PRAGMA foreign_key_check").fetchall()
    finally:
        con.close()


def test_kill9_mid_run_then_restart_keeps_everything(tmp_path, record_property):
    data_dir = tmp_path / "data"
    sim = start_sim(free_port(), scenario_without_watchdog(tmp_path), tmp_path / "sim.log")
    port = free_port()
    env = sdk_server_env(sim.url, data_dir, TOKEN)
    srv = start_server(port, tmp_path / "serve1.log", env)
    srv2: Proc | None = None
    try:
        api = httpx.Client(base_url=srv.url, timeout=30)
        raw = (REPO / "missions" / "examples" / "campus_loop.yaml").read_bytes()
        r = api.post("/api/missions", headers=AUTH, files={"file": ("campus_loop.yaml", raw)})
        assert r.status_code == 201, r.text
        mission = r.json()
        r = api.post("/api/runs", headers=AUTH, json={"mission_id": mission["id"], "rover": "real"})
        assert r.status_code == 201, r.text
        run_id = r.json()["id"]
        wait_for(lambda: api.get(f"/api/runs/{run_id}").json()["status"] == "running", 60, "the run to start")
        wait_for(lambda: _state(sim)["speed_mps"] > 0.2, 60, "the rover to drive")

        r = api.post(f"/api/runs/{run_id}/interventions", headers=AUTH, json={"reason": "pedestrian", "who": "op"})
        assert r.status_code == 201, r.text
        iv = r.json()
        wait_for(lambda: abs(_state(sim)["command"]["linear"]) < 1e-9, 20, "the hold during the intervention")
        r = api.post(f"/api/runs/{run_id}/interventions/end", headers=AUTH, json={"note": "clear again"})
        assert r.status_code == 200, r.text
        wait_for(lambda: api.get(f"/api/runs/{run_id}").json()["status"] == "running", 20, "running again")
        wait_for(lambda: _state(sim)["command"]["linear"] > 0.1, 60, "the rover to drive again")

        # what the API says just before the crash (the writer thread has had time to store these)
        time.sleep(1.0)
        before_run = api.get(f"/api/runs/{run_id}").json()
        before_events = api.get(f"/api/runs/{run_id}/events").json()
        before_ivs = api.get(f"/api/runs/{run_id}/interventions").json()
        before_mission = api.get(f"/api/missions/{mission['id']}").json()
        assert before_run["interventions"] == 1
        assert {"run_start", "intervention_start", "intervention_end"} <= {e["kind"] for e in before_events}
        api.close()

        wait_for(lambda: _state(sim)["command"]["linear"] > 0.1, 30, "a drive command just before the kill")
        srv.kill9()
        # the run's worker process outlives the server for a moment: its end of the pipe closes, it cancels
        # the navigator and the rover gets a stop from it, watchdog or not
        st = wait_for(
            lambda: (s := _state(sim))["command"]["linear"] == 0.0 and s["speed_mps"] < 0.02 and s,
            10,
            "the orphaned run worker to stop the rover",
        )
        record_property("command_after_kill", st["command"])
        assert st["command"]["angular"] == 0.0
        time.sleep(1.5)  # the worker has exited: nothing sends commands any more
        received = _state(sim)["counters"]["commands_received"]
        time.sleep(1.0)
        st = _state(sim)
        assert st["counters"]["commands_received"] == received, "something still drives the rover after the kill"
        assert st["command"]["linear"] == 0.0

        integrity, fk = _check_db(data_dir / "genie.db")  # the crashed files, before the restart recovers them
        assert integrity == [("ok",)]
        assert fk == []

        srv2 = start_server(port, tmp_path / "serve2.log", env)
        api = httpx.Client(base_url=srv2.url, timeout=30)

        # the rover got a stop from the restarted server (mark_interrupted), and it is at rest
        st = wait_for(
            lambda: (s := _state(sim))["speed_mps"] < 0.02 and s, 10, "the rover to come to rest after the restart"
        )
        assert st["counters"]["commands_received"] > received, "no command reached the rover after the restart"
        assert st["command"]["linear"] == 0.0 and st["command"]["angular"] == 0.0

        run = api.get(f"/api/runs/{run_id}").json()
        assert run["status"] == "interrupted", run
        assert run["active"] is False and run["ended_at"] is not None
        assert run["interventions"] == 1 and run["intervention_active"] is False
        assert run["started_at"] == before_run["started_at"]
        assert run["score"] is not None and run["score"]["interventions"] == 1
        score = api.get(f"/api/runs/{run_id}/score").json()
        assert score["interventions"] == 1 and score["penalty"] > 0

        events = api.get(f"/api/runs/{run_id}/events").json()
        after_by_id = {e["id"]: e for e in events}
        for e in before_events:  # every event the API showed before the crash, unchanged
            assert after_by_id.get(e["id"]) == e
        interrupted = [e for e in events if e["kind"] == "interrupted"]
        assert len(interrupted) == 1, [e["kind"] for e in events]
        assert interrupted[0]["data"]["stop_sent"] is True
        assert interrupted[0]["data"]["recording"] == "partial"  # the recording the run left is linked
        assert run["has_recording"] is True
        assert api.get(f"/api/runs/{run_id}/recording").status_code == 200
        assert interrupted[0]["id"] == max(after_by_id)

        ivs = api.get(f"/api/runs/{run_id}/interventions").json()
        assert [i["id"] for i in ivs] == [i["id"] for i in before_ivs] == [iv["id"]]
        assert ivs[0]["ended_at"] is not None and ivs[0]["note"] == "clear again" and ivs[0]["reason"] == "pedestrian"

        m = api.get(f"/api/missions/{mission['id']}").json()
        assert {k: v for k, v in m.items() if k != "runs"} == {k: v for k, v in before_mission.items() if k != "runs"}
        assert m["runs"] == 1
        assert api.get(f"/api/missions/{mission['id']}/file").content == raw

        integrity, fk = _check_db(data_dir / "genie.db")
        assert integrity == [("ok",)]
        assert fk == []

        # the rover is free again: a new run starts on it and drives
        r = api.post("/api/runs", headers=AUTH, json={"mission_id": mission["id"], "rover": "real"})
        assert r.status_code == 201, r.text
        run2 = r.json()["id"]
        wait_for(lambda: api.get(f"/api/runs/{run2}").json()["status"] == "running", 60, "the new run to start")
        wait_for(lambda: _state(sim)["command"]["linear"] > 0.1, 60, "the new run to drive")
        r = api.post(f"/api/runs/{run2}/stop", headers=AUTH)
        assert r.status_code == 200 and r.json()["status"] == "stopped", r.text
        wait_for(lambda: _state(sim)["command"]["linear"] == 0.0, 5, "the new run's final stop")
        api.close()
    finally:
        for p in (srv2, srv, sim):
            if p is not None:
                p.stop()
