"""Scenario families: a seed names one world, reproducibly; dev and test seeds are disjoint and enforced."""

from __future__ import annotations

import numpy as np
import pytest

from genie.sim.catalog import resolve_scenario
from genie.sim.families import FAMILIES, family_scenario, family_scenario_dict
from genie.sim.scenario_world import build_world
from genie.sim.scenarios import ScenarioError
from genie.sim.world_seeds import (
    DEV_SEEDS,
    TEST_SEEDS,
    SplitError,
    check_split,
    parse_world_name,
    split_of,
    split_seeds,
    world_name,
)


def test_dev_and_test_seeds_are_disjoint_and_each_seed_has_one_split():
    assert not set(DEV_SEEDS) & set(TEST_SEEDS)
    assert split_of(DEV_SEEDS[0]) == "dev" and split_of(TEST_SEEDS[-1]) == "test"
    with pytest.raises(SplitError):
        split_of(DEV_SEEDS.stop)  # between the ranges: in neither


def test_a_split_refuses_the_other_splits_seeds():
    check_split(5, "dev")
    check_split(TEST_SEEDS.start, "test")
    with pytest.raises(SplitError, match="not a test seed"):
        check_split(5, "test")
    with pytest.raises(SplitError, match="not a dev seed"):
        check_split(TEST_SEEDS.start, "dev")
    with pytest.raises(SplitError, match="unknown split"):
        check_split(5, "train")


def test_split_seeds_are_the_first_of_the_split_and_bounded():
    assert split_seeds("dev", 3) == [0, 1, 2]
    assert split_seeds("test", 2) == [TEST_SEEDS.start, TEST_SEEDS.start + 1]
    assert split_seeds("dev", 2, first=10) == [10, 11]
    with pytest.raises(SplitError):
        split_seeds("dev", len(DEV_SEEDS) + 1)


def test_world_names_round_trip_and_scenario_names_are_not_worlds():
    assert parse_world_name(world_name("city", 42)) == ("city", 42)
    assert parse_world_name("01_campus_loop") is None
    assert parse_world_name("campus_loop") is None


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_a_seed_draws_the_same_scenario_and_another_seed_another(family):
    a, b = family_scenario_dict(family, 3), family_scenario_dict(family, 3)
    assert a == b
    assert family_scenario_dict(family, 4) != a
    sc = family_scenario(family, 3)
    assert sc.name == f"{family}@3" and sc.world.layout == FAMILIES[family][0]


def test_families_do_not_share_draws_for_one_seed():
    assert family_scenario_dict("campus", 7)["link"] != family_scenario_dict("park", 7)["link"]


def test_draws_stay_within_the_profiles_camera_tolerance_and_the_ercs_frame_rates():
    for seed in range(40):
        sc = family_scenario("campus", seed)
        assert abs(sc.robot.camera_height_offset_m) <= 0.02
        assert abs(sc.robot.camera_pitch_offset_deg) <= 2.0
        assert 0.97 <= sc.robot.lens_focal_scale <= 1.03
        assert 3 <= sc.link.fps <= 5
        assert sc.mission is not None and 3 <= (sc.mission.checkpoints or 0) <= 6


def test_a_world_name_resolves_to_its_scenario_and_builds_the_same_world_bit_for_bit():
    sc = resolve_scenario("city@2")
    assert sc == family_scenario("city", 2)
    w1, w2 = build_world(sc), build_world(resolve_scenario("city@2"))
    assert np.array_equal(w1.material, w2.material)
    assert np.array_equal(w1.cylinders.data, w2.cylinders.data) and np.array_equal(w1.boxes.data, w2.boxes.data)
    assert np.array_equal(w1.checkpoints_xy, w2.checkpoints_xy) and np.array_equal(w1.ground_rgb, w2.ground_rgb)
    other = build_world(resolve_scenario("city@3"))
    assert not np.array_equal(w1.checkpoints_xy, other.checkpoints_xy)


def test_a_world_outside_the_splits_or_of_no_family_is_refused_by_name():
    with pytest.raises(ScenarioError, match="in no split"):
        resolve_scenario(f"campus@{DEV_SEEDS.stop}")
    with pytest.raises(ScenarioError, match="unknown scenario family"):
        resolve_scenario("moon@1")
