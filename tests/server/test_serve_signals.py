"""``genie serve`` told to go (SIGTERM from a supervisor, SIGHUP when its terminal closes) in the middle of
a run: the rover's last command is a stop, the run is recorded ``interrupted``, the process exits on its own.

Real processes: a standalone ``genie sim`` with its watchdog off (so only mission control can stop it) and
``genie serve`` driving it as rover ``real``.
"""

from __future__ import annotations

import signal
import sqlite3
import time

import httpx
import pytest

from tests.server.procs import (
    REPO,
    free_port,
    scenario_without_watchdog,
    sdk_server_env,
    start_server,
    start_sim,
    wait_for,
)

pytestmark = pytest.mark.slow

TOKEN = "serve-signal-token"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_signal_to_the_server_mid_run_ends_in_a_stop(tmp_path, sig):
    sim = start_sim(free_port(), scenario_without_watchdog(tmp_path), tmp_path / "sim.log")
    data_dir = tmp_path / "data"
    env = sdk_server_env(sim.url, data_dir, TOKEN)
    srv = start_server(free_port(), tmp_path / "serve.log", env)
    try:
        api = httpx.Client(base_url=srv.url, timeout=30)
        raw = (REPO / "missions" / "examples" / "campus_loop.yaml").read_bytes()
        mission = api.post("/api/missions", headers=AUTH, files={"file": ("campus_loop.yaml", raw)}).json()
        r = api.post("/api/runs", headers=AUTH, json={"mission_id": mission["id"], "rover": "real"})
        assert r.status_code == 201, r.text
        run_id = r.json()["id"]

        def state() -> dict:
            return httpx.get(f"{sim.url}/sim/state", timeout=10).json()

        wait_for(lambda: state()["command"]["linear"] > 0.1, 90, "the rover to drive")
        t_sig = time.time()
        srv.popen.send_signal(sig)
        srv.popen.wait(timeout=30)  # exits on its own, well before a supervisor's kill
        st = state()
        assert st["command"] == {"linear": 0.0, "angular": 0.0, "lamp": st["command"]["lamp"]}, st["command"]
        cmds = httpx.get(f"{sim.url}/sim/commands", params={"since": t_sig}, timeout=10).json()["commands"]
        assert cmds and cmds[-1][1:] == [0.0, 0.0], cmds[-5:]
        time.sleep(1.0)  # nothing is left driving it
        assert httpx.get(f"{sim.url}/sim/commands", params={"since": t_sig}, timeout=10).json()["commands"] == cmds

        con = sqlite3.connect(data_dir / "genie.db")
        try:
            status = con.execute("SELECT status, reason FROM run WHERE id = ?", (run_id,)).fetchone()
        finally:
            con.close()
        assert status[0] == "interrupted" and "shut down" in status[1], status
        # what the server and the run wrote is the operator's alone
        written = [data_dir / "genie.db", *data_dir.glob("runs/*/run.rrd")]
        assert len(written) >= 2, written
        for p in written:
            assert p.stat().st_mode & 0o077 == 0, f"{p} is {oct(p.stat().st_mode)}"
    finally:
        if srv.alive():
            srv.kill9()
        sim.stop()
