"""Synthetic BEV scenes with ground truth, for testing planners and measuring path-selection accuracy.

A real BEV map has no label saying which branch of a junction leads to the GPS goal, so planner accuracy
("did it pick the arm toward the goal?") cannot be measured on logged data alone. These scenes are drawn
from explicit geometry — a trunk from the robot to a split point and arms leaving it — so every drivable
cell knows which arm it belongs to, and the goal is placed far away near the correct arm's bearing.

Conventions follow :mod:`genie.geometry.grid`: row 0 is the far edge, the robot sits at the centre of cell
``(rows - 1, cols // 2)``, metric coordinates are ``(x_right_m, y_forward_m)`` and a bearing is
``atan2(x_right, y_forward)`` (0 = straight ahead, positive = to the right).

Without an ``rng`` the generators draw clean maps (drivable 0.9, background 0.05, crisp edges) for unit
tests; with one they add what a real segmentation + BEV projection looks like: drivable 0.7–1.0 and
non-drivable 0–0.2 with smooth spatial noise, soft edges, and NaN outside the camera's field of view
and in the blind strip just in front of the robot.

One module per concern: the :class:`SyntheticScene` container (:mod:`.scene`), the plane geometry
(:mod:`.polylines`), rasterizing with noise and unobserved regions (:mod:`.render`), single-road scenes
(:mod:`.corridors`), hand-placed junctions (:mod:`.junctions`), random junctions and the seeded
evaluation set (:mod:`.random_junctions`), planner scoring (:mod:`.accuracy`) and pictures
(:mod:`.montage`).
"""

from genie.planning.scenes.accuracy import NEAR_SPLIT_M, selection_accuracy
from genie.planning.scenes.corridors import corridor, dead_end, obstacle_ahead
from genie.planning.scenes.junctions import multi_way, t_junction, y_junction
from genie.planning.scenes.montage import save_montage
from genie.planning.scenes.polylines import ARM_BEARING_CHORD_M
from genie.planning.scenes.random_junctions import evaluation_set, random_junction
from genie.planning.scenes.scene import KINDS, NOT_DRIVABLE, TRUNK, SyntheticScene

__all__ = [
    "ARM_BEARING_CHORD_M",
    "KINDS",
    "NEAR_SPLIT_M",
    "NOT_DRIVABLE",
    "TRUNK",
    "SyntheticScene",
    "corridor",
    "dead_end",
    "evaluation_set",
    "multi_way",
    "obstacle_ahead",
    "random_junction",
    "save_montage",
    "selection_accuracy",
    "t_junction",
    "y_junction",
]
