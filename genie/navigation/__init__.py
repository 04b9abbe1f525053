"""Navigation: the loop that drives a rover to its checkpoints, and the parts it is made of.

``Navigator`` (:mod:`.navigator`) runs the loop; :mod:`.config` holds every tuned number; the parts are
one concept a module — reading the rover (:mod:`.sensing`), the perception cycle (:mod:`.perception_cycle`),
the collision guard (:mod:`.guard`), which path to follow (:mod:`.path_choice`), the goal and route
(:mod:`.goal`), the SDK checkpoint protocol (:mod:`.checkpoints`), stall watching (:mod:`.stall`), stuck
detection (:mod:`.stuck`), recovery behaviours (:mod:`.behaviors`), the controllers (:mod:`.control`), the
local map and route planner (:mod:`.mapping`), the pose filter (:mod:`.localization`) and the turn
response model (:mod:`.turn_response`).
"""

from genie.navigation.arbiter import PRIORITIES
from genie.navigation.clock import Clock, RealClock
from genie.navigation.config import NavigatorConfig, RecoveryConfig
from genie.navigation.navigator import Navigator
from genie.navigation.path_choice import fallback_path, path_length, prefer_full_branch
from genie.navigation.types import STATUSES, CycleInfo, NavigatorError, NavigatorStatus, RunResult, Status, Target

__all__ = [
    "PRIORITIES",
    "STATUSES",
    "Clock",
    "CycleInfo",
    "Navigator",
    "NavigatorConfig",
    "NavigatorError",
    "NavigatorStatus",
    "RealClock",
    "RecoveryConfig",
    "RunResult",
    "Status",
    "Target",
    "fallback_path",
    "path_length",
    "prefer_full_branch",
]
