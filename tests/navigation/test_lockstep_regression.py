"""Behaviour kept bit for bit: short lock-step runs of every bundled scenario give the committed command
stream, trajectory and event sequence (regenerate only on purpose: see ``lockstep.py``)."""

from __future__ import annotations

import json

import pytest

from tests.navigation.lockstep import EXPECTED, run_scenario, scenarios
from tests.navigation.scripted import CASES as SCRIPTED
from tests.navigation.scripted import EXPECTED as SCRIPTED_EXPECTED

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name", scenarios())
def test_lockstep_run_repeats_the_committed_streams(name: str) -> None:
    expected = json.loads(EXPECTED.read_text())[name]
    got = run_scenario(name)
    assert got["status"] == expected["status"]
    assert got["events"] == expected["events"]
    first = next(
        (i for i, (a, b) in enumerate(zip(got["commands"], expected["commands"], strict=False)) if a != b), None
    )
    assert first is None and len(got["commands"]) == len(expected["commands"]), (
        f"command stream differs from command {first} on "
        f"(got {len(got['commands'])}, expected {len(expected['commands'])})"
    )
    assert got["trajectory"] == expected["trajectory"]


@pytest.mark.parametrize("name", list(SCRIPTED))
def test_scripted_world_repeats_the_committed_streams(name: str) -> None:
    expected = json.loads(SCRIPTED_EXPECTED.read_text())[name]
    got = SCRIPTED[name]()
    assert (got["status"], got["reached"]) == (expected["status"], expected["reached"])
    assert got["events"] == expected["events"]
    assert got["controls"] == expected["controls"]
