"""Synthetic BEV scenes: labels match geometry, path judging works, the evaluation set is sound."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from genie.geometry.grid import GridSpec
from genie.planning import scenes as syn

GRID = GridSpec()


def cell(scene: syn.SyntheticScene, x: float, y: float) -> tuple[int, int]:
    r, c = scene.grid.xy_to_cell(x, y)
    return int(round(float(r))), int(round(float(c)))


def label_at(scene: syn.SyntheticScene, x: float, y: float) -> int:
    return int(scene.arm_labels[cell(scene, x, y)])


def trav_at(scene: syn.SyntheticScene, x: float, y: float) -> float:
    return float(scene.traversability[cell(scene, x, y)])


def along(origin: tuple[float, float], bearing: float, dist: float) -> tuple[float, float]:
    return origin[0] + dist * math.sin(bearing), origin[1] + dist * math.cos(bearing)


def straight_path(*pts: tuple[float, float]) -> np.ndarray:
    return np.array(pts, dtype=float)


def test_scene_arrays_have_the_documented_types() -> None:
    s = syn.y_junction(rng=np.random.default_rng(0))
    assert s.traversability.dtype == np.float32 and s.traversability.shape == GRID.shape
    assert s.arm_labels.dtype == np.int16 and s.arm_labels.shape == GRID.shape
    assert s.resolution_m == GRID.resolution_m
    finite = s.traversability[np.isfinite(s.traversability)]
    assert finite.min() >= 0.0 and finite.max() <= 1.0
    assert set(np.unique(s.arm_labels)) <= {-1, 0, 1, 2}


def test_corridor_geometry() -> None:
    s = syn.corridor(width_m=1.2)
    assert s.kind == "corridor" and s.correct_arm is None and s.arm_bearings_rad == []
    assert label_at(s, 0.0, 3.0) == syn.TRUNK
    assert trav_at(s, 0.0, 3.0) == pytest.approx(0.9, abs=0.01)
    assert label_at(s, 2.0, 3.0) == syn.NOT_DRIVABLE
    assert label_at(s, -2.0, 3.0) == syn.NOT_DRIVABLE
    assert trav_at(s, -2.0, 3.0) == pytest.approx(0.05, abs=0.01)
    assert label_at(s, 0.55, 5.0) == syn.TRUNK and label_at(s, 0.65, 5.0) == syn.NOT_DRIVABLE
    assert set(np.unique(s.arm_labels)) == {-1, 0}
    assert s.goal_xy_m == pytest.approx((0.0, 30.0))


def test_corridor_follows_its_bearing() -> None:
    s = syn.corridor(width_m=1.0, bearing_rad=0.3)
    assert label_at(s, *along((0, 0), 0.3, 4.0)) == syn.TRUNK
    assert label_at(s, 0.0, 4.0) == syn.NOT_DRIVABLE  # 1.2 m off the slanted centreline
    assert s.goal_bearing_rad == pytest.approx(0.3)


def test_y_junction_arms_lie_on_the_side_of_their_bearing() -> None:
    s = syn.y_junction(split_m=3.0, arm_bearings_rad=(-0.5, 0.5), arm_width_m=1.0, goal_arm=1)
    x, y = GRID.cell_to_xy(*np.indices(GRID.shape))
    assert np.all(x[s.arm_labels == 1] < 0.5) and np.all(x[s.arm_labels == 2] > -0.5)
    beyond = y > 3.6  # past the split blob, the arms are fully apart
    assert np.all(x[(s.arm_labels == 1) & beyond] <= 0) and np.all(x[(s.arm_labels == 2) & beyond] >= 0)
    assert label_at(s, 0.0, 1.5) == syn.TRUNK
    assert label_at(s, *along((0, 3.0), -0.5, 2.5)) == 1
    assert label_at(s, *along((0, 3.0), 0.5, 2.5)) == 2
    assert label_at(s, 0.0, 6.0) == syn.NOT_DRIVABLE  # the wedge between the arms
    assert s.arm_bearings_rad == pytest.approx([-0.5, 0.5])
    assert s.correct_arm == 1 and s.goal_bearing_rad < 0
    assert np.hypot(*s.goal_xy_m) > 25.0


def test_t_junction() -> None:
    s = syn.t_junction(split_m=3.0, arm_width_m=1.0, goal_arm=2)
    x, _ = GRID.cell_to_xy(*np.indices(GRID.shape))
    assert np.all(x[s.arm_labels == 1] < 0.5) and np.all(x[s.arm_labels == 2] > -0.5)
    assert label_at(s, -2.5, 3.0) == 1 and label_at(s, 2.5, 3.0) == 2
    assert label_at(s, 0.0, 4.5) == syn.NOT_DRIVABLE  # no road straight on
    assert s.arm_bearings_rad == pytest.approx([-math.pi / 2, math.pi / 2])
    assert s.goal_xy_m[0] > 25.0


def test_multi_way_labels_each_arm_along_its_bearing() -> None:
    s = syn.multi_way(n_arms=4, split_m=2.0)
    assert s.n_arms == 4
    assert np.all(np.diff(s.arm_bearings_rad) > 0)  # numbered left to right
    for arm, b in enumerate(s.arm_bearings_rad, start=1):
        assert label_at(s, *along((0, 2.0), b, 2.5)) == arm
    assert set(np.unique(s.arm_labels)) == {-1, 0, 1, 2, 3, 4}


def test_dead_end_has_nothing_drivable_beyond_its_end() -> None:
    s = syn.dead_end(length_m=3.0, width_m=1.2)
    _, y = GRID.cell_to_xy(*np.indices(GRID.shape))
    assert not np.any(s.arm_labels[y > 3.0 + 1e-9] >= 0)
    assert label_at(s, 0.0, 2.9) == syn.TRUNK and label_at(s, 0.5, 2.9) == syn.TRUNK
    assert s.correct_arm is None


def test_obstacle_ahead() -> None:
    s = syn.obstacle_ahead(obstacle_m=2.0, size_m=0.8, corridor_width_m=2.5)
    assert label_at(s, 0.0, 2.0) == syn.NOT_DRIVABLE
    assert label_at(s, 0.3, 2.3) == syn.NOT_DRIVABLE
    assert label_at(s, -0.8, 2.0) == 1 and label_at(s, 0.8, 2.0) == 2
    assert label_at(s, 0.0, 1.0) == syn.TRUNK and label_at(s, 0.0, 3.0) == syn.TRUNK
    through = straight_path((0, 0), (0, 7.5))
    around = straight_path((0, 0), (0, 1.0), (0.8, 1.5), (0.8, 2.5), (0, 3.0), (0, 7.5))
    assert not s.path_is_correct(through)
    assert s.path_is_correct(around)
    assert s.path_takes_arm(around) == 2


def test_unobserved_wedge_and_blind_strip_are_nan() -> None:
    s = syn.corridor(width_m=1.2, fov_deg=120.0, blind_m=0.4)
    assert math.isnan(trav_at(s, *along((0, 0), math.radians(70), 3.0)))  # outside ±60°
    assert math.isnan(trav_at(s, -3.9, 1.0))
    assert math.isnan(trav_at(s, 0.0, 0.2))  # blind strip in front of the bumper
    assert math.isfinite(trav_at(s, 0.0, 0.6))
    assert math.isfinite(trav_at(s, *along((0, 0), math.radians(55), 3.0)))
    # The labels are ground truth, independent of what the camera saw.
    assert label_at(s, 0.0, 0.2) == syn.TRUNK
    clear = syn.corridor(fov_deg=None, blind_m=0.0)
    assert np.all(np.isfinite(clear.traversability))


def test_noisy_rendering_looks_like_a_segmentation() -> None:
    s = syn.y_junction(rng=np.random.default_rng(3), fov_deg=None, blind_m=0.0)
    t = s.traversability
    # Away from the edges: drivable 0.7–1.0, background 0–0.2; soft values only near edges.
    drivable = s.arm_labels >= 0

    k = np.ones((9, 9), np.uint8)  # 4 cells = 0.13 m from the edge, beyond the widest soft edge
    inner = cv2.erode(drivable.astype(np.uint8), k).astype(bool)
    outer = cv2.erode((~drivable).astype(np.uint8), k).astype(bool)
    assert t[inner].min() >= 0.7 and t[inner].max() <= 1.0
    assert t[outer].min() >= 0.0 and t[outer].max() <= 0.2
    assert t[inner].std() > 0.01  # not flat: there is texture noise
    edge = ~inner & ~outer
    assert np.any((t[edge] > 0.25) & (t[edge] < 0.65))  # soft edges


def test_path_takes_arm_on_hand_made_paths() -> None:
    s = syn.multi_way(n_arms=3, split_m=2.5, goal_arm=3)
    split = (0.0, 2.5)
    for arm, b in enumerate(s.arm_bearings_rad, start=1):
        # Two-point segments are densified, so sparse hand-made paths are judged fairly.
        path = straight_path((0, 0), split, along(split, b, 4.0))
        assert s.path_takes_arm(path) == arm
        assert s.path_is_correct(path) == (arm == 3)
    assert s.path_takes_arm(straight_path((0, 0), (0, 2.0))) is None  # stays in the trunk
    assert s.path_takes_arm(straight_path((0, 0), (3.5, 0.5))) is None  # off-road
    assert s.path_takes_arm(None) is None
    assert not s.path_is_correct(None)
    # A path that leaves the grid early is judged on its in-grid part only.
    far = straight_path((0, 0), split, along(split, s.arm_bearings_rad[0], 40.0))
    assert s.path_takes_arm(far) == 1


def test_path_is_correct_for_corridor_and_dead_end() -> None:
    c = syn.corridor(width_m=1.2)
    assert c.path_is_correct(straight_path((0, 0), (0, 7.9)))
    assert not c.path_is_correct(straight_path((0, 0), (2.0, 7.9)))
    assert not c.path_is_correct(None)
    d = syn.dead_end(length_m=3.0)
    assert d.path_is_correct(None)  # no way through: "no path" is the right answer
    assert d.path_is_correct(straight_path((0, 0), (0, 2.8)))
    assert not d.path_is_correct(straight_path((0, 0), (0, 7.9)))


def test_generators_validate_arguments() -> None:
    with pytest.raises(ValueError, match="goal_arm"):
        syn.y_junction(goal_arm=3)
    with pytest.raises(ValueError, match="size_m"):
        syn.obstacle_ahead(size_m=3.0, corridor_width_m=2.5)
    with pytest.raises(ValueError, match="arms"):
        syn.y_junction(arm_bearings_rad=(0.0,))


def test_generators_respect_a_custom_grid() -> None:
    grid = GridSpec(rows=134, cols=134, resolution_m=0.03)
    s = syn.y_junction(grid, split_m=1.5, arm_bearings_rad=(-0.6, 0.6))
    assert s.traversability.shape == (134, 134) and s.resolution_m == 0.03
    assert label_at(s, *along((0, 1.5), 0.6, 1.5)) == 2


@pytest.fixture(scope="module")
def eval_scenes() -> list[syn.SyntheticScene]:
    return syn.evaluation_set(40, seed=11)


def test_evaluation_set_is_reproducible_and_extends(eval_scenes: list[syn.SyntheticScene]) -> None:
    again = syn.evaluation_set(10, seed=11)
    for a, b in zip(again, eval_scenes[:10], strict=True):
        assert a.name == b.name
        assert np.array_equal(a.traversability, b.traversability, equal_nan=True)
        assert np.array_equal(a.arm_labels, b.arm_labels)
        assert a.goal_xy_m == b.goal_xy_m and a.correct_arm == b.correct_arm
    other = syn.evaluation_set(3, seed=12)
    assert not np.array_equal(other[0].arm_labels, eval_scenes[0].arm_labels)


def test_evaluation_set_is_varied(eval_scenes: list[syn.SyntheticScene]) -> None:
    assert all(s.kind == "junction" for s in eval_scenes)
    arms = [s.n_arms for s in eval_scenes]
    assert set(arms) == {2, 3, 4}
    splits = np.array([s.split_m for s in eval_scenes])
    assert splits.min() >= 1.0 and splits.max() <= 5.0
    assert np.mean(splits <= 2.5) >= 0.3  # the heading-merge failure range is well represented
    assert np.mean(splits > 2.5) >= 0.3
    widths = np.concatenate([s.info["arm_widths_m"] for s in eval_scenes])
    assert widths.min() >= 0.7 and widths.max() <= 1.6 and widths.std() > 0.15
    assert any(any(k != 0 for k in s.info["curvatures"]) for s in eval_scenes)
    assert sum(s.info["n_obstacles"] for s in eval_scenes) > 0
    assert len({s.correct_arm for s in eval_scenes}) >= 3
    dists = np.array([np.hypot(*s.goal_xy_m) for s in eval_scenes])
    assert dists.min() > 12.0 and dists.max() < 86.0


def test_evaluation_scenes_have_sound_ground_truth(eval_scenes: list[syn.SyntheticScene]) -> None:
    for s in eval_scenes:
        b = np.degrees(s.arm_bearings_rad)
        assert np.all(np.abs(b) <= 80.0 + 1e-6), s.name
        assert np.all(np.diff(b) >= 30.0 - 1e-6), s.name
        assert set(np.unique(s.arm_labels)) == {-1, 0, *range(1, s.n_arms + 1)}, s.name
        # The goal is nearer the correct arm than any other by >= 10 deg, seen from the robot.
        gaps = [abs(math.remainder(s.goal_bearing_rad - a, 2 * math.pi)) for a in s.arm_bearings_rad]
        own = gaps[s.correct_arm - 1]
        others = min(g for i, g in enumerate(gaps) if i != s.correct_arm - 1)
        assert others - own >= math.radians(10.0) - 1e-9, s.name
        assert own <= math.radians(20.0) + 0.2, s.name
        # Unobserved regions exist: the FOV wedge and the blind strip in front of the robot.
        assert np.isnan(s.traversability).mean() > 0.05, s.name
        assert math.isnan(trav_at(s, 0.0, 0.1))


def test_straight_paths_along_each_evaluation_arm(eval_scenes: list[syn.SyntheticScene]) -> None:
    for s in eval_scenes:
        split = s.info["split_xy_m"]
        for arm, b in enumerate(s.arm_bearings_rad, start=1):
            path = straight_path((0, 0), split, along(split, b, syn.ARM_BEARING_CHORD_M))
            assert s.path_takes_arm(path) == arm, (s.name, arm)


def test_sensitivity_knobs_keep_the_draws() -> None:
    a = syn.evaluation_set(3, seed=5)
    b = syn.evaluation_set(3, seed=5, unobserved=False, width_range_m=(1.6, 3.0))
    for sa, sb in zip(a, b, strict=True):
        assert np.all(np.isfinite(sb.traversability))
        assert sa.correct_arm == sb.correct_arm and sa.arm_bearings_rad == pytest.approx(sb.arm_bearings_rad)
        assert min(sb.info["arm_widths_m"]) >= 1.6


def test_montage_is_written(tmp_path) -> None:
    scenes = [syn.corridor(), syn.y_junction(rng=np.random.default_rng(1)), syn.dead_end()]
    out = syn.save_montage(scenes, tmp_path / "m.png", paths_xy_m=[None, straight_path((0, 0), (0, 5)), None])
    assert out.exists() and out.stat().st_size > 10_000
