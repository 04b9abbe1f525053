"""ERC scoring from the rule file: partial credit, interventions, flips, time limit, breakdown."""

from __future__ import annotations

import pytest

from missions import RulesError, load_rules, score_run


@pytest.fixture(scope="module")
def rules():
    return load_rules("erc")


def test_full_and_partial_credit(rules):
    s = score_run(rules, 10, 4, 4)
    assert s.score == 10 and s.normalized == 1.0
    s = score_run(rules, 10, 4, 3)
    assert s.score == pytest.approx(7.5) and s.items[0]["rule"] == "checkpoints"


def test_intervention_penalty_is_the_rule_file_setting(rules):
    s = score_run(rules, 6, 3, 3, interventions=2)
    assert s.score == pytest.approx(6 - 2 * rules.intervention_penalty_points)
    assert any(i["rule"] == "interventions" and i["value"] == pytest.approx(-1.0) for i in s.items)
    custom = rules.model_copy(update={"intervention_penalty_points": 0.0, "intervention_penalty_fraction": 0.25})
    assert score_run(custom, 8, 2, 2, interventions=1).score == pytest.approx(6.0)
    assert score_run(rules, 1, 4, 1, interventions=5).score == 0.0  # floored at min_score


def test_flip_scores_zero(rules):
    s = score_run(rules, 10, 4, 4, flipped=True)
    assert s.score == 0 and s.flipped and any(i["rule"] == "flip" for i in s.items)


def test_time_limit_late_checkpoints_earn_nothing(rules):
    s = score_run(rules, 4, 4, 4, elapsed_s=2000, reached_times_s=[100, 900, 1700, 1900])
    assert s.score == pytest.approx(3.0) and s.timed_out
    s = score_run(rules, 4, 4, 2, elapsed_s=500, reached_times_s=[100, 400], time_limit_s=300)
    assert s.score == pytest.approx(1.0)


def test_all_or_nothing_and_breakdown_lines(rules):
    strict = rules.model_copy(update={"partial_credit": "all_or_nothing"})
    assert score_run(strict, 5, 3, 2).score == 0 and score_run(strict, 5, 3, 3).score == 5
    assert "normalized" in score_run(rules, 5, 3, 2).lines()[-1]


def test_invalid_inputs_and_rule_files(rules, tmp_path):
    with pytest.raises(ValueError, match="mission_points"):
        score_run(rules, 11, 3, 1)
    with pytest.raises(ValueError, match="checkpoints_reached"):
        score_run(rules, 5, 3, 4)
    bad = tmp_path / "r.yaml"
    bad.write_text("intervention_penalty_points: -1\n")
    with pytest.raises(RulesError, match="intervention_penalty_points"):
        load_rules(bad)
    with pytest.raises(RulesError, match="not found"):
        load_rules("nope")
