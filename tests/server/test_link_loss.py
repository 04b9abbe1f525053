"""Rover link lost mid-run: the run pauses with a clear state (``paused`` / ``link_lost``, on the API and the
live stream), the rover gets a stop as soon as the link returns, and the run can resume.

A standalone ``genie sim`` with its watchdog off is the rover (so during the outage the rover keeps its last
command, as a rover whose SDK watchdog is slow or absent would, and only the server's stop can halt it), and
the app runs in this process so that the navigator's link limits can be shortened: a 10 s ``link_down`` fault
is then well past them.
"""

from __future__ import annotations

import functools
import json
import threading
import time

import httpx
import pytest
from websockets.sync.client import connect

import backend.api.routes.runs as runs_route
from genie.evaluation.options import RunOptions
from tests.server.conftest import serve, settings_for
from tests.server.procs import REPO, free_port, scenario_without_watchdog, start_sim, wait_for

pytestmark = pytest.mark.slow

OUTAGE_S = 10.0
#: shortened navigator limits (defaults 8 s and 20 s), so the outage pauses the run within a few seconds
NAV = {"link_timeout_s": 3.0, "stale_frame_abort_s": 4.0}
STOP_RETRY_S = 0.5


class LiveWatcher(threading.Thread):
    """Collects the JSON messages of a run's live WebSocket."""

    def __init__(self, url: str) -> None:
        super().__init__(daemon=True)
        self.url, self.messages, self.closed = url, [], threading.Event()

    def run(self) -> None:
        with connect(self.url, open_timeout=10, max_size=None) as ws:
            while not self.closed.is_set():
                try:
                    m = ws.recv(timeout=0.5)
                except TimeoutError:
                    continue
                except Exception:
                    return
                if isinstance(m, str):
                    self.messages.append(json.loads(m))

    def states(self) -> list[dict]:
        return [m for m in list(self.messages) if m.get("type") == "run_state"]


def test_link_lost_pauses_stops_on_return_and_resumes(tmp_path, monkeypatch):
    sim = start_sim(free_port(), scenario_without_watchdog(tmp_path), tmp_path / "sim.log")
    monkeypatch.setattr(runs_route, "RunOptions", functools.partial(RunOptions, navigator=NAV))
    settings = settings_for(tmp_path / "data", rover_url=sim.url, rover_stop_retry_s=STOP_RETRY_S)

    def state() -> dict:  # a fresh connection each time: an idle keep-alive one may be closed under us
        return httpx.get(f"{sim.url}/sim/state", timeout=10).json()

    try:
        with serve(settings, start_simulator=False) as live:
            raw = (REPO / "missions" / "examples" / "campus_loop.yaml").read_bytes()
            mission = live.post("/api/missions", files={"file": ("campus_loop.yaml", raw)}).json()
            r = live.post("/api/runs", json={"mission_id": mission["id"], "rover": "real"})
            assert r.status_code == 201, r.text
            run_id = r.json()["id"]
            watcher = LiveWatcher(f"{live.ws_url}/api/runs/{run_id}/live")
            watcher.start()
            live.wait_run(run_id, lambda x: x["status"] == "running", 60, "running")
            wait_for(lambda: state()["command"]["linear"] > 0.1, 60, "the rover to drive")

            down = {"kind": "link_down", "duration_s": OUTAGE_S}
            fault = httpx.post(f"{sim.url}/sim/faults", json=down, timeout=10).json()
            t_fault = time.monotonic()
            assert fault["kind"] == "link_down"

            paused = live.wait_run(run_id, lambda x: x["status"] == "paused", OUTAGE_S, "the link_lost pause")
            assert paused["reason"] == "link_lost" and paused["active"] is True
            assert time.monotonic() - t_fault < OUTAGE_S - 1.0, "the pause came too late to test the outage"
            st = state()
            assert "link_down" in st["faults"]
            # the operator's alert: lost link, answered by the e-stop
            alerts = live.get("/api/alerts").json()["alerts"]
            assert [(a["kind"], a["run_id"], a["action"]) for a in alerts] == [("link_lost", run_id, "estop")], alerts
            # the rover kept its last command: the stops the server sends do not get through yet
            assert st["command"]["linear"] > 0.05, st["command"]
            r = live.post(f"/api/runs/{run_id}/resume")
            assert r.status_code == 409 and "link" in r.json()["detail"], r.text
            assert live.get(f"/api/runs/{run_id}/events", params={"kind": "link_lost"}).json()

            # the link returns: the first command the rover takes is the server's stop, within a retry period
            samples = []
            deadline = time.monotonic() + OUTAGE_S + 10
            while time.monotonic() < deadline:
                st = state()
                samples.append((st["sim_time_s"], "link_down" in st["faults"], st["command"]["linear"]))
                if not samples[-1][1] and st["command"]["linear"] == 0.0 and st["command"]["angular"] == 0.0:
                    break
                time.sleep(0.05)
            back_t = next((t for t, down, _ in samples if not down), None)
            assert back_t is not None, "the link never came back"
            stop_t = samples[-1][0]
            assert samples[-1][2] == 0.0, samples[-5:]
            assert stop_t - back_t < STOP_RETRY_S + 1.0, f"stop {stop_t - back_t:.2f} s after the link returned"
            assert fault["end_s"] - 0.1 <= back_t

            restored = live.wait_event(run_id, "link_restored", 10)
            assert restored["data"]["stop_sent"] is True
            run = live.run(run_id)
            assert (run["status"], run["reason"]) == ("paused", "link_lost")
            assert live.get("/api/alerts").json()["alerts"] == []  # the rover answers: the alert is over
            time.sleep(1.0)  # paused: the rover stays stopped, nothing drives it
            assert state()["command"]["linear"] == 0.0

            r = live.post(f"/api/runs/{run_id}/resume")
            assert r.status_code == 200, r.text
            live.wait_run(run_id, lambda x: x["status"] == "running", 20, "running after resume")
            wait_for(lambda: state()["command"]["linear"] > 0.1, 60, "the rover to drive after the resume")

            r = live.post(f"/api/runs/{run_id}/stop")
            assert r.status_code == 200 and r.json()["status"] == "stopped", r.text
            wait_for(lambda: state()["command"]["linear"] == 0.0, 5, "the final stop")

            events = live.get(f"/api/runs/{run_id}/events").json()
            kinds = [e["kind"] for e in events]
            i_lost, i_back, i_resumed = kinds.index("link_lost"), kinds.index("link_restored"), kinds.index("resumed")
            assert i_lost < i_back < i_resumed < kinds.index("run_finished"), kinds

            states = wait_for(lambda: watcher.states(), 5, "live run_state messages")
            watcher.closed.set()
            seen = [(s["status"], s["reason"], bool(s.get("link_back"))) for s in states]
            assert ("paused", "link_lost", False) in seen, seen
            assert ("paused", "link_lost", True) in seen, seen
            assert seen.index(("paused", "link_lost", False)) < seen.index(("paused", "link_lost", True))
            assert ("running", "", False) in seen[seen.index(("paused", "link_lost", True)) :], seen
    finally:
        sim.stop()


def test_default_limits_pause_a_run_on_a_12_s_outage(tmp_path):
    """Default navigator limits: an SDK that still answers with cached telemetry and 503 frames is a lost link."""
    sim = start_sim(free_port(), "campus_loop", tmp_path / "sim.log")
    try:
        with serve(settings_for(tmp_path / "data", rover_url=sim.url), start_simulator=False) as live:
            raw = (REPO / "missions" / "examples" / "campus_loop.yaml").read_bytes()
            mission = live.post("/api/missions", files={"file": ("campus_loop.yaml", raw)}).json()
            run_id = live.post("/api/runs", json={"mission_id": mission["id"], "rover": "real"}).json()["id"]
            live.wait_run(run_id, lambda x: x["status"] == "running", 60, "running")
            httpx.post(f"{sim.url}/sim/faults", json={"kind": "link_down", "duration_s": 12.0}, timeout=10)
            t0 = time.monotonic()
            seen = set()
            while time.monotonic() - t0 < 11.5:  # the link is still down
                run = live.run(run_id)
                seen.add((run["status"], run["reason"]))
                if run["status"] == "paused":
                    break
                time.sleep(0.25)
            live.post(f"/api/runs/{run_id}/stop")
            assert ("paused", "link_lost") in seen, seen
    finally:
        sim.stop()
