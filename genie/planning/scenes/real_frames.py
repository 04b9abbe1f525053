"""Planner scenes from real camera frames: a frame's ground mask seen from above, with hand-drawn arms.

A frame of the real-frame set (``data/real_frames``) has a reachable-ground mask and the camera that took
it (``camera_geometry``: height, pitch, field of view, estimated per source). Projecting the mask with that
camera gives the map a robot at that spot would plan on: observed only inside the camera's wedge, nothing
behind or beside it, the far field thin and coarse. What a planner should do there is not in the mask,
so a person draws it: ``bev_labels.json`` beside the frames names, per frame, the arms (polygons in the
planner frame, metres) and the goals (a bearing and the arm that leads to it). Cells of the drivable
mask inside an arm's polygon carry that arm's id; the rest of the drivable ground is the trunk.

The traversability handed to the planner is either the label (``source="label"``) or a perception
model's output on the same frame (``source="ground"``, ``"classical"``, ...), projected the same way —
real speckle and holes, judged against the same hand labels.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from genie.geometry.bev import BevProjector
from genie.geometry.grid import GridSpec
from genie.perception.data import Sample, read_ignore, read_mask, read_rgb, scan
from genie.perception.frame_geometry import frame_camera
from genie.planning.scenes.scene import NOT_DRIVABLE, TRUNK, SyntheticScene

LABELS_FILE = "bev_labels.json"
#: the navigator's planning grid (8 m × 8 m at 6.7 cm)
NAVIGATOR_GRID = GridSpec(120, 120, 8.0 / 120)
#: goals sit this far away along their bearing (far outside the window, as GPS checkpoints are)
GOAL_DISTANCE_M = 40.0
#: a projected cell counts as drivable ground in the label when at least this share of it is
DRIVABLE_AT = 0.5


@dataclass(frozen=True)
class ArmLabel:
    """One way to go, drawn by hand: a polygon in the planner frame (x_right_m, y_forward_m)."""

    name: str
    polygon_m: np.ndarray  #: (V, 2)


@dataclass(frozen=True)
class GoalLabel:
    bearing_deg: float  #: 0 straight ahead, positive to the right
    arm: str | None  #: the arm that leads toward it; None: any drivable way is right


@dataclass(frozen=True)
class FrameLabel:
    frame_id: str
    kind: str  #: corridor, junction, dead_end, obstacle (the scene kinds)
    arms: tuple[ArmLabel, ...]
    goals: tuple[GoalLabel, ...]
    note: str = ""


def read_labels(root: str | Path) -> dict[str, FrameLabel]:
    """The hand labels of a real-frame folder, checked: every goal names a drawn arm."""
    path = Path(root) / LABELS_FILE
    raw = json.loads(path.read_text())
    out: dict[str, FrameLabel] = {}
    for frame_id, rec in raw.get("frames", {}).items():
        arms = tuple(
            ArmLabel(str(a["name"]), np.asarray(a["polygon_m"], dtype=np.float64)) for a in rec.get("arms", [])
        )
        names = {a.name for a in arms}
        goals = []
        for g in rec.get("goals", []):
            arm = g.get("arm")
            if arm is not None and arm not in names:
                raise ValueError(f"{path}: {frame_id}: goal names arm {arm!r}, drawn arms are {sorted(names)}")
            goals.append(GoalLabel(float(g["bearing_deg"]), None if arm is None else str(arm)))
        for a in arms:
            if a.polygon_m.ndim != 2 or a.polygon_m.shape[1] != 2 or len(a.polygon_m) < 3:
                raise ValueError(f"{path}: {frame_id}: arm {a.name!r} needs a polygon of 3+ [x, y] points")
        out[frame_id] = FrameLabel(frame_id, str(rec["kind"]), arms, tuple(goals), str(rec.get("note", "")))
    return out


def frame_projector(sample: Sample, shape: tuple[int, int], grid: GridSpec) -> BevProjector:
    cam = frame_camera(sample.meta, shape[1], shape[0])
    if cam is None:
        raise ValueError(f"{sample.id}: its metadata gives no camera (camera_geometry or profile)")
    return BevProjector(cam[0], cam[1], grid)


def label_bev(sample: Sample, grid: GridSpec = NAVIGATOR_GRID) -> np.ndarray:
    """The frame's ground mask from above: 1 drivable, 0 not, NaN unobserved or left undecided (ignore)."""
    mask = read_mask(sample.mask).astype(np.float32)
    ignore = read_ignore(sample, mask.shape)
    if ignore is not None:
        mask[ignore] = np.nan
    return frame_projector(sample, mask.shape, grid).project(mask).values


def model_bev(
    sample: Sample, predict: Callable[[np.ndarray], np.ndarray], grid: GridSpec = NAVIGATOR_GRID
) -> np.ndarray:
    """A perception model's traversability on the frame (``predict(rgb) -> HxW``), from above."""
    rgb = read_rgb(sample.image)
    trav = np.asarray(predict(rgb), dtype=np.float32)
    if trav.shape != rgb.shape[:2]:
        trav = cv2.resize(trav, (rgb.shape[1], rgb.shape[0]), interpolation=cv2.INTER_LINEAR)
    return frame_projector(sample, trav.shape, grid).project(trav).values


def arm_raster(label: FrameLabel, truth: np.ndarray, grid: GridSpec) -> np.ndarray:
    """(rows, cols) int16 from the label's BEV: NOT_DRIVABLE where it says not drivable, the arm's id
    (1..n) on drivable ground inside the arm's polygon, TRUNK on the rest of the drivable ground and
    where the label says nothing (outside the camera's view, ignored pixels): unknown is not wrong."""
    drivable = np.nan_to_num(truth, nan=0.0) >= DRIVABLE_AT
    out = np.where(drivable | ~np.isfinite(truth), TRUNK, NOT_DRIVABLE).astype(np.int16)
    for i, arm in enumerate(label.arms, start=1):
        r, c = grid.xy_to_cell(arm.polygon_m[:, 0], arm.polygon_m[:, 1])
        poly = np.round(np.stack([c, r], axis=1)).astype(np.int32)
        inside = np.zeros(drivable.shape, np.uint8)
        cv2.fillPoly(inside, [poly], 1)
        out[(inside > 0) & drivable] = i
    return out


def arm_bearing(arm: ArmLabel) -> float:
    """Bearing of an arm's centroid from the robot (for montages)."""
    cx, cy = arm.polygon_m.mean(axis=0)
    return math.atan2(cx, cy)


def real_scenes(
    root: str | Path,
    grid: GridSpec = NAVIGATOR_GRID,
    source: str = "label",
    predictor: Callable[[Sample], Callable[[np.ndarray], np.ndarray]] | None = None,
    ids: Sequence[str] | None = None,
) -> list[SyntheticScene]:
    """One scene per labelled (frame, goal): the map from ``source`` and the arms from the hand labels.

    ``source="label"`` plans on the label itself; any other source needs ``predictor``, which gives the
    model's ``predict`` for a frame (a model may need the frame's camera, e.g. for its horizon). The
    drivable ground the arms are cut from is always the label's, so a model's map is judged by where
    the robot could really go.
    """
    samples = scan(root)
    labels = read_labels(root)
    scenes = []
    for frame_id, label in sorted(labels.items()):
        if ids is not None and frame_id not in ids:
            continue
        if frame_id not in samples:
            raise KeyError(f"{LABELS_FILE} labels {frame_id!r}, which is not a frame of {root}")
        sample = samples[frame_id]
        truth = label_bev(sample, grid)
        if source == "label":
            trav = truth
        elif predictor is not None:
            trav = model_bev(sample, predictor(sample), grid)
        else:
            raise ValueError(f"source {source!r} needs a predictor")
        arms = arm_raster(label, truth, grid)
        names = [a.name for a in label.arms]
        for k, goal in enumerate(label.goals):
            b = math.radians(goal.bearing_deg)
            scenes.append(
                SyntheticScene(
                    name=f"{frame_id}/g{k}",
                    traversability=trav,
                    resolution_m=grid.resolution_m,
                    goal_xy_m=(GOAL_DISTANCE_M * math.sin(b), GOAL_DISTANCE_M * math.cos(b)),
                    kind=label.kind,
                    arm_labels=arms,
                    correct_arm=None if goal.arm is None else names.index(goal.arm) + 1,
                    arm_bearings_rad=[arm_bearing(a) for a in label.arms],
                    info=_info(sample, source),
                )
            )
    return scenes


def _info(sample: Sample, source: str) -> dict[str, Any]:
    return {
        "frame": sample.id,
        "source": str(sample.meta.get("source", "unknown")),
        "map_source": source,
        "family": f"real:{sample.meta.get('source', 'unknown')}",
    }
