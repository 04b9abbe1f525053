"""The authors' planner re-implemented as a baseline: behaviour, defects kept, real fixture, timing, accuracy."""

from __future__ import annotations

import math
import statistics

import cv2
import numpy as np
import pytest

from genie.geometry.grid import GridSpec
from genie.planning import scenes as syn
from genie.planning.reference import ReferencePlan, ReferencePlanner, build_reference_bank
from tests.real_data import STRETCH_SKIP, shared_fixtures, stretch_bev_raw

#: Survivors of the 600 candidate curves with this implementation's generator and seed 42 (the
#: authors' generator keeps 277; the midpoint sampling differs in details DESIGN.md does not give).
EXPECTED_SURVIVORS_SEED_42 = 284


@pytest.fixture(scope="module")
def bank() -> list[np.ndarray]:
    return build_reference_bank()


@pytest.fixture(scope="module")
def planner(bank: list[np.ndarray]) -> ReferencePlanner:
    return ReferencePlanner(bank=bank)


def test_bank_is_stable_for_seed_42(bank: list[np.ndarray]) -> None:
    assert len(bank) == EXPECTED_SURVIVORS_SEED_42
    again = build_reference_bank(seed=42)
    assert len(again) == len(bank) and all(np.array_equal(a, b) for a, b in zip(again, bank, strict=True))
    other = build_reference_bank(seed=7)
    assert len(other) != len(bank) or not np.array_equal(other[0], bank[0])


def test_bank_paths_obey_the_authors_rules(bank: list[np.ndarray]) -> None:
    for p in bank:
        assert p.shape == (101, 2)
        assert np.allclose(p[0], (239.0, 120.0))
        assert np.all(np.diff(p[:, 0]) < 0)  # rows strictly decreasing: always forward
        assert p[:, 0].min() >= 0 and p[:, 1].min() >= 0 and p[:, 1].max() <= 239
        steps = np.hypot(*np.diff(p, axis=0).T)
        assert steps.std() < 0.02 * steps.mean()  # arc-length resampled
        end_on_edge = p[-1, 0] == pytest.approx(0) or p[-1, 1] == pytest.approx(0) or p[-1, 1] == pytest.approx(239)
        assert end_on_edge
    ends_top = sum(p[-1, 0] == pytest.approx(0) for p in bank)
    assert 0 < ends_top < len(bank)  # both top-edge and side-edge goals survive


def test_wide_straight_corridor_goes_straight(planner: ReferencePlanner) -> None:
    scene = syn.corridor(width_m=2.0)
    plan = planner.plan(scene.traversability, scene.goal_xy_m, scene.resolution_m)
    assert isinstance(plan, ReferencePlan) and plan.status == "ok"
    path = plan.path_xy_m
    assert path is not None and path.shape == (101, 2)
    assert path[0] == pytest.approx((0.0, 0.0))
    assert abs(math.atan2(path[-1, 0], path[-1, 1])) < math.radians(15)
    assert path[-1, 1] > 7.0
    assert scene.path_is_correct(path)  # stays in the corridor
    assert {"cost", "filter", "score", "cluster", "merge_select", "fuse", "total"} <= set(plan.timings_ms)


def test_flat_unknown_cost_defect_is_kept(planner: ReferencePlanner) -> None:
    # Defect 6 (flat unknown cost 0.2) with defect 3 (only 60 points checked): on a 1.2 m corridor seen
    # through a 120° camera wedge, paths sweeping sideways through the unobserved wedge are cheaper than
    # the observed corridor, whose paths run into its walls past point 60 — so the baseline leaves it.
    scene = syn.corridor(width_m=1.2)
    plan = planner.plan(scene.traversability, scene.goal_xy_m, scene.resolution_m)
    assert plan.status == "ok"
    assert scene.on_road_fraction(plan.path_xy_m) < 0.5
    observed = syn.corridor(width_m=1.2, fov_deg=None, blind_m=0.0)
    plan = planner.plan(observed.traversability, observed.goal_xy_m, observed.resolution_m)
    assert plan.status == "ok" and plan.n_survivors >= 1


def test_everything_blocked_is_no_path(planner: ReferencePlanner) -> None:
    plan = planner.plan(np.zeros((240, 240), np.float32), (0.0, 30.0), 8.0 / 240)
    assert plan.status == "no_path" and plan.path_xy_m is None and plan.branch_paths_xy_m == []
    assert "filter" in plan.timings_ms


def test_top_k_weights_grow_with_cost(planner: ReferencePlanner) -> None:
    # Defect 2, observed directly: the fused path is pulled toward the costlier of the top-12 paths.
    scene = syn.corridor(width_m=2.0, fov_deg=None, blind_m=0.0)
    cost = planner.cost_map(scene.traversability)
    mean_exp = planner.footprint_mean_map(np.exp(cost.astype(np.float64)))
    survivors = [p for p in planner.bank if planner.passes_filter(cost, p)]
    costs = np.array([planner.path_cost(mean_exp, p) for p in survivors])
    top = np.argsort(costs)[:12]
    w = costs[top] / costs[top].sum()
    assert np.all(np.diff(w) >= 0)  # sorted by cost, the weights never decrease


def test_goal_is_clipped_per_axis(planner: ReferencePlanner) -> None:
    # Defect 4: a goal 60° to the right, 30 m away, is read as the top-right corner (≈ 26.6°).
    grid = GridSpec()
    g = (30 * math.sin(math.radians(60)), 30 * math.cos(math.radians(60)))
    assert planner._goal_heading_deg(g, grid) == pytest.approx(math.degrees(math.atan2(119, 239)), abs=0.01)


def test_heading_merge_chains_clusters() -> None:
    # Defect 1: single linkage — 0°, 35°, 70° end up in one branch although 0° and 70° are 70° apart.
    assert ReferencePlanner._merge([0.0, 35.0, 70.0]) == [0, 0, 0]
    assert ReferencePlanner._merge([-60.0, 0.0, 60.0]) == [0, 1, 2]


def test_bank_is_rebuilt_per_call_without_one() -> None:
    scene = syn.corridor(width_m=2.0)
    plan = ReferencePlanner().plan(scene.traversability, scene.goal_xy_m, scene.resolution_m)
    assert "bank" in plan.timings_ms and plan.status == "ok"


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="resolution_m"):
        ReferencePlanner(bank=[]).plan(np.ones((240, 240), np.float32), (0.0, 5.0), 0.0)
    with pytest.raises(ValueError, match="2-D"):
        ReferencePlanner(bank=[]).plan(np.ones((240, 240, 3), np.float32), (0.0, 5.0), 0.03)


def stretch_bev_240() -> tuple[np.ndarray, float]:
    """The authors' Stretch BEV (134×134 at 0.03 m, negative = unknown) resized to 240×240 as they do.

    Resized as-is with cv2.INTER_LINEAR: cells that mix observed values with the −1 unknowns come out
    negative (unknown) or lowered, exactly as in the authors' pipeline. 134 × 0.03 m = 4.02 m over
    240 cells → 0.01675 m per cell. Skips where the BEV is absent.
    """
    t = stretch_bev_raw()
    assert t.shape == (134, 134)
    return cv2.resize(t, (240, 240), interpolation=cv2.INTER_LINEAR), 134 * 0.03 / 240


def test_runs_on_the_real_stretch_bev(planner: ReferencePlanner) -> None:
    bev, res = stretch_bev_240()
    plan = planner.plan(bev, (0.0, 3.0), res)
    assert plan.status == "ok"
    assert plan.path_xy_m is not None and np.all(np.isfinite(plan.path_xy_m))
    grid = GridSpec(240, 240, res)
    assert np.all(grid.contains_xy(plan.path_xy_m[:, 0], plan.path_xy_m[:, 1]))
    assert plan.path_xy_m[-1, 1] > 1.0
    # The planner resizes a 134×134 map itself too, keeping its metric size.
    raw = stretch_bev_raw()
    plan2 = planner.plan(raw, (0.0, 3.0), 0.03)
    assert plan2.status == "ok" and plan2.path_xy_m[:, 1].max() < 4.1


def test_median_time_per_plan_with_prebuilt_bank(planner: ReferencePlanner) -> None:
    scene = syn.evaluation_set(1, seed=3)[0]
    maps = [
        ("junction", scene.traversability, scene.resolution_m, scene.goal_xy_m),
        ("open", np.ones((240, 240), np.float32), 8.0 / 240, (0.0, 30.0)),
    ]
    # the real map is timed where it exists; the synthetic ones keep the bound tested in a plain clone
    if (shared_fixtures() / "stretch_bev_traversability.npy").exists():
        bev, res = stretch_bev_240()
        maps.insert(0, ("stretch_bev", bev, res, (0.0, 3.0)))
    else:
        print(f"\nstretch_bev row left out: {STRETCH_SKIP}")
    rows = []
    for name, m, r, goal in maps:
        planner.plan(m, goal, r)  # warm-up (sklearn/OpenMP start-up)
        runs = [planner.plan(m, goal, r) for _ in range(7)]
        total = statistics.median(p.timings_ms["total"] for p in runs)
        rows.append(f"{name}: {total:.0f} ms median, {runs[0].n_survivors} survivors")
        assert total < 5000  # loose: shared CI machines are noisy
    print("\nreference planner (prebuilt bank, 240×240): " + "; ".join(rows))


@pytest.mark.slow
def test_path_selection_accuracy_on_the_evaluation_set(planner: ReferencePlanner) -> None:
    scenes = syn.evaluation_set(100, seed=2026)
    result = syn.selection_accuracy(scenes, planner)
    print(
        f"\nreference planner accuracy on evaluation_set(100, seed=2026): {result['accuracy']:.0%} "
        f"(wrong arm {result['wrong_arm']}, off-road {result['off_road']}, no path {result['no_path']}; "
        f"split <= 2.5 m: {result['accuracy_near_split']:.0%}, > 2.5 m: {result['accuracy_far_split']:.0%}; "
        f"median {result['median_ms']:.0f} ms)"
    )
    assert result["n"] == 100
    assert 0.0 < result["accuracy"] < 0.9  # a flawed baseline: neither useless nor near perfect
