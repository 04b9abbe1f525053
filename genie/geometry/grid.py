"""The BEV raster convention shared by the projector and the planner.

Row 0 is the far edge, the robot sits at the centre of the bottom-centre cell
``(rows - 1, cols // 2)``. Metric coordinates are ``(x_right_m, y_forward_m)``
relative to the robot, as in the authors' planner. Keeping this in one place is
what lets a BEV map from :mod:`genie.geometry.bev` feed :mod:`genie.planning` unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Planning horizon of the authors' planner grid (metres ahead of the robot).
DEFAULT_HORIZON_M = 8.0
#: Cells per side of the authors' planner grid.
DEFAULT_CELLS = 240


@dataclass(frozen=True)
class GridSpec:
    """Size and resolution of a robot-centred BEV raster."""

    rows: int = DEFAULT_CELLS
    cols: int = DEFAULT_CELLS
    resolution_m: float = DEFAULT_HORIZON_M / DEFAULT_CELLS

    def __post_init__(self) -> None:
        if self.rows < 2 or self.cols < 2:
            raise ValueError(f"GridSpec rows/cols must be >= 2, got {self.rows}x{self.cols}")
        if not (self.resolution_m > 0 and np.isfinite(self.resolution_m)):
            raise ValueError(f"GridSpec resolution_m must be a positive number, got {self.resolution_m}")

    @classmethod
    def for_shape(cls, shape: tuple[int, ...], resolution_m: float) -> GridSpec:
        return cls(rows=int(shape[0]), cols=int(shape[1]), resolution_m=float(resolution_m))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.rows, self.cols)

    @property
    def robot_cell(self) -> tuple[int, int]:
        return (self.rows - 1, self.cols // 2)

    @property
    def forward_extent_m(self) -> float:
        """Distance from the robot to the centre of the far row."""
        return (self.rows - 1) * self.resolution_m

    def xy_to_cell(self, x_right_m: np.ndarray, y_forward_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Metric coordinates → fractional (row, col); integer values are cell centres."""
        rows = (self.rows - 1) - np.asarray(y_forward_m) / self.resolution_m
        cols = self.cols // 2 + np.asarray(x_right_m) / self.resolution_m
        return rows, cols

    def cell_to_xy(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row, col) → metric ``(x_right_m, y_forward_m)`` of the cell centre."""
        x = (np.asarray(cols) - self.cols // 2) * self.resolution_m
        y = ((self.rows - 1) - np.asarray(rows)) * self.resolution_m
        return x, y

    def contains_xy(self, x_right_m: np.ndarray, y_forward_m: np.ndarray) -> np.ndarray:
        r, c = self.xy_to_cell(x_right_m, y_forward_m)
        return (r > -0.5) & (r < self.rows - 0.5) & (c > -0.5) & (c < self.cols - 0.5)
