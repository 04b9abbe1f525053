"""The suite's streamed results file (runs.jsonl) and resuming from it, on the local path."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from genie.evaluation.options import RunOptions
from genie.evaluation.results_log import RESULTS_FILE, ResultsLog, error_entry, row_entry, run_key
from genie.evaluation.suite import evaluate_missions
from genie.evaluation.sweep import Run, execute, sweep
from missions import parse_mission

SHORT = (
    "name: short_campus\nscenario: 01_campus_loop\npoints: 2\nradius_m: 6\ncheckpoints:\n"
    "  - {name: A, lat: 51.49845875, lon: -0.17527917}\n"
)
MISSION = parse_mission(SHORT, "yaml", "short.yaml")
BROKEN = parse_mission(SHORT.replace("01_campus_loop", "no_such_scenario").replace("short_campus", "broken"), "yaml")


def _config(strategy: str = "fusion", control: str = "continuous") -> dict:
    return {"scenario": "short_campus", "seed": None, "perception": "classical", "perception_latency_s": 0.0,
            "strategy": strategy, "control": control}  # fmt: skip


def _run(key: str, control: str = "continuous") -> Run:
    return Run(key, MISSION, RunOptions(control=control), _config(control=control))


def _row(config: dict, normalized: float = 0.5) -> dict:
    return {**config, "normalized": normalized}


def test_a_key_names_what_the_run_does_not_where_it_writes():
    opts, config = RunOptions(control="continuous"), _config()
    key = run_key(MISSION, opts, config)
    assert run_key(MISSION, replace(opts, out_dir="/elsewhere", rrd=False), dict(config)) == key
    assert run_key(MISSION, replace(opts, time_limit_s=5.0), config) != key
    assert run_key(MISSION, opts, _config(control="stop-and-go")) != key
    assert run_key(BROKEN, opts, config) != key


def test_entries_are_whole_lines_the_last_of_a_key_wins_and_a_torn_tail_is_cut(tmp_path):
    log = ResultsLog(tmp_path / RESULTS_FILE)
    log.append(error_entry("a", _config(), RuntimeError("boom")))
    log.append(row_entry("b", _config(), _row(_config())))
    assert set(log.read()) == {"a", "b"} and set(log.finished()) == {"b"}
    log.append(row_entry("a", _config(), _row(_config(), 1.0)))  # the retried run supersedes its error
    assert log.read()["a"]["row"]["normalized"] == 1.0
    with log.path.open("a") as f:
        f.write('{"key": "c", "config": {"scen')  # killed halfway through a write
    log = ResultsLog(log.path)
    log.append(row_entry("d", _config(), _row(_config())))
    lines = log.path.read_text().splitlines()
    assert [json.loads(line)["key"] for line in lines] == ["a", "b", "a", "d"]
    assert "RuntimeError: boom" in json.loads(lines[0])["error"]


def test_a_sweep_runs_only_what_the_file_lacks_and_retries_errors(tmp_path):
    log = ResultsLog(tmp_path / RESULTS_FILE)
    log.append(row_entry("done", _config(), _row(_config())))
    log.append(error_entry("failed", _config(), RuntimeError("boom")))
    runs = [_run("done"), _run("failed"), _run("new", "stop-and-go"), _run("new", "stop-and-go")]
    given: list[list[str]] = []

    def backend(todo, done):
        given.append([r.key for r in todo])
        for r in todo:
            done(row_entry(r.key, r.config, _row(r.config)))

    entries = sweep(runs, log, backend, progress=False)
    assert given == [["failed", "new"]]  # the finished run is skipped, a cell listed twice runs once
    assert set(entries) == {"done", "failed", "new"} and all("row" in e for e in entries.values())
    assert sweep(runs, log, backend, progress=False) and given == [["failed", "new"]]  # nothing left: no backend
    sweep(runs, log, backend, progress=False, resume=False)
    assert given[-1] == ["done", "failed", "new"] and len(log.path.read_text().splitlines()) == 3


def test_a_run_that_raises_becomes_its_error_entry():
    entry = execute(Run("k", BROKEN, RunOptions(), _config()))
    assert entry["key"] == "k" and "row" not in entry
    assert entry["error"].startswith("ScenarioError") and "no_such_scenario" in entry["traceback"]


@pytest.mark.slow
def test_the_local_path_streams_every_run_and_resumes_only_the_missing_ones(tmp_path):
    def suite(missions):
        return evaluate_missions(
            missions=missions, strategies=("fusion",), controls=("continuous", "stop-and-go"),
            perceptions=("classical",), out_dir=tmp_path, time_limit_s=2, progress=False,
        )  # fmt: skip

    first = suite([MISSION])
    path = tmp_path / RESULTS_FILE
    lines = path.read_text().splitlines()
    assert len(lines) == 2 and [json.loads(x)["row"] for x in lines] == first["rows"]
    # the first run is on file (marked, to tell it from a rerun), the second was lost to a kill
    kept = json.loads(lines[0])
    kept["row"]["plans"] = -1
    path.write_text(json.dumps(kept) + "\n" + lines[1][:40])
    again = suite([MISSION, BROKEN])
    entries = [json.loads(x) for x in path.read_text().splitlines()]
    assert len(entries) == 4 and [e["key"] for e in entries].count(kept["key"]) == 1
    assert again["rows"][0]["plans"] == -1  # not run again
    strip = [{k: v for k, v in r.items() if k != "wall_s"} for r in (first["rows"][1], again["rows"][1])]
    assert strip[0] == strip[1]  # the rerun of the lost run is the same run (lock-step)
    assert [e["scenario"] for e in again["errors"]] == ["broken", "broken"]  # recorded, the sweep went on
    assert "errors" in json.loads((tmp_path / "missions.json").read_text())
    assert "## Failed runs" in (tmp_path / "missions.md").read_text()
