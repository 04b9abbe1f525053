"""``genie bench lockstep`` end to end at a tiny duration: it drives a real lock-step mission, writes its JSON
and plot, and its stage timers account for the loop's CPU time without changing the run."""

from __future__ import annotations

import json

import pytest

from genie.cli import main

pytestmark = pytest.mark.slow


def test_bench_lockstep_writes_json_and_png(tmp_path, capsys):
    argv = ["bench", "lockstep", "--seconds", "2", "--repeats", "1", "--loopback", "--out", str(tmp_path)]
    assert main(argv) == 0
    r = json.loads((tmp_path / "bench_lockstep.json").read_text())
    assert set(r["transports"]) == {"auto", "loopback"}
    case = r["transports"]["auto"]["01_campus_loop"]
    run = case["runs"][0]
    assert run["sim_s"] == pytest.approx(2.0, abs=0.2)
    assert run["loop_x_cpu"] > 0 and run["x_cpu"] > 0 and run["setup_cpu_s"] > 0
    stages = case["stage_cpu_s_median"]
    assert {"render front camera", "perception (classical)", "planner", "JPEG encode", "JPEG decode"} <= set(stages)
    # the exclusive stage times and the remainder add up to the loop's CPU time
    assert sum(stages.values()) == pytest.approx(run["loop_cpu_s"], rel=0.02)
    assert sum(case["stage_share"].values()) == pytest.approx(1.0)
    assert run["stage_calls"]["render front camera"] == run["frames"]  # one render per frame the navigator got
    # the transport changes the cost, never the run
    loop = r["transports"]["loopback"]["01_campus_loop"]["runs"][0]
    assert (loop["frames"], loop["plans"]) == (run["frames"], run["plans"])
    assert (tmp_path / "bench_lockstep.png").stat().st_size > 1000
    assert "x CPU (loop)" in capsys.readouterr().out
