"""A run's Rerun recording read back: the entities, their types and timelines, consistent with run.json."""

from __future__ import annotations

import pytest

from genie.evaluation.runner import RunOptions, run_mission
from genie.evaluation.suite import mission_from_scenario
from genie.viz.rrd_contents import read_contents

pytestmark = pytest.mark.slow

SIM_S = 40.0


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    out = tmp_path_factory.mktemp("recorded")
    opts = RunOptions(perception="classical", control="stop-and-go", time_limit_s=SIM_S, out_dir=str(out))
    record = run_mission(mission_from_scenario("park_dead_end"), opts)
    return record, read_contents(out / "run.rrd"), out / "run.rrd"


EXPECTED = {
    "/camera/image": "EncodedImage",
    "/camera/traversability": "SegmentationImage",
    "/bev/traversability": "EncodedImage",
    "/bev/paths/candidates": "LineStrips2D",
    "/bev/paths/fused": "LineStrips2D",
    "/bev/paths/chosen": "LineStrips2D",
    "/map/pose": "Points2D",
    "/map/pose/covariance": "LineStrips2D",
    "/map/gps": "Points2D",
    "/map/trajectory": "LineStrips2D",
    "/map/route": "LineStrips2D",
    "/map/checkpoints": "Points2D",
    "/map/checkpoints/radius": "LineStrips2D",
    "/commands/linear": "Scalars",
    "/commands/angular": "Scalars",
    "/commands/source": "TextLog",
    "/telemetry/speed_mps": "Scalars",
    "/telemetry/position_sigma_m": "Scalars",
    "/telemetry/rover_battery": "Scalars",
    "/timings/perception_ms": "Scalars",
    "/timings/bev_ms": "Scalars",
    "/timings/guard_ms": "Scalars",
    "/timings/plan_ms": "Scalars",
    "/timings/cycle_ms": "Scalars",
    "/events": "TextLog",
    "/camera": "AnnotationContext",
}


def test_every_entity_is_there_as_data_with_its_type(recorded):
    _record, contents, _path = recorded
    missing = [e for e in EXPECTED if e not in contents]
    assert not missing, missing
    wrong = {e: sorted(contents[e].archetypes) for e, a in EXPECTED.items() if a not in contents[e].archetypes}
    assert not wrong, wrong
    assert "/camera/overlay" not in contents and "/bev" not in contents  # no pictures with data burnt in


def test_timelines_and_row_counts_agree_with_the_run_record(recorded):
    record, contents, _path = recorded
    result = record["result"]
    cycle = contents["/timings/cycle_ms"]
    assert {"mission_time", "rover_time", "frame"} <= cycle.timelines
    assert cycle.rows == result["frames"]  # one perception cycle per new frame
    # every command that went to the rover: the loop's, the keeper's refreshes, and the last stop
    sent = result["commands_sent"] + result["commands_refreshed"] + int(result["stop_sent"])
    assert contents["/commands/linear"].rows == sent and result["commands_sent"] > 0
    assert "mission_time" in contents["/commands/linear"].timelines
    assert "rover_time" not in contents["/commands/linear"].timelines  # a command has no frame time of its own
    assert contents["/events"].rows == len(result["events"])
    # frames at most once a simulated second: the size budget
    assert 0.6 * SIM_S <= contents["/camera/image"].rows <= SIM_S + 1


def test_a_blueprint_goes_with_the_recording(recorded):
    _record, contents, _path = recorded
    views = [e for e, c in contents.items() if "ViewBlueprint" in c.archetypes]
    assert len(views) >= 6  # camera, BEV, map, three plots, the event log
    assert "/viewport" in contents and "/time_panel" in contents


def test_recording_size_per_simulated_minute_is_within_the_budget(recorded):
    """The stated budget (docs/architecture.md): under 50 MB for a 30-minute run at the defaults."""
    _record, _contents, path = recorded
    per_minute = path.stat().st_size / (SIM_S / 60.0)
    assert per_minute * 30 < 50e6, f"{per_minute / 1e6:.2f} MB per simulated minute"
