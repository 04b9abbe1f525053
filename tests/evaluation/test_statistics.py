"""Statistics over worlds on made-up rows: bootstrap means, per-family tables, paired verdicts."""

from __future__ import annotations

import math

import pytest

from genie.evaluation.statistics import (
    ALL,
    REGRESSION,
    bootstrap_mean,
    family_table,
    interval_text,
    paired_comparisons,
    path_efficiency,
    verdict,
)


def _row(world: int, normalized: float, strategy: str = "fusion", family: str | None = "campus", **extra):
    return {
        "scenario": f"{family}@{world}" if family else f"scenario{world}", "seed": None, "family": family,
        "perception": "classical", "strategy": strategy, "control": "stop-and-go", "normalized": normalized,
        "status": "completed" if normalized == 1.0 else "timeout", "time_s": 100.0 + world, "collisions": world % 2,
        "interventions": 0, "interventions_requested": 0, "flipped": False, "route_m": 100.0,
        "odometer_m": 120.0, "distance_m": 118.0, "longest_moving_gap_s": 0.2, **extra,
    }  # fmt: skip


def test_bootstrap_mean_brackets_the_mean_and_is_reproducible():
    values = [0.2, 0.4, 0.6, 0.8, 1.0, 0.9, 0.7]
    a = bootstrap_mean(values)
    assert a == bootstrap_mean(values)
    assert math.isclose(a["mean"], sum(values) / len(values)) and a["n"] == 7
    assert a["lo"] < a["mean"] < a["hi"] and a["lo"] >= 0.2 and a["hi"] <= 1.0


def test_bootstrap_of_one_value_and_of_none():
    assert bootstrap_mean([0.5]) == {"mean": 0.5, "lo": 0.5, "hi": 0.5, "n": 1}
    assert bootstrap_mean([None, float("nan")])["mean"] is None


def test_constant_values_have_a_zero_width_interval():
    s = bootstrap_mean([0.75] * 10)
    assert s["lo"] == s["hi"] == pytest.approx(0.75)


def test_verdict_needs_the_interval_to_exclude_zero():
    assert verdict({"mean": 0.1, "lo": 0.02, "hi": 0.2, "n": 5}) == "ahead"
    assert verdict({"mean": -0.1, "lo": -0.2, "hi": -0.01, "n": 5}) == "behind"
    assert verdict({"mean": 0.1, "lo": -0.02, "hi": 0.2, "n": 5}) == "tie"
    assert verdict({"mean": 0.3, "lo": 0.3, "hi": 0.3, "n": 1}) == "tie"  # one world proves nothing


def test_path_efficiency_uses_the_odometer_then_the_navigators_estimate():
    assert path_efficiency(_row(0, 1.0)) == pytest.approx(1.2)
    assert path_efficiency(_row(0, 1.0, odometer_m=None)) == pytest.approx(1.18)
    assert path_efficiency(_row(0, 1.0, route_m=None)) is None


def test_family_table_has_one_line_per_family_and_configuration_and_an_all_line():
    rows = [_row(w, 1.0) for w in range(4)] + [_row(w, 0.5, family="city") for w in range(3)]
    table = {(t["family"], t["strategy"]): t for t in family_table(rows)}
    assert set(table) == {("campus", "fusion"), ("city", "fusion"), (ALL, "fusion")}
    campus = table[("campus", "fusion")]
    assert campus["worlds"] == 4 and campus["completed"] == 4
    assert campus["normalized"]["mean"] == 1.0
    assert campus["completion_time_s"]["mean"] == pytest.approx(101.5)
    assert table[("city", "fusion")]["completion_time_s"]["mean"] is None  # none completed
    assert table[(ALL, "fusion")]["worlds"] == 7
    assert campus["collisions"]["mean"] == pytest.approx(0.5) and campus["flips"]["mean"] == 0.0


def test_named_scenarios_are_the_regression_family():
    assert {t["family"] for t in family_table([_row(0, 1.0, family=None)])} == {REGRESSION}


def test_paired_comparison_uses_only_shared_worlds_and_gives_a_verdict():
    fusion = [_row(w, 0.9) for w in range(8)]
    ablation = [_row(w, 0.5 + 0.02 * w, strategy="no_fusion") for w in range(6)]  # worlds 6, 7 missing
    (c,) = paired_comparisons(fusion + ablation)
    assert c["worlds"] == 6 and c["family"] == "campus"
    assert (c["a"], c["b"]) == ("classical/fusion/stop-and-go", "classical/no_fusion/stop-and-go")
    assert c["difference"]["mean"] == pytest.approx(0.9 - (0.5 + 0.02 * 2.5))
    assert c["verdict"] == "ahead"


def test_equal_configurations_tie():
    rows = [_row(w, 0.5 + 0.1 * (w % 3)) for w in range(6)]
    rows += [_row(w, 0.5 + 0.1 * ((w + 1) % 3), strategy="euclidean") for w in range(6)]
    (c,) = paired_comparisons(rows)
    assert c["verdict"] == "tie"


def test_interval_text():
    assert interval_text({"mean": 0.5, "lo": 0.4, "hi": 0.6, "n": 3}) == "0.500 [0.400, 0.600]"
    assert interval_text({"mean": 0.5, "lo": 0.5, "hi": 0.5, "n": 1}) == "0.500"
    assert interval_text({"mean": None, "lo": None, "hi": None, "n": 0}) == "–"
