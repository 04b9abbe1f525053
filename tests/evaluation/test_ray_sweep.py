"""The mission suite on Ray (``genie eval missions --ray``): one task per run, streamed to runs.jsonl, resumed."""

from __future__ import annotations

import json
import os
import shutil
import socket
import time

import pytest
import ray

from genie.cli import main
from genie.evaluation.cores import pin_threads
from genie.evaluation.ray_runner import RayUnavailable, normalize_address, ray_cluster
from genie.evaluation.results_log import RESULTS_FILE
from genie.evaluation.suite import evaluate_missions
from missions import parse_mission

SHORT = (
    "name: short_campus\nscenario: 01_campus_loop\npoints: 2\nradius_m: 6\ncheckpoints:\n"
    "  - {name: A, lat: 51.49845875, lon: -0.17527917}\n"
)


def _suite(out, **kw):
    return evaluate_missions(
        missions=[parse_mission(SHORT, "yaml", "short.yaml")], strategies=("fusion",),
        controls=("continuous", "stop-and-go"), perceptions=("classical",), out_dir=out, time_limit_s=2,
        progress=False, **kw,
    )  # fmt: skip


def _without_wall(payload: dict) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in payload["rows"]]


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_address_without_a_port_gets_ray_starts_one():
    assert normalize_address("head-node") == "head-node:6379"
    assert normalize_address("10.0.0.5:6380") == "10.0.0.5:6380" and normalize_address("auto") == "auto"
    with pytest.raises(RayUnavailable, match="HOST:PORT"):
        normalize_address("head-node:port")


def test_an_unreachable_ray_head_is_a_clear_error_in_seconds(tmp_path, capsys):
    t0 = time.perf_counter()
    code = main(["eval", "missions", "--ray", f"127.0.0.1:{_closed_port()}", "--scenarios", "campus_loop",
                 "--out", str(tmp_path)])  # fmt: skip
    assert code == 1 and time.perf_counter() - t0 < 10
    assert "cannot reach the Ray head at 127.0.0.1:" in capsys.readouterr().out
    assert not ray.is_initialized() and not (tmp_path / "missions").exists()


def test_the_help_names_ray_and_resume(capsys):
    with pytest.raises(SystemExit):
        main(["eval", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--ray [ADDRESS]" in text and "--no-resume" in text and "runs.jsonl" in text


@pytest.mark.slow
def test_without_an_address_a_local_ray_is_started_and_stopped():
    with ray_cluster(None, num_cpus=1):
        assert ray.cluster_resources()["CPU"] == 1
    assert not ray.is_initialized()


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray for this module's tests that need one (they come last: the tests above check that
    nothing starts one)."""
    ray.init(address="local", num_cpus=2, include_dashboard=False)  # not any other Ray on this machine
    yield
    ray.shutdown()


@ray.remote(num_cpus=1)
def _threads_after_pin() -> tuple[int, set[int], str]:
    import torch
    from threadpoolctl import threadpool_info

    pin_threads(1)
    return torch.get_num_threads(), {p["num_threads"] for p in threadpool_info()}, os.environ["OMP_NUM_THREADS"]


@pytest.mark.slow
def test_a_ray_task_pins_its_torch_and_blas_threads(local_ray):
    torch_threads, pools, omp = ray.get(_threads_after_pin.remote())
    assert torch_threads == 1 and pools == {1} and omp == "1"


@pytest.mark.slow
def test_ray_runs_only_the_missing_runs_and_matches_the_local_path(tmp_path, local_ray):
    local = _suite(tmp_path / "local")
    lines = (tmp_path / "local" / RESULTS_FILE).read_text().splitlines()
    # a sweep killed after its first run, halfway through writing the second's line
    (tmp_path / "ray").mkdir()
    (tmp_path / "ray" / RESULTS_FILE).write_text(lines[0] + "\n" + lines[1][:50])
    on_ray = _suite(tmp_path / "ray", ray=True)
    entries = [json.loads(x) for x in (tmp_path / "ray" / RESULTS_FILE).read_text().splitlines()]
    assert [e["key"] for e in entries] == [json.loads(x)["key"] for x in lines]  # each run once, none again
    assert entries[1]["pid"] != os.getpid()  # the missing run ran in a Ray worker
    assert _without_wall(on_ray) == _without_wall(local)  # lock-step runs are the same wherever they run
    saved = json.loads((tmp_path / "ray" / "missions.json").read_text())
    assert saved["summary"] == local["summary"] and (tmp_path / "ray" / "missions.png").exists()
    # everything on file: nothing is submitted, and the report is built again from the file alone
    shutil.copy(tmp_path / "ray" / RESULTS_FILE, tmp_path / "copy.jsonl")
    assert _without_wall(_suite(tmp_path / "ray", ray=True)) == _without_wall(local)
    assert (tmp_path / "ray" / RESULTS_FILE).read_bytes() == (tmp_path / "copy.jsonl").read_bytes()
