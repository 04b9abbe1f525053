"""The collision guard: the BEV's near-front box under the footprint's path must read traversable.

It works on every new BEV, before planning, and a tripped guard stops a forward drive at once. Also
here: the BEV cells too far ahead for the camera's height to judge, left unobserved.
"""

from __future__ import annotations

import numpy as np

from genie.geometry.grid import GridSpec
from genie.geometry.robots import RobotProfile
from genie.navigation.config import GuardConfig


class CollisionGuard:
    def __init__(self, grid: GridSpec, profile: RobotProfile, cfg: GuardConfig) -> None:
        self.cfg = cfg
        rr, cc = np.mgrid[0 : grid.rows, 0 : grid.cols]
        xr, yf = grid.cell_to_xy(rr, cc)
        half = profile.footprint_width_m / 2 + cfg.margin_m
        front = profile.footprint_length_m / 2
        self.box = (np.abs(xr) <= half) & (yf >= 0.0) & (yf <= front + cfg.distance_m - cfg.near_edge_trim_m)
        self.active = False  #: tripped on the last BEV

    def blocked(self, bev: np.ndarray) -> bool:
        """Does this BEV (NaN = unobserved) block the box?"""
        vals = bev[self.box]
        vals = vals[np.isfinite(vals)]
        if vals.size < self.cfg.min_cells:
            return False
        return float(np.mean(vals < self.cfg.threshold)) > self.cfg.blocked_fraction


def beyond_view_cells(grid: GridSpec, profile: RobotProfile, far_view_heights: float | None) -> np.ndarray | None:
    """BEV cells farther ahead of the camera than ``far_view_heights`` camera heights (None when none are)."""
    if far_view_heights is None:
        return None
    _xr, yf = grid.cell_to_xy(*np.mgrid[0 : grid.rows, 0 : grid.cols])
    far = yf - profile.mount.x_m > far_view_heights * profile.mount.height_m
    return far if far.any() else None
