"""A small part of the mission-suite evaluation (the full suite is ``genie eval missions``)."""

from __future__ import annotations

import json

import pytest

from genie.evaluation.suite import evaluate_missions, mission_from_scenario
from missions import parse_mission

SHORT = (
    "name: short_campus\nscenario: 01_campus_loop\npoints: 2\nradius_m: 6\ncheckpoints:\n"
    "  - {name: A, lat: 51.49845875, lon: -0.17527917}\n"
)


def test_mission_from_scenario_uses_its_checkpoints():
    m = mission_from_scenario("01_campus_loop")
    assert len(m.checkpoints) == 4 and m.points == 1 and m.scenario == "01_campus_loop"


@pytest.mark.slow
def test_suite_writes_table_json_and_plot(tmp_path):
    mission = parse_mission(SHORT, "yaml", "short.yaml")
    out = evaluate_missions(
        missions=[mission],
        strategies=("fusion",),
        controls=("continuous",),
        perceptions=("ground-truth",),
        out_dir=tmp_path,
        time_limit_s=90,
        progress=False,
    )
    row = out["rows"][0]
    assert row["status"] == "completed" and row["normalized"] == 1.0 and row["flipped"] is False
    assert row["collisions"] == 0
    s = out["summary"][0]
    assert s["normalized"] == 1.0 and s["runs"] == 1
    assert json.loads((tmp_path / "missions.json").read_text())["rows"][0]["scenario"] == "short_campus"
    assert "| ground-truth | fusion | continuous |" in (tmp_path / "missions.md").read_text()
    assert (tmp_path / "missions.png").stat().st_size > 1000


@pytest.mark.slow
def test_suite_runs_cells_in_worker_processes_in_order_and_ablations_in_their_own_modes(tmp_path):
    mission = parse_mission(SHORT, "yaml", "short.yaml")
    out = evaluate_missions(
        missions=[mission],
        strategies=("fusion", "euclidean"),
        controls=("continuous", "stop-and-go"),
        ablation_controls=("continuous",),
        perceptions=("classical",),
        out_dir=tmp_path,
        time_limit_s=8,
        progress=False,
        jobs=2,
    )
    got = [(r["strategy"], r["control"]) for r in out["rows"]]
    assert got == [("fusion", "continuous"), ("fusion", "stop-and-go"), ("euclidean", "continuous")]
    assert all(r["status"] in ("timeout", "completed") and r["time_s"] <= 9 for r in out["rows"])
    assert len(json.loads((tmp_path / "missions.json").read_text())["rows"]) == 3
