"""Lock-step evaluation reaches the simulator's SDK app in process; served on a loopback port instead, the
same mission gives the same run, field for field (only the wall time differs)."""

from __future__ import annotations

import pytest

from genie.evaluation.runner import RunOptions, run_mission
from genie.evaluation.suite import mission_from_scenario

pytestmark = pytest.mark.slow


def _run(transport: str) -> dict:
    opts = RunOptions(
        perception="classical", strategy="fusion", control="stop-and-go", time_limit_s=6.0, camera_scale=0.5,
        sim_transport=transport,
    )  # fmt: skip
    return run_mission(mission_from_scenario("02_park_dead_end"), opts)


def test_in_process_and_loopback_runs_are_identical():
    a, b = _run("auto"), _run("loopback")
    assert a["result"]["frames"] > 20
    for r in (a, b):
        r["result"].pop("mean_cycle_ms")  # the perception cycle's wall time
    for k in ("result", "score", "sim_truth"):
        assert a[k] == b[k], k


def test_unknown_transport_is_refused():
    with pytest.raises(ValueError, match="sim_transport"):
        _run("pigeon")
