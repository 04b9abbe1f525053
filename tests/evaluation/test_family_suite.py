"""The mission suite on generated worlds: which worlds a split plans, and the report's statistics."""

from __future__ import annotations

import json

import pytest

from genie.evaluation.suite import _plan_worlds, evaluate_missions
from genie.sim.world_seeds import TEST_SEEDS, SplitError


def test_families_plan_the_first_worlds_of_the_split_with_their_columns():
    plan = _plan_worlds(None, (None,), None, ["city"], 2, "test", None)
    assert [m.name for m, _seed, _extra in plan] == [f"city@{TEST_SEEDS.start}", f"city@{TEST_SEEDS.start + 1}"]
    _m, seed, extra = plan[0]
    assert seed is None and extra["family"] == "city" and extra["split"] == "test" and extra["route_m"] > 50


def test_a_world_seed_outside_the_split_is_refused_before_anything_runs():
    with pytest.raises(SplitError, match="not a dev seed"):
        _plan_worlds(None, (None,), None, ["city"], 2, "dev", [TEST_SEEDS.start])


def test_named_scenarios_still_plan_with_their_route_length():
    (plan,) = _plan_worlds(["03_city_junctions"], (None,), None, None, 10, "dev", None)
    assert plan[0].name == "city_junctions" and "family" not in plan[2] and plan[2]["route_m"] > 50


@pytest.mark.slow
def test_a_family_sweep_reports_its_split_and_statistics(tmp_path):
    out = evaluate_missions(
        families=["city"],
        worlds=1,
        split="dev",
        strategies=("fusion",),
        controls=("stop-and-go",),
        perceptions=("ground-truth",),
        out_dir=tmp_path,
        time_limit_s=6,
        progress=False,
    )
    (row,) = out["rows"]
    assert row["scenario"] == "city@0" and row["family"] == "city" and row["split"] == "dev"
    assert row["odometer_m"] is not None and row["longest_moving_gap_s"] is not None
    payload = json.loads((tmp_path / "missions.json").read_text())
    assert payload["split"] == "dev"
    (line,) = [t for t in payload["statistics"]["families"] if t["family"] == "city"]
    assert line["worlds"] == 1 and line["normalized"]["n"] == 1
    md = (tmp_path / "missions.md").read_text()
    assert "**dev** split" in md and "Per family" in md


def test_the_cli_refuses_a_test_seed_on_the_dev_split(tmp_path, capsys):
    from genie.cli import main

    argv = ["eval", "missions", "--families", "city", "--world-seeds", str(TEST_SEEDS.start), "--split", "dev"]
    assert main([*argv, "--out", str(tmp_path)]) == 1
    assert "not a dev seed" in capsys.readouterr().out
    assert not (tmp_path / "missions" / "runs.jsonl").exists()
