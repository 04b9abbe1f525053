"""The planner evaluation: seeded families, real-frame scenes with hand labels, paired statistics."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from genie.planning import Planner
from genie.planning.evaluate import bootstrap_mean, judge, markdown, run_planners, summarise
from genie.planning.scenes import dead_end
from genie.planning.scenes.families import FAMILIES, SPLIT_SEEDS, family_scenes
from genie.planning.scenes.real_frames import LABELS_FILE, read_labels, real_scenes
from genie.planning.scenes.scene import NOT_DRIVABLE
from tests.maps import GRID


def test_a_family_scene_depends_only_on_family_split_and_index():
    a = family_scenes("junctions", 3, "dev")
    b = family_scenes("junctions", 5, "dev")
    for x, y in zip(a, b[:3], strict=True):
        assert np.array_equal(x.traversability, y.traversability, equal_nan=True)
        assert x.goal_xy_m == y.goal_xy_m
    test = family_scenes("junctions", 3, "test")
    assert not any(
        np.array_equal(x.traversability, y.traversability, equal_nan=True) for x, y in zip(a, test, strict=True)
    )
    assert len(set(SPLIT_SEEDS.values())) == len(SPLIT_SEEDS)
    with pytest.raises(ValueError, match="split"):
        family_scenes("junctions", 1, "train")
    with pytest.raises(KeyError, match="unknown scene family"):
        family_scenes("mazes", 1)


def test_every_family_builds_a_plannable_scene():
    p = Planner()
    for family in FAMILIES:
        (s,) = family_scenes(family, 1)
        plan = p.plan(s.traversability, s.goal_xy_m, s.resolution_m)
        assert plan.status in ("ok", "no_path"), family
        assert s.info["family"] == family


def test_speckle_and_half_observed_change_what_they_say():
    (sp,) = family_scenes("speckle", 1)
    (ho,) = family_scenes("half_observed", 1)
    assert sp.info["speckle"] and np.isnan(sp.traversability).any()
    g = ho.grid
    r, c = np.mgrid[0 : g.rows, 0 : g.cols]
    x, y = g.cell_to_xy(r, c)
    assert np.isnan(ho.traversability[np.hypot(x, y) > ho.info["observed_reach_m"] + 0.05]).all()


def test_a_far_dead_end_is_no_path_but_a_goal_before_the_wall_is_reached():
    far = dead_end(GRID, length_m=6.0, width_m=1.2)
    p = Planner()
    plan = p.plan(far.traversability, far.goal_xy_m, far.resolution_m)
    assert plan.status == "no_path" and plan.reason.startswith("dead end")
    assert plan.branches and all(b.dead_end for b in plan.branches)  # still shown
    assert judge(far, plan.status, plan.path_xy_m)
    before = p.plan(far.traversability, (0.0, 4.0), far.resolution_m)
    assert before.ok and before.path_xy_m[-1, 1] > 3.0


def test_paired_differences_say_ahead_only_when_the_interval_excludes_zero():
    hits = {
        "fam": {
            "fusion": [True] * 30,
            "worse": [True] * 10 + [False] * 20,
            "same": [True] * 30,
        }
    }
    s = summarise(hits)
    vs = s["families"]["fam"]["vs_baseline"]
    assert vs["worse"]["verdict"] == "ahead" and vs["worse"]["ci95"][0] > 0
    assert vs["same"]["verdict"] == "tie" and vs["same"]["diff"] == 0
    assert s["families"]["fam"]["accuracy"]["worse"]["mean"] == pytest.approx(1 / 3)
    table = markdown(s, ["fusion", "worse", "same"])
    assert "ahead" in table and "| fam | 30 |" in table
    lo, hi = bootstrap_mean(np.array([0.0, 1.0] * 50))
    assert lo < 0.5 < hi and math.isnan(bootstrap_mean(np.array([]))[0])


def test_run_planners_pairs_scenes_in_order():
    scenes = family_scenes("corridors", 3) + family_scenes("dead_ends_near", 2)
    hits = run_planners({"mixed": scenes}, {"fusion": Planner()})
    assert len(hits["mixed"]["fusion"]) == 5 and all(hits["mixed"]["fusion"])


def test_real_frame_scenes_carry_the_hand_labels(tmp_path):
    from PIL import Image

    root = tmp_path / "frames"
    for d in ("images", "masks"):
        (root / d).mkdir(parents=True)
    h, w = 120, 160
    rgb = np.full((h, w, 3), 120, np.uint8)
    mask = np.zeros((h, w), np.uint8)
    mask[60:, 40:120] = 255  # a road ahead, below the horizon
    Image.fromarray(rgb).save(root / "images" / "f1.jpg")
    Image.fromarray(mask).save(root / "masks" / "f1.png")
    meta = {"id": "f1", "source": "test_cam", "camera_geometry": {"height_m": 0.6, "pitch_deg": 10, "hfov_deg": 70}}
    (root / "metadata.jsonl").write_text(json.dumps(meta) + "\n")
    labels = {
        "frames": {
            "f1": {
                "kind": "junction",
                "arms": [{"name": "left", "polygon_m": [[-4, 1], [0, 1], [0, 8], [-4, 8]]},
                         {"name": "right", "polygon_m": [[0, 1], [4, 1], [4, 8], [0, 8]]}],
                "goals": [{"bearing_deg": -30, "arm": "left"}, {"bearing_deg": 0, "arm": None}],
            }
        }
    }  # fmt: skip
    (root / LABELS_FILE).write_text(json.dumps(labels))
    scenes = real_scenes(root)
    assert [s.correct_arm for s in scenes] == [1, None]
    s = scenes[0]
    assert s.info["family"] == "real:test_cam" and s.goal_xy_m[0] < 0
    assert np.isnan(s.traversability).any() and np.nanmax(s.traversability) == pytest.approx(1.0)
    assert {1, 2} <= set(np.unique(s.arm_labels)) and NOT_DRIVABLE in s.arm_labels
    labels["frames"]["f1"]["goals"][0]["arm"] = "middle"
    (root / LABELS_FILE).write_text(json.dumps(labels))
    with pytest.raises(ValueError, match="names arm 'middle'"):
        read_labels(root)


def test_the_shipped_real_frame_labels_build():
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "data" / "real_frames"
    labels = read_labels(root)
    assert len(labels) >= 60 and sum(lab.kind == "junction" for lab in labels.values()) >= 6
    scenes = real_scenes(root, ids=["dhcn_0207"])
    assert len(scenes) == 2 and {s.correct_arm for s in scenes} == {1, 2}


def test_the_authors_code_is_loaded_from_a_checkout_and_its_bank_sampled_once(tmp_path, monkeypatch):
    import sys

    from genie.bench.authors import AuthorsPlanner, load_authors_code

    with pytest.raises(FileNotFoundError, match="no genie_path_planner"):
        load_authors_code(tmp_path)
    pkg = tmp_path / "genie_path_planner"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(
        "from dataclasses import dataclass\n"
        "@dataclass\nclass PlannerConfig:\n    use_clustering: bool = False\n    grid_size: int = 240\n"
        "    num_goals: int = 30\n    num_mid_points_per_goal: int = 20\n    path_num_samples: int = 100\n"
        "    include_random_goals: bool = True\n    random_seed: int = 42\n"
    )
    (pkg / "path_sampling.py").write_text(
        "import numpy as np\nCALLS = []\n"
        "def sample_paths_polynomial(**kw):\n    CALLS.append(kw)\n    return [np.zeros((101, 2))]\n"
    )
    (pkg / "planner.py").write_text(
        "import numpy as np\nfrom types import SimpleNamespace\nSEEN = []\n"
        "def plan_on_bev(bev, obs, gx, gy, res, cfg, candidate_path_bank=None):\n"
        "    SEEN.append((cfg.use_clustering, candidate_path_bank is not None))\n"
        "    ok = gy > 0\n"
        "    return SimpleNamespace(metadata={'status': 'ok' if ok else 'no_valid_paths_after_filtering'},\n"
        "                           final_path_xy_m=np.array([[0.0, 0.0], [gx, gy]]) if ok else np.empty((0, 2)))\n"
    )
    monkeypatch.setattr(sys, "path", list(sys.path))
    for name in [m for m in sys.modules if m.startswith("genie_path_planner")]:
        monkeypatch.delitem(sys.modules, name)
    mod = load_authors_code(tmp_path)
    p = AuthorsPlanner(mod)
    trav = np.ones((20, 20), np.float32)
    assert p.plan(trav, (1.0, 3.0), 0.1).status == "ok"
    assert p.plan(trav, (1.0, -3.0), 0.1).status == "no_path"
    assert len(sys.modules["genie_path_planner.path_sampling"].CALLS) == 1  # sampled once, reused
    assert sys.modules["genie_path_planner.planner"].SEEN == [(True, True), (True, True)]
    for name in [m for m in sys.modules if m.startswith("genie_path_planner")]:
        monkeypatch.delitem(sys.modules, name)
