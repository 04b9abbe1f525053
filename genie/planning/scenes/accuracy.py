"""Scoring a planner's path selection over labelled scenes.

Kept apart from the generators: any planner with a ``plan(traversability, goal_xy_m, resolution_m)``
method can be scored on any list of scenes, random or hand-placed.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from genie.planning.scenes.scene import SyntheticScene

#: Splits nearer than this are where heading-merge at point 30 fuses arms (DESIGN.md, defect 1).
NEAR_SPLIT_M = 2.5


def selection_accuracy(scenes: Sequence[SyntheticScene], planner: Any) -> dict[str, float]:
    """Run any planner with ``plan(traversability, goal_xy_m, resolution_m)`` over scenes and score it.

    Returns counts and rates: ``accuracy`` (share of scenes where :meth:`SyntheticScene.path_is_correct`),
    how the misses split into ``wrong_arm`` / ``off_road`` / ``no_path``, accuracy for splits nearer and
    farther than ``NEAR_SPLIT_M``, and the median of the plans' ``timings_ms["total"]`` where reported.
    """
    n = len(scenes)
    correct = wrong = off_road = no_path = 0
    near = [0, 0]
    far = [0, 0]
    times = []
    for scene in scenes:
        plan = planner.plan(scene.traversability, scene.goal_xy_m, scene.resolution_m)
        path = plan.path_xy_m if plan.status == "ok" else None
        ok = scene.path_is_correct(path)
        correct += ok
        if not ok:
            if path is None or len(path) == 0:
                no_path += 1
            elif scene.path_takes_arm(path) is None:
                off_road += 1
            else:
                wrong += 1
        if scene.split_m is not None:
            bucket = near if scene.split_m <= NEAR_SPLIT_M else far
            bucket[0] += ok
            bucket[1] += 1
        total = getattr(plan, "timings_ms", {}).get("total")
        if total is not None:
            times.append(float(total))
    return {
        "n": n,
        "correct": correct,
        "accuracy": correct / n if n else math.nan,
        "wrong_arm": wrong,
        "off_road": off_road,
        "no_path": no_path,
        "n_near_split": near[1],
        "accuracy_near_split": near[0] / near[1] if near[1] else math.nan,
        "accuracy_far_split": far[0] / far[1] if far[1] else math.nan,
        "median_ms": float(np.median(times)) if times else math.nan,
    }
