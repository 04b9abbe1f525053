"""The :class:`SyntheticScene` container: a traversability raster with the labels that say what it shows.

Every generator returns one, and planner scoring only ever asks it questions (which arm a path takes,
whether it stays on the road), so the judging rules live with the labels rather than with any generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from genie.geometry.grid import GridSpec
from genie.planning.scenes.polylines import _densify

KINDS = ("corridor", "junction", "obstacle", "dead_end")

#: Label of cells that are not drivable (walls, grass, obstacles).
NOT_DRIVABLE = -1
#: Label of the shared part of the road before the split.
TRUNK = 0


@dataclass
class SyntheticScene:
    """A BEV traversability raster with its geometric ground truth."""

    name: str
    traversability: np.ndarray  # (rows, cols) float32 in [0, 1], NaN where unobserved
    resolution_m: float
    goal_xy_m: tuple[float, float]  # (x_right_m, y_forward_m), usually far outside the grid
    kind: str  # one of KINDS
    arm_labels: np.ndarray  # (rows, cols) int16: -1 not drivable, 0 trunk, 1..n arm id
    correct_arm: int | None  # arm toward the goal; None where any drivable route is fine
    arm_bearings_rad: list[float]  # bearing of arm 1..n (index 0 is arm 1)
    split_m: float | None = None  # distance from the robot to the split point along the trunk
    info: dict[str, Any] = field(default_factory=dict)  # generator parameters, for reports and plots

    @property
    def grid(self) -> GridSpec:
        return GridSpec.for_shape(self.traversability.shape, self.resolution_m)

    @property
    def n_arms(self) -> int:
        return len(self.arm_bearings_rad)

    @property
    def goal_bearing_rad(self) -> float:
        return math.atan2(self.goal_xy_m[0], self.goal_xy_m[1])

    @property
    def observed(self) -> np.ndarray:
        return np.isfinite(self.traversability)

    def labels_along(self, path_xy_m: np.ndarray) -> np.ndarray:
        """Ground-truth labels under a path, densified to half a cell so sparse paths are judged fairly.

        Points outside the grid are dropped: nothing is known about them.
        """
        pts = _densify(np.asarray(path_xy_m, dtype=np.float64).reshape(-1, 2), 0.5 * self.resolution_m)
        if len(pts) == 0:
            return np.zeros(0, dtype=np.int16)
        grid = self.grid
        r, c = grid.xy_to_cell(pts[:, 0], pts[:, 1])
        r = np.rint(r).astype(np.int64)
        c = np.rint(c).astype(np.int64)
        inside = (r >= 0) & (r < grid.rows) & (c >= 0) & (c < grid.cols)
        return self.arm_labels[r[inside], c[inside]]

    def path_takes_arm(self, path_xy_m: np.ndarray | None) -> int | None:
        """Which arm a planner path ends up in.

        Trunk points are ignored; among the rest the majority label wins. A path that never leaves the
        trunk, or whose points past the trunk are mostly off-road (ties count as off-road), takes no arm.
        """
        if path_xy_m is None or len(path_xy_m) == 0:
            return None
        labels = self.labels_along(path_xy_m)
        labels = labels[labels != TRUNK]
        if len(labels) == 0:
            return None
        counts = np.bincount(labels.astype(np.int64) + 1)  # index 0 is NOT_DRIVABLE
        winner = int(np.argmax(counts)) - 1
        return None if winner == NOT_DRIVABLE else winner

    def on_road_fraction(self, path_xy_m: np.ndarray | None) -> float:
        """Fraction of a path's in-grid length on drivable ground (0 when nothing is in the grid)."""
        if path_xy_m is None or len(path_xy_m) == 0:
            return 0.0
        labels = self.labels_along(path_xy_m)
        return float(np.mean(labels != NOT_DRIVABLE)) if len(labels) else 0.0

    def path_is_correct(self, path_xy_m: np.ndarray | None, min_on_road: float = 0.95) -> bool:
        """Ground-truth verdict on a planner's output.

        Junctions: the path takes the correct arm. Corridors, obstacles, dead ends: the path stays on
        drivable ground (``min_on_road`` of its in-grid length, which a path through a 0.8 m obstacle
        fails). A dead end has no way through, so "no path" is also correct there — and only there.
        """
        empty = path_xy_m is None or len(path_xy_m) == 0
        if self.correct_arm is not None:
            return not empty and self.path_takes_arm(path_xy_m) == self.correct_arm
        if empty:
            return self.kind == "dead_end"
        return self.on_road_fraction(path_xy_m) >= min_on_road
