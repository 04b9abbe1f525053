"""``genie bench server``: registered through the ``genie.benchmarks`` entry points (``genie`` never imports
``backend``), not part of ``all``, and a small run yields matched frame latencies and error-free API figures."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.server.procs import REPO


def test_entry_point_and_choices_without_importing_backend():
    code = (
        "import argparse, sys\n"
        "import genie.commands.bench as b\n"
        "p = argparse.ArgumentParser(); b.add_arguments(p)\n"
        "assert 'backend' not in sys.modules, 'genie imported backend'\n"
        "print(b.plugin_benchmarks()); print(p._actions[1].choices)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    plugins, choices = out.stdout.strip().splitlines()
    assert "'server': 'backend.bench'" in plugins, "pip install -e . registers the genie.benchmarks entry point"
    assert "server" in choices and "all" in choices
    import genie.commands.bench as bench

    assert "server" not in bench.BUILTIN  # `all` runs the built-ins only


@pytest.mark.slow
def test_small_server_bench(tmp_path):
    from backend import bench

    r = bench.run(tmp_path, clients=2, requests=6, history=5, quiet_s=3.0, estops=4, rate_window_s=4.0)
    json.dumps(r)  # what genie bench writes
    for phase in ("api_idle", "api_during_run"):
        assert r[phase]["errors"] == 0
        for key in ("GET /api/runs", "GET /api/missions/{id}"):
            s = r[phase][key]
            assert s["n"] == 6 and 0 < s["p50_ms"] <= s["p99_ms"] <= s["max_ms"]
    assert r["api_single_client"]["GET /api/runs"]["n"] == 3  # one client, 6 requests, alternating
    cam = r["frames"]["camera"]
    assert cam["received"] > 0 and cam["published"] >= cam["received"]
    assert 0 < cam["all"]["p50_ms"] < 5000
    assert (tmp_path / "bench_server.png").is_file()
    e = r["estop"]  # every e-stop reached the rover as a stop, under uploads and polling, and the run drove
    assert e["estops"] == 4 and e["estop_http_errors"] == 0 and e["estop_to_stop"]["n"] == 4
    assert e["estops_not_held"] == 0
    assert e["command_rate_idle_per_s"] > 0 and e["command_rate_under_load_per_s"] > 0
    assert e["uploads"]["n"] >= 1 and all(400 <= c < 500 or c == 201 for c in e["uploads"]["statuses"])
