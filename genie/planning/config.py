"""Every planner default in one place, each a field a user can change.

Defaults follow the authors' planner where it is sound (DESIGN.md); the fields that fix
its known defects say so. Distances are metres, angles radians, so one config works on
any BEV resolution (the authors' footprint and bank were in pixels: defect 5).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, fields
from typing import Literal

#: version of the bank generator; part of the cache key so a changed generator never loads stale banks
BANK_VERSION = 3

Strategy = Literal["fusion", "no_fusion", "kmeans_only", "euclidean"]
STRATEGIES: tuple[str, ...] = ("fusion", "no_fusion", "kmeans_only", "euclidean")


@dataclass(frozen=True)
class PlannerConfig:
    # --- strategy (the paper's Table II) -------------------------------------------------------
    strategy: Strategy = "fusion"
    #: no_fusion / kmeans_only: score = normalised cost + beta · normalised distance to the goal.
    beta: float = 1.0

    # --- path bank (built once, cached) --------------------------------------------------------
    top_goals: int = 12  #: edge goals on the far edge
    side_goals: int = 9  #: edge goals on each side edge (its far part)
    side_goal_fraction: float = 0.75  #: side goals span the far 3/4 of each side edge
    midpoints_per_goal: int = 20
    midpoint_spread: float = 0.35  #: lateral midpoint offset, as a fraction of the chord length
    path_points: int = 101  #: arc-length samples per path (100 segments)
    include_straight: bool = True  #: always keep the straight-ahead path (narrow corridors need it)
    #: turning family (our addition): straight ahead for d, an arc of turn_radius_m, then straight on a
    #: new bearing to the window's edge. Quadratics round every corner over the whole path and cannot
    #: follow an arm that leaves a junction sharply; these can. Empty tuple = the authors' bank only.
    turn_starts_m: tuple[float, ...] = tuple(0.25 * i for i in range(1, 21))  #: 0.25 … 5 m
    turn_bearings_deg: tuple[float, ...] = tuple(float(b) for b in range(10, 90, 5))
    turn_radius_m: float = 0.5
    bank_seed: int = 42

    # --- cost map --------------------------------------------------------------------------------
    unknown_cost: float = 0.2  #: prior cost of a cell nobody observed
    #: unobserved cells take the cost of the nearest observed cell, fading to the prior over this
    #: distance (defect 6: the authors give every unobserved cell the flat prior). 0 = flat prior.
    unknown_decay_m: float = 0.4
    smoothing_kernel: int = 3  #: Gaussian smoothing of the cost map (cells, odd; 0/1 = off)
    cost_alpha: float = 1.0  #: point cost = mean over the footprint of exp(alpha · cost)

    # --- footprint and rejection -------------------------------------------------------------------
    footprint_m: float = 0.6  #: square footprint side of the path cost (18 cells at the default 1/30 m grid)
    #: square footprint side of the rejection test: the robot's width (0.375 m, the widest profile) plus a
    #: margin. The cost's wider footprint still keeps paths off edges where there is room; rejecting with
    #: it as well closed 0.7–1.0 m arms and the gap beside an obstacle to a 0.375 m robot. 0 = footprint_m.
    reject_footprint_m: float = 0.45
    #: when no candidate survives the rejection footprint, the bank is scored again with this narrower
    #: one (the robot's width, nearly no margin) for both cost and rejection: a last try at a gap the
    #: robot itself fits through, which the collision guard still watches. 0 = off.
    narrow_footprint_m: float = 0.38
    obstacle_cost: float = 0.5  #: a cell with cost >= this counts as blocked
    max_blocked_fraction: float = 0.05  #: reject a path when a footprint has >= this share blocked
    #: every point of every path is checked; a path is cut at its first blocked point and kept only
    #: when at least this share of it is free (cost of the cut part: the maximum, e^alpha per point).
    #: The authors checked only the first 60 of 101 points and let the rest cross obstacles (defect 3).
    min_free_fraction: float = 0.55
    #: points this close to the robot never block a path (our addition): the robot already stands there,
    #: and one that has drifted to the edge of a path, or whose first metre is out of the camera's view
    #: and filled from the grass beside it, must still find the way back. The collision guard watches
    #: the near front on every frame regardless.
    start_clearance_m: float = 0.35

    # --- fusion -------------------------------------------------------------------------------------
    top_k: int = 12  #: paths averaged into a branch's fused path
    #: inside a branch, paths are ranked by cost × (1 + this · mean |travel bearing − goal bearing| / π):
    #: toward the goal where costs are about equal (open ground), too small to beat obstacles or edges
    branch_goal_weight: float = 0.3
    max_clusters: int = 4  #: k-means for k = 1..max_clusters, k chosen by silhouette
    max_cluster_paths: int = 256  #: k-means runs on at most this many (cheapest) survivors
    #: clusters holding more than one route are bisected until coherent, up to this many
    max_branches: int = 10
    cluster_points: int = 11  #: waypoints per path used as clustering features
    kmeans_iterations: int = 30
    #: starts per k: farthest-first seeds plus (this - 1) seeded k-means++ draws, lowest inertia kept
    kmeans_inits: int = 1
    k1_inertia_weight: float = 1e-4  #: score of k = 1 is -inertia · this (inertia in cells²)
    merge_angle_rad: float = math.radians(40.0)  #: merge branches whose headings differ less
    #: branches are merged only when no obstacle lies between them (fixes defect 1 with the
    #: complete-linkage merge: arms that split early stay apart even at small angles)
    merge_requires_free_gap: bool = True
    #: heading of a branch = direction of its last part (from this fraction of the arc length to
    #: the end), i.e. where the branch leads, not its first metres (start → point 30 in the
    #: authors' code, which cannot tell arms apart that split 1–2.5 m ahead)
    heading_from_fraction: float = 0.5

    #: the angular selection prefers branches with at least this share of points on observed cells
    min_observed_fraction: float = 0.5
    #: angular selection: a branch whose every path is stopped by something across the way (a visible
    #: dead end, see genie.planning.routes.leads_on) is chosen only when every branch is
    avoid_dead_ends: bool = True
    #: when every branch visibly dead-ends and the goal is not inside the window, the plan is "no_path"
    #: (a dead end recognised as far as the map shows it, not only once it is nearer than the paths'
    #: min_free_fraction); the navigator then creeps along the free part and recovers, rather than
    #: driving into it at speed. The branches stay in the plan, marked, for display.
    dead_end_is_no_path: bool = True

    # --- goal relation ------------------------------------------------------------------------------
    #: a goal more than this off the forward axis is "beside/behind": the plan says turn in place
    turn_in_place_bearing_rad: float = math.radians(90.0)

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ValueError(f"PlannerConfig.strategy must be one of {STRATEGIES}, got {self.strategy!r}")
        positive = (
            "footprint_m",
            "path_points",
            "top_k",
            "max_clusters",
            "cluster_points",
            "midpoints_per_goal",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"PlannerConfig.{name} must be > 0, got {getattr(self, name)!r}")
        if self.path_points < 3:
            raise ValueError(f"PlannerConfig.path_points must be >= 3, got {self.path_points}")
        if self.reject_footprint_m < 0:
            raise ValueError(
                f"PlannerConfig.reject_footprint_m must be >= 0 (0 = footprint_m), got {self.reject_footprint_m}"
            )
        if self.narrow_footprint_m < 0:
            raise ValueError(f"PlannerConfig.narrow_footprint_m must be >= 0 (0 = off), got {self.narrow_footprint_m}")
        if not 0.0 <= self.unknown_cost <= 1.0:
            raise ValueError(f"PlannerConfig.unknown_cost must be in [0, 1], got {self.unknown_cost}")
        if not 0.0 < self.max_blocked_fraction <= 1.0:
            raise ValueError(f"PlannerConfig.max_blocked_fraction must be in (0, 1], got {self.max_blocked_fraction}")
        if not 0.0 < self.min_free_fraction <= 1.0:
            raise ValueError(f"PlannerConfig.min_free_fraction must be in (0, 1], got {self.min_free_fraction}")
        for name, low in (("max_cluster_paths", 2), ("kmeans_iterations", 1), ("kmeans_inits", 1), ("max_branches", 1)):
            if getattr(self, name) < low:
                raise ValueError(f"PlannerConfig.{name} must be >= {low}, got {getattr(self, name)}")
        if not 0.0 < self.obstacle_cost <= 1.0:
            raise ValueError(f"PlannerConfig.obstacle_cost must be in (0, 1], got {self.obstacle_cost}")
        if self.smoothing_kernel < 0:
            raise ValueError(f"PlannerConfig.smoothing_kernel must be >= 0, got {self.smoothing_kernel}")
        if self.turn_starts_m and not self.turn_radius_m > 0:
            raise ValueError(f"PlannerConfig.turn_radius_m must be > 0, got {self.turn_radius_m}")
        if self.beta < 0:
            raise ValueError(f"PlannerConfig.beta must be >= 0, got {self.beta}")
        if not 0.0 <= self.heading_from_fraction < 1.0:
            raise ValueError(f"PlannerConfig.heading_from_fraction must be in [0, 1), got {self.heading_from_fraction}")

    BANK_FIELDS = (
        "top_goals",
        "side_goals",
        "side_goal_fraction",
        "midpoints_per_goal",
        "midpoint_spread",
        "path_points",
        "include_straight",
        "turn_starts_m",
        "turn_bearings_deg",
        "turn_radius_m",
        "bank_seed",
    )

    @property
    def rejection_footprint_m(self) -> float:
        """The footprint side the rejection test uses."""
        return self.reject_footprint_m if self.reject_footprint_m > 0 else self.footprint_m

    def bank_key(self) -> str:
        """Stable hash of the fields that shape the path bank and of the generator's version (for the
        on-disk cache: bump BANK_VERSION whenever bank generation changes)."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name in self.BANK_FIELDS}
        d["version"] = BANK_VERSION
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]

    def to_dict(self) -> dict:
        return asdict(self)
