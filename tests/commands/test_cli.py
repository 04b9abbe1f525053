"""The genie command line: help, demo and bench end to end (through genie.cli.main)."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from genie.cli import COMMANDS, main


def test_help_lists_every_command():
    out = subprocess.run([sys.executable, "-m", "genie.cli", "--help"], capture_output=True, text=True, check=True)
    for name in COMMANDS:
        assert name in out.stdout


def test_no_command_prints_help_and_fails(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_demo_writes_a_picture_of_every_stage(tmp_path, capsys):
    out = tmp_path / "demo.png"
    assert main(["demo", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "plan       ok" in text and str(out) in text
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] >= 512 and img.shape[1] >= 1000
    # the chosen path (pure red in BGR 40,40,235) is drawn into both panels
    red = np.abs(img.astype(int) - [40, 40, 235]).sum(axis=2) < 40
    assert red[:, : img.shape[1] // 2].sum() > 200 and red[:, img.shape[1] // 2 :].sum() > 200


def test_demo_rejects_mismatched_logits(tmp_path):
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros((10, 10), np.float32))
    with pytest.raises(SystemExit, match="does not match"):
        main(["demo", "--logits", str(bad), "--out", str(tmp_path / "x.png")])


@pytest.mark.slow
def test_bench_planner_and_bev_write_json_and_png(tmp_path, capsys):
    assert main(["bench", "planner", "--maps", "6", "--repeats", "1", "--out", str(tmp_path)]) == 0
    assert main(["bench", "bev", "--repeats", "1", "--out", str(tmp_path)]) == 0
    planner = json.loads((tmp_path / "bench_planner.json").read_text())
    assert set(planner["accuracy"]) >= {"fusion", "no_fusion", "kmeans_only", "euclidean", "reference_authors"}
    assert all(0.0 <= v <= 1.0 for v in planner["accuracy"].values())
    assert planner["plan_ms"]["ours_default_bank"]["median_ms"] > 0
    assert planner["bank_paths"]["ours"] > planner["bank_paths"]["reference"] > 200
    bev = json.loads((tmp_path / "bench_bev.json").read_text())
    assert all(c["speedup_median"] > 1 for c in bev["cases"].values())
    assert (tmp_path / "bench_planner.png").stat().st_size > 1000
    assert "median ms" in capsys.readouterr().out


def test_eval_planner_writes_accuracy_with_intervals_and_paired_differences(tmp_path, capsys):
    out = tmp_path / "out"
    args = ["eval", "planner", "--map-families", "corridors", "dead_ends_far", "--maps", "3", "--planners",
            "fusion", "kmeans_only", "--real", str(tmp_path / "none"), "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    result = json.loads((out / "eval_planner_dev.json").read_text())
    assert result["split"] == "dev" and set(result["summary"]["families"]) == {"corridors", "dead_ends_far"}
    far = result["summary"]["families"]["dead_ends_far"]
    assert far["accuracy"]["fusion"]["mean"] == 1.0  # recognised: no path
    assert far["vs_baseline"]["kmeans_only"]["diff"] > 0
    assert (out / "eval_planner_dev.md").read_text().startswith("| family | n | fusion | kmeans_only |")
    assert (out / "eval_planner_dev.png").stat().st_size > 1000
    with pytest.raises(SystemExit, match=r"dev \(tuning\) or test"):
        main([*args[:2], "--split", "train", *args[2:]])
