"""Recovery behaviours, one a module, and the escalation that picks them (its order is configuration).

``scan`` turns in place looking for a way toward the goal; ``backtrack`` walls off a dead end and drives
back along the trail; ``branch`` follows an untried branch (a VLM may pick it); ``intervention`` asks the
operator. ``back_off`` is the stall reflex, outside the escalation.
"""

from genie.navigation.behaviors.back_off import BackOff
from genie.navigation.behaviors.backtrack import Backtrack
from genie.navigation.behaviors.base import ABORT, Behavior, Done, NavigationContext, Outcome
from genie.navigation.behaviors.branch import Branch
from genie.navigation.behaviors.escalation import BEHAVIORS, Escalation
from genie.navigation.behaviors.intervention import InterventionRequest
from genie.navigation.behaviors.scan import Scan

__all__ = [
    "ABORT",
    "BEHAVIORS",
    "BackOff",
    "Backtrack",
    "Behavior",
    "Branch",
    "Done",
    "Escalation",
    "InterventionRequest",
    "NavigationContext",
    "Outcome",
    "Scan",
]
