"""The path-fusion planner on maps with known geometry, and one test per fixed defect."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from genie.geometry.grid import GridSpec
from genie.planning import Planner, PlannerConfig, kernels
from genie.planning import bank as bank_module
from genie.planning.bank import bearing_rad
from genie.planning.cost import build_cost_maps, fill_unknown, footprint_cells
from genie.planning.fusion import merge_clusters
from tests.maps import GRID, blank, box, corridor, draw, far_goal, y_junction

RES = GRID.resolution_m


@pytest.fixture(scope="module")
def planner() -> Planner:
    return Planner()


def footprint_is_free(path_xy_m: np.ndarray, trav: np.ndarray, cfg: PlannerConfig | None = None) -> bool:
    """Independent check of a returned path on the planner's own cost maps."""
    cfg = cfg or PlannerConfig()
    maps = build_cost_maps(trav, RES, cfg)
    r, c = GRID.xy_to_cell(path_xy_m[:, 0], path_xy_m[:, 1])
    r, c = np.rint(r).astype(int), np.rint(c).astype(int)
    return bool((maps.blocked_fraction[r, c] < cfg.max_blocked_fraction).all())


def end_bearing_deg(path: np.ndarray) -> float:
    return math.degrees(float(bearing_rad(path[-1, 0], path[-1, 1])))


# --- basic behaviour ---------------------------------------------------------------------------
def test_straight_corridor_goes_straight_and_stays_inside(planner):
    m = corridor(1.2)
    plan = planner.plan(m, (0.0, 30.0), RES)
    assert plan.ok
    assert np.abs(plan.path_xy_m[:, 0]).max() < 0.6 - 0.3 + 0.05  # centre ± (half width − half footprint)
    assert plan.path_xy_m[-1, 1] > 6.0  # runs far down the corridor
    assert footprint_is_free(plan.path_xy_m, m)


def test_corridor_just_wider_than_the_footprint(planner):
    width = PlannerConfig().footprint_m + 3 * RES
    plan = planner.plan(corridor(width), (0.0, 30.0), RES)
    assert plan.ok, plan.reason
    assert np.abs(plan.path_xy_m[:, 0]).max() < 0.1
    assert plan.path_xy_m[-1, 1] > 7.0


@pytest.mark.parametrize("split_m", [1.0, 1.5, 2.5, 4.0])
@pytest.mark.parametrize("side", [-1, 1])
def test_y_junction_takes_the_branch_toward_the_goal(planner, split_m, side):
    m = y_junction(split_m)
    plan = planner.plan(m, far_goal(25.0 * side), RES)
    assert plan.ok
    assert len(plan.branches) >= 2, "the two arms must stay separate branches"
    assert np.sign(plan.path_xy_m[-1, 0]) == side
    assert plan.path_xy_m[-1, 1] > split_m + 1.0
    assert footprint_is_free(plan.path_xy_m, m)


def test_obstacle_ahead_is_avoided(planner):
    m = corridor(2.6)
    box(m, -0.45, 0.45, 1.8, 2.6, 0.0)  # a bin in the middle of the path
    plan = planner.plan(m, (0.0, 40.0), RES)
    assert plan.ok
    near = (plan.path_xy_m[:, 1] > 1.6) & (plan.path_xy_m[:, 1] < 2.8)
    assert np.abs(plan.path_xy_m[near, 0]).min() > 0.45 + 0.25
    assert footprint_is_free(plan.path_xy_m, m)


@pytest.mark.parametrize("split_m", [1.0, 2.0, 3.0])
@pytest.mark.parametrize("side", [-1, 1])
def test_a_visible_dead_end_arm_toward_the_goal_loses_to_an_open_arm(planner, split_m, side):
    m = draw(blank(), [(0, -1.0), (0, split_m)], 1.4)
    toward, away = math.radians(25 * side), math.radians(-35 * side)
    draw(m, [(0, split_m), (3.5 * math.sin(toward), split_m + 3.5 * math.cos(toward))], 1.4)  # dead end
    draw(m, [(0, split_m), (15 * math.sin(away), split_m + 15 * math.cos(away))], 1.4)
    plan = planner.plan(m, far_goal(25 * side), RES)
    assert plan.ok
    assert np.sign(plan.path_xy_m[-1, 0]) == -side  # the open arm
    assert any(b.dead_end for b in plan.branches)  # the stub was seen and recognised
    kept = Planner(PlannerConfig(avoid_dead_ends=False)).plan(m, far_goal(25 * side), RES)
    assert np.sign(kept.path_xy_m[-1, 0]) == side  # without the rule: into the stub (the authors' choice)


def test_dead_end_gives_no_path(planner):
    m = draw(blank(), [(0, -1.0), (0, 2.5)], 1.2)
    plan = planner.plan(m, (0.0, 40.0), RES)
    assert plan.status == "no_path"
    assert plan.path_xy_m is None
    assert "obstacle" in plan.reason


def test_nothing_traversable_and_all_nan_are_no_path(planner):
    assert planner.plan(blank(value=0.0), (0, 10), RES).status == "no_path"
    plan = planner.plan(np.full(GRID.shape, np.nan, np.float32), (0, 10), RES)
    assert plan.status == "no_path"
    assert "observed" in plan.reason


def test_nan_regions_are_planned_through_along_the_observed_road(planner):
    m = corridor(1.4)
    m[:, : GRID.cols // 2 - 30] = np.nan  # left part unseen
    m[GRID.rows - 12 :, :] = np.nan  # blind strip in front of the bumper
    m[:60, :] = np.nan  # far part unseen
    plan = planner.plan(m, (0.0, 30.0), RES)
    assert plan.ok
    assert np.abs(plan.path_xy_m[:, 0]).max() < 0.45
    assert plan.path_xy_m[-1, 1] > 6.0


@pytest.mark.parametrize(
    ("goal", "turn", "relation"),
    [((-3.0, -8.0), 1, "behind"), ((6.0, -1.0), -1, "right"), ((-6.0, -0.5), 1, "left"), ((1.0, 20.0), 0, "ahead")],
)
def test_goal_beside_or_behind_says_turn_in_place(planner, goal, turn, relation):
    plan = planner.plan(corridor(1.2), goal, RES)
    assert plan.turn_in_place == turn
    assert plan.goal_relation == relation
    assert plan.goal_bearing_rad == pytest.approx(math.atan2(goal[0], goal[1]))


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        (dict(traversability_bev=np.zeros((240, 240, 3), np.float32)), "traversability_bev"),
        (dict(traversability_bev=np.zeros((240, 240), np.uint8)), "traversability_bev"),
        (dict(traversability_bev=np.full((240, 240), 2.0, np.float32)), "traversability_bev"),
        (dict(traversability_bev=[[0.5] * 240] * 240), "traversability_bev"),
        (dict(goal_xy_m=(math.nan, 3.0)), "goal_xy_m"),
        (dict(goal_xy_m=("x", 3.0)), "goal_xy_m"),
        (dict(goal_xy_m=(1.0, 2.0, 3.0)), "goal_xy_m"),
        (dict(resolution_m=0.0), "resolution_m"),
        (dict(resolution_m="fine"), "resolution_m"),
    ],
)
def test_bad_input_raises_value_error_naming_the_argument(planner, kwargs, word):
    args = dict(traversability_bev=corridor(1.2), goal_xy_m=(0.0, 10.0), resolution_m=RES) | kwargs
    with pytest.raises(ValueError, match=word):
        planner.plan(**args)


def test_negative_values_mean_unobserved_as_in_the_authors_files(planner):
    m = corridor(1.4)
    m[:60] = -1.0  # the authors' BEV marks unknown cells with negative values
    marked = planner.plan(m, (0.0, 30.0), RES)
    m[:60] = np.nan
    nan = planner.plan(m, (0.0, 30.0), RES)
    assert marked.ok and np.array_equal(marked.path_xy_m, nan.path_xy_m)


def test_a_tiny_negative_value_is_an_obstacle_not_unknown(planner):
    m = corridor(2.0)
    box(m, -1.5, 1.5, 3.0, 3.3, -1e-6)  # a wall that came out a hair below zero
    assert planner.plan(m, (0.0, 40.0), RES).status == "no_path"


def test_goal_at_the_robot_is_here(planner):
    plan = planner.plan(corridor(1.2), (0.05, 0.1), RES)
    assert plan.goal_relation == "here" and plan.turn_in_place == 0


def test_no_fusion_measures_the_goal_from_where_a_path_really_ends():
    from types import SimpleNamespace

    from genie.planning.selection import select_no_fusion

    straight_cut = np.stack([np.zeros(101), np.linspace(0, 8, 101)], axis=1)  # cut at 5 m by a wall
    side_free = np.stack([np.linspace(0, 2, 101), np.linspace(0, 7.5, 101)], axis=1)
    bank = SimpleNamespace(paths_xy_m=np.stack([straight_cut, side_free]))
    free = np.array([63, 101])
    chosen = select_no_fusion(bank, np.array([100.0, 100.0]), np.array([0, 1]), free, np.array([0.0, 8.0]), 10.0)
    assert chosen == 1  # the uncut end of path 0 would sit on the goal; its real end is 3 m short


def test_bank_cache_key_changes_with_the_generator_version(monkeypatch):
    from genie.planning import config as config_module

    key = PlannerConfig().bank_key()
    monkeypatch.setattr(config_module, "BANK_VERSION", config_module.BANK_VERSION + 1)
    assert PlannerConfig().bank_key() != key


def test_plan_exposes_every_stage(planner):
    plan = planner.plan(y_junction(2.0), far_goal(30), RES)
    n = plan.candidates_xy_m.shape[0]
    assert plan.path_costs.shape == (n,) and plan.free_points.shape == (n,)
    assert np.isinf(plan.path_costs[np.setdiff1d(np.arange(n), plan.survivors)]).all()
    assert plan.cluster_labels.shape == plan.survivors.shape
    assert sum(b.members.size for b in plan.branches) == plan.survivors.size
    assert plan.chosen_branch is not None and plan.branches[plan.chosen_branch].path_xy_m is not None
    for stage in ("cost_map", "score", "cluster", "merge", "fuse", "select", "total"):
        assert plan.timings_ms[stage] >= 0.0


# --- the authors' defects, each fixed --------------------------------------------------------------
def test_defect1_early_split_arms_look_alike_at_point_30_but_stay_apart(planner):
    """Arms splitting 1 m ahead differ by < 40° on the authors' start→point-30 heading."""
    plan = planner.plan(y_junction(1.0, (-30.0, 30.0)), far_goal(-20), RES)
    assert len(plan.branches) == 2
    pt30 = [b.path_xy_m[min(30, len(b.path_xy_m) - 1)] for b in plan.branches]
    start_headings = [math.degrees(bearing_rad(p[0], p[1])) for p in pt30]
    assert abs(start_headings[0] - start_headings[1]) < 40.0  # the authors' merge would fuse them
    assert plan.path_xy_m[-1, 0] < 0  # we still follow the goal (left)


def test_defect1_complete_linkage_does_not_chain():
    headings = np.radians([0.0, 30.0, 60.0])
    groups = merge_clusters(headings, math.radians(40), np.zeros((3, 3), bool))
    assert sorted(len(g) for g in groups) == [1, 2]  # single linkage would give one group of 3


def test_defect1_an_obstacle_between_clusters_blocks_the_merge():
    headings = np.radians([-10.0, 10.0])
    separated = np.array([[False, True], [True, False]])
    assert len(merge_clusters(headings, math.radians(40), separated)) == 2
    assert len(merge_clusters(headings, math.radians(40), ~separated | np.eye(2, dtype=bool) & False)) == 1


def test_defect2_top_k_weights_favour_cheap_paths():
    # two straight paths 0 and 3 cells right of the centre column on an open 20 × 20 map
    paths = np.zeros((2, 5, 2))
    paths[:, :, 1] = np.arange(5)[None, :] * 0.1
    paths[1, :, 0] = 0.3
    cells = np.stack([(19 - np.arange(5)) * 20 + 10, (19 - np.arange(5)) * 20 + 13])
    fused, ok, _, best, _ = kernels.fuse_members(
        np.array([0, 1]), np.array([100.0, 300.0]), np.array([5, 5]), np.zeros(2), paths, cells,
        np.zeros(400, bool), np.ones(400, np.float32), np.ones(400, bool), 20, 20, 0.1, 0.0, 0, 12, math.e,
    )  # fmt: skip
    assert ok and best == 0
    assert np.allclose(fused[:, 0], 0.075)  # weights 3:1 toward the cheaper path


def test_defect3_no_returned_path_crosses_an_obstacle(planner):
    maps = [y_junction(s, (-40.0, 25.0), 1.0) for s in (1.0, 2.0, 3.0)]
    m = corridor(2.6)
    box(m, -0.3, 0.3, 5.5, 6.5, 0.0)  # beyond point 60 of most paths
    maps.append(m)
    for m in maps:
        for goal in (far_goal(-30), far_goal(0), far_goal(30)):
            plan = planner.plan(m, goal, RES)
            assert plan.ok
            assert footprint_is_free(plan.path_xy_m, m)
            for b in plan.branches:
                assert footprint_is_free(b.path_xy_m, m)


def test_defect4_goal_direction_is_not_bent_by_clipping(planner):
    open_field = blank(value=0.95)
    goal = (20.0, 100.0)  # 11.3° right; clipped per axis to the window it would read 26.6°
    plan = planner.plan(open_field, goal, RES)
    assert plan.goal_bearing_rad == pytest.approx(math.atan2(20, 100))
    assert abs(end_bearing_deg(plan.path_xy_m) - 11.3) < 8.0


@pytest.mark.parametrize("goal_deg", [0.0, 30.0, 48.0, -48.0])
def test_open_ground_turns_toward_the_goal_early(planner, goal_deg):
    """Among equally cheap paths the fused one heads for the goal from the start (not straight first)."""
    open_field = blank(value=0.9)
    rows, cols = np.mgrid[0 : GRID.rows, 0 : GRID.cols]
    x, y = GRID.cell_to_xy(rows, cols)
    open_field[(np.abs(np.degrees(np.arctan2(x, np.maximum(y, 1e-9)))) > 63) | (y < 0.5)] = np.nan  # camera view
    plan = planner.plan(open_field, far_goal(goal_deg), RES)
    assert abs(end_bearing_deg(plan.path_xy_m) - goal_deg) < 6.0
    assert abs(math.degrees(plan.heading_at(1.5)) - goal_deg) < max(3.0, 0.3 * abs(goal_deg))


def test_defect5_footprint_is_in_metres_at_any_resolution():
    assert footprint_cells(0.6, 1 / 30) == 19
    assert footprint_cells(0.6, 1 / 15) == 9
    coarse = GridSpec(rows=120, cols=120, resolution_m=1 / 15)
    p = Planner(PlannerConfig(narrow_footprint_m=0.0, reject_footprint_m=0.0))  # the 0.6 m footprint alone
    for width, ok in ((0.85, True), (0.45, False)):
        for grid in (GRID, coarse):
            m = draw(blank(grid), [(0, -1.0), (0, 20.0)], width, grid=grid)
            assert p.plan(m, (0.0, 30.0), grid.resolution_m).ok == ok, (width, grid)


def test_defect6_unobserved_cells_next_to_obstacles_are_not_free():
    cost = np.zeros((50, 50), np.float32)
    observed = np.zeros((50, 50), bool)
    observed[:, :20] = True
    cost[:, 15:20] = 1.0  # a wall at the edge of the view
    filled = fill_unknown(cost, observed, prior=0.2, decay_cells=12)
    assert filled[25, 21] > 0.5  # just behind the wall: still likely blocked
    assert filled[25, 21] > filled[25, 30] > filled[25, 49]
    assert filled[25, 49] == pytest.approx(0.2, abs=0.1)  # far away: toward the prior
    flat = fill_unknown(cost, observed, prior=0.2, decay_cells=0)
    assert np.allclose(flat[:, 20:], 0.2)


def test_defect7_bank_is_built_once_and_cached_on_disk(tmp_path, monkeypatch):
    p = Planner(cache_dir=tmp_path)
    p.plan(corridor(), (0, 10), RES)
    bank = p.bank_for(GRID)
    p.plan(corridor(), (0, 10), RES)
    assert p.bank_for(GRID) is bank
    assert len(list(tmp_path.glob("pathbank-*.npy"))) == 1

    def fail(*_a, **_k):
        raise AssertionError("the cached bank should have been loaded")

    monkeypatch.setattr(bank_module, "generate_paths", fail)
    again = Planner(cache_dir=tmp_path).bank_for(GRID)
    assert np.array_equal(again.paths_xy_m, bank.paths_xy_m)
    with pytest.raises(AssertionError, match="cached bank"):
        Planner(cache=False).bank_for(GRID)  # no cache: it builds


def test_default_cache_dir_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("GENIE_CACHE_DIR", str(tmp_path / "c"))
    Planner().plan(corridor(), (0, 10), RES)
    assert len(list((tmp_path / "c").glob("pathbank-*.npy"))) == 1


def test_bank_matches_the_authors_recipe():
    cfg = PlannerConfig()
    paths = bank_module.generate_paths(GRID, cfg)
    n_quadratic = (cfg.top_goals + 2 * cfg.side_goals) * cfg.midpoints_per_goal + 1
    n_turning = 2 * len(cfg.turn_starts_m) * len(cfg.turn_bearings_deg)
    assert 200 < paths.shape[0] <= n_quadratic + n_turning
    authors_only = bank_module.generate_paths(GRID, replace(cfg, turn_starts_m=()))
    assert 200 < authors_only.shape[0] <= n_quadratic
    assert paths.shape[1:] == (101, 2)
    assert np.allclose(paths[:, 0], 0.0)
    assert (np.diff(paths[..., 1], axis=1) > 0).all()
    steps = np.linalg.norm(np.diff(paths, axis=1), axis=2)
    assert np.allclose(steps, steps[:, :1], rtol=0.02)  # equal arc-length spacing
    assert np.array_equal(paths, bank_module.generate_paths(GRID, cfg))  # seeded


# --- strategies (the paper's Table II) ----------------------------------------------------------------
def rough_right_arm() -> np.ndarray:
    m = y_junction(1.5, (-30.0, 30.0), 1.3)
    right = np.zeros_like(m, bool)
    right[:, GRID.cols // 2 + 8 :] = True
    m[right & (m > 0.5)] = 0.6  # drivable but rougher
    return m


def test_no_fusion_beta_trades_cost_against_the_goal():
    m = rough_right_arm()
    goal = far_goal(30)
    cheap = Planner(PlannerConfig(strategy="no_fusion", beta=0.1)).plan(m, goal, RES)
    eager = Planner(PlannerConfig(strategy="no_fusion", beta=10.0)).plan(m, goal, RES)
    assert cheap.path_xy_m[-1, 0] < 0  # low beta: the smooth arm, away from the goal
    assert eager.path_xy_m[-1, 0] > 0  # high beta: toward the goal
    assert cheap.chosen_branch == 0 and len(cheap.branches) == 1 and cheap.clusters == []


def test_kmeans_only_keeps_clusters_unmerged():
    m = corridor(3.0)
    plan = Planner(PlannerConfig(strategy="kmeans_only")).plan(m, (0.0, 30.0), RES)
    fused = Planner().plan(m, (0.0, 30.0), RES)
    assert len(plan.branches) == len(plan.clusters) >= 2  # one wide road split into clusters
    assert len(fused.branches) < len(fused.clusters)  # the fusion merges them back


def test_euclidean_and_angular_selection_differ_as_the_paper_describes():
    m = draw(blank(), [(0, -1.0), (0, 1.0)], 1.4)
    draw(m, [(0, 1.0), (15 * math.sin(math.radians(15)), 1.0 + 15 * math.cos(math.radians(15)))], 1.4)
    draw(m, [(0, 1.0), (15 * math.sin(math.radians(75)), 1.0 + 15 * math.cos(math.radians(75)))], 1.4)
    goal = far_goal(55, 50)
    angular = Planner().plan(m, goal, RES)
    euclid = Planner(PlannerConfig(strategy="euclidean")).plan(m, goal, RES)
    assert math.degrees(angular.branches[angular.chosen_branch].heading_rad) > 45  # leads toward the goal
    assert math.degrees(euclid.branches[euclid.chosen_branch].heading_rad) < 45  # end point nearest it


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="strategy"):
        PlannerConfig(strategy="magic")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="footprint_m"):
        PlannerConfig(footprint_m=0)
    for bad in (dict(max_cluster_paths=0), dict(kmeans_iterations=0), dict(obstacle_cost=0.0), dict(turn_radius_m=0)):
        with pytest.raises(ValueError, match=next(iter(bad))):
            PlannerConfig(**bad)
    assert replace(PlannerConfig(), beta=2.0).beta == 2.0


def test_rejection_uses_the_robots_footprint_not_the_costs():
    """A 0.55 m passage: the 0.6 m cost footprint would close it, the 0.45 m rejection footprint (the
    0.375 m robot plus a margin) lets it through, and the path keeps to its middle."""
    m = draw(blank(GRID), [(0, -1.0), (0, 20.0)], 0.55, grid=GRID)
    assert Planner(PlannerConfig()).plan(m, (0.0, 30.0), RES).ok
    wide = Planner(PlannerConfig(reject_footprint_m=0.6, narrow_footprint_m=0.0)).plan(m, (0.0, 30.0), RES)
    assert wide.status == "no_path"
    path = Planner().plan(m, (0.0, 30.0), RES).path_xy_m
    assert np.abs(path[:, 0]).max() < 0.1


@pytest.mark.parametrize(("gap_m", "narrow"), [(0.42, True), (0.8, False)])
def test_a_gap_too_tight_for_the_full_footprint_is_tried_with_the_narrow_one(planner, gap_m, narrow):
    """A 1.2 m corridor pinched to ``gap_m`` for 0.6 m: the 0.45 m rejection footprint cannot pass 0.42 m,
    the robot (0.375 m wide) can, so the planner scores the bank again with the narrow footprint."""
    m = corridor(1.2)
    box(m, -0.6, -gap_m / 2, 3.0, 3.6, 0.05)
    box(m, gap_m / 2, 0.6, 3.0, 3.6, 0.05)
    plan = planner.plan(m, (0.0, 30.0), RES)
    assert plan.ok and ("narrow footprint" in plan.reason) == narrow, plan.reason
    assert plan.path_xy_m[-1, 1] > 4.0  # through the gap
    full_only = Planner(PlannerConfig(narrow_footprint_m=0.0)).plan(m, (0.0, 30.0), RES)
    assert full_only.ok == (not narrow)
    too_tight = corridor(1.2)
    box(too_tight, -0.6, -0.15, 3.0, 3.6, 0.05)
    box(too_tight, 0.15, 0.6, 3.0, 3.6, 0.05)
    assert planner.plan(too_tight, (0.0, 30.0), RES).status == "no_path"  # 0.3 m: not even the robot
