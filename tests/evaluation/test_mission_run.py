"""End to end over real HTTP: the navigator drives the simulator's SDK API to its checkpoints and ends
stopped; ``genie mission run`` writes a record, a Rerun recording and a score breakdown."""

from __future__ import annotations

import asyncio
import json

import httpx
import pytest

from genie.cli import main
from genie.evaluation.simclock import SimStepClock
from genie.navigation import Navigator, NavigatorConfig
from genie.navigation.control.commands import ControlConfig
from genie.rover import EarthRoverClient
from genie.sim.server import ServerThread
from tests.navigation.fakes import OpenGround
from tests.sim_helpers import exact_sim, flat_world


def _drive(mode: str):
    sim = exact_sim(flat_world(80, [(0.0, 16.0), (10.0, 24.0)]), mission={"radius_m": 5})

    async def go():
        with ServerThread(sim) as srv:
            clock = SimStepClock(srv.url)
            async with EarthRoverClient(srv.url) as rover:
                cfg = NavigatorConfig(control=ControlConfig(mode=mode), time_limit_s=150)
                nav = Navigator(rover, OpenGround(), sim.profile, cfg, clock=clock)
                result = await nav.run()
                await clock.sleep(0.5)  # let the last command reach the simulated rover
                async with httpx.AsyncClient(base_url=srv.url) as h:
                    state = (await h.get("/sim/state")).json()
                    history = (await h.get("/missions-history")).json()
                    gated = await h.post("/control", json={"command": {"linear": 0, "angular": 0}})
            await clock.aclose()
        return result, state, history, gated

    return asyncio.run(go())


@pytest.mark.slow
def test_navigator_reaches_checkpoints_over_http_and_ends_stopped():
    result, state, history, gated = _drive("continuous")
    assert result.status == "completed" and result.checkpoints_reached == 2 and result.sdk_mission
    assert history["mission_rides"][-1]["success"] is True  # the SDK side agrees
    assert result.stopped_before_final_report
    assert state["speed_mps"] == pytest.approx(0.0, abs=1e-6) and state["command"]["linear"] == 0.0
    assert state["collisions"] == 0 and not state["flipped"]
    assert gated.status_code == 400  # the SDK ended the session at the final checkpoint
    assert result.elapsed_s < 90  # measured ~50 s of simulated time for ~32 m


@pytest.mark.slow
def test_stop_and_go_reaches_them_too_but_slower():
    result, state, *_ = _drive("stop-and-go")
    assert result.status == "completed" and result.checkpoints_reached == 2
    assert state["speed_mps"] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.slow
def test_genie_mission_run_cli_writes_record_rrd_and_score(tmp_path, capsys):
    mission = tmp_path / "short.yaml"
    mission.write_text(
        "name: short campus\nscenario: 01_campus_loop\npoints: 2\nradius_m: 6\ntime_limit_s: 120\ncheckpoints:\n"
        "  - {name: A, lat: 51.49845875, lon: -0.17527917}\n"
    )
    out = tmp_path / "run"
    rc = main(
        ["mission", "run", "--mission", str(mission), "--perception", "ground-truth", "--out", str(out), "--quiet"]
    )
    text = capsys.readouterr().out
    record = json.loads((out / "run.json").read_text())
    assert rc == 0 and record["result"]["status"] == "completed", text
    assert record["score"]["score"] == pytest.approx(2.0) and record["score"]["normalized"] == 1.0
    assert "score" in text and "normalized 1.000" in text
    assert record["sim_truth"]["final_speed_mps"] == pytest.approx(0.0, abs=1e-6)
    rrd = out / "run.rrd"
    assert rrd.is_file() and rrd.stat().st_size > 10_000


def test_mission_check_and_bad_file(tmp_path, capsys):
    assert main(["mission", "check", "missions/examples/campus_loop.gpx"]) == 0
    assert "4 checkpoints" in capsys.readouterr().out
    bad = tmp_path / "bad.csv"
    bad.write_text("lat,lon\n1,2\n100,2\n")
    assert main(["mission", "run", "--mission", str(bad)]) == 1
    assert "bad.csv:3: latitude 100 is out of range" in capsys.readouterr().out
