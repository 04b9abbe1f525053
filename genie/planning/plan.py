"""What one planning cycle returns: the chosen path and every stage that led to it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from genie.planning.bank import bearing_rad

#: a goal nearer than this to the robot counts as reached ("here"): no direction to drive in
ARRIVED_M = 0.3


@dataclass
class Branch:
    """One route option: a set of bank paths and the path fused from them."""

    members: np.ndarray  #: bank indices of the paths in this branch
    path_xy_m: np.ndarray  #: (P, 2) fused path (top-K weighted mean, or the best path on fallback)
    best_index: int  #: bank index of the cheapest member
    heading_rad: float  #: where the branch leads (bearing of its last part)
    cost: float  #: cost of path_xy_m on the current map
    fused: bool  #: False when the mean was unsafe or worse than its inputs and the best path is used
    observed_fraction: float = 1.0  #: share of path_xy_m's points on observed cells
    reach: float = 1.0  #: share of the bank path its farthest-reaching member keeps free (1 = to the edge)
    farthest_index: int = -1  #: bank index of the member that stays free the longest
    dead_end: bool = False  #: even its farthest path is stopped by something across the way
    score: float = math.nan  #: selection score under the active strategy (lower is better)


@dataclass
class Plan:
    status: str  #: "ok" or "no_path"
    reason: str
    strategy: str
    path_xy_m: np.ndarray | None  #: (P, 2) (x_right_m, y_forward_m), robot at (0, 0)
    goal_xy_m: tuple[float, float]
    goal_bearing_rad: float  #: 0 ahead, + right
    goal_distance_m: float
    #: +1 turn left / -1 turn right in place before following the path (goal beside or behind), 0 no
    turn_in_place: int
    candidates_xy_m: np.ndarray  #: (N, P, 2) the whole bank
    path_costs: np.ndarray  #: (N,) cost of every candidate, inf where rejected
    free_points: np.ndarray  #: (N,) leading points of each candidate that are free (cut there)
    survivors: np.ndarray  #: bank indices of the paths not rejected
    cluster_labels: np.ndarray  #: k-means label of every survivor
    clusters: list[Branch]  #: k-means clusters before merging
    branches: list[Branch]  #: fused branches (after merging)
    chosen_branch: int | None  #: index into branches (None for no_fusion / no_path)
    resolution_m: float
    timings_ms: dict[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def free_candidates(self, max_paths: int) -> list[np.ndarray]:
        """Up to ``max_paths`` surviving candidates, evenly sampled, each cut where it stops being free (at
        least two points): what viewers draw of the bank."""
        survivors = np.asarray(self.survivors, int)
        if not len(survivors):
            return []
        pick = survivors[np.linspace(0, len(survivors) - 1, min(max_paths, len(survivors))).astype(int)]
        return [self.candidates_xy_m[i][: max(2, int(self.free_points[i]))] for i in pick]

    @property
    def goal_relation(self) -> str:
        """ "here", "ahead", "left", "right" or "behind" — what control should do before driving."""
        if self.goal_distance_m < ARRIVED_M:
            return "here"
        b = self.goal_bearing_rad
        if abs(b) > math.radians(135):
            return "behind"
        if self.turn_in_place:
            return "left" if self.turn_in_place > 0 else "right"
        return "ahead"

    def heading_at(self, distance_m: float) -> float:
        """Bearing from the robot to the path point ``distance_m`` along it (for align-heading)."""
        if self.path_xy_m is None:
            return math.nan
        seg = np.linalg.norm(np.diff(self.path_xy_m, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        x = np.interp(distance_m, s, self.path_xy_m[:, 0])
        y = np.interp(distance_m, s, self.path_xy_m[:, 1])
        return float(bearing_rad(x, y))
