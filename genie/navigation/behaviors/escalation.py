"""Which behaviour a stuck event gets: the escalation order is data (``RecoveryConfig.escalation``).

Stuck events at one place (within ``same_place_m`` of the first) climb the order; after ``max_attempts``
the operator is asked. Progress far from the place, a reached checkpoint or an intervention start afresh.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from genie.navigation.behaviors.backtrack import Backtrack
from genie.navigation.behaviors.base import Behavior
from genie.navigation.behaviors.branch import Branch
from genie.navigation.behaviors.intervention import InterventionRequest
from genie.navigation.behaviors.scan import Scan
from genie.navigation.config import RecoveryConfig

#: behaviour name → class; ``RecoveryConfig.escalation`` names from here
BEHAVIORS: dict[str, type] = {b.name: b for b in (Scan, Backtrack, Branch, InterventionRequest)}
#: the behaviour after ``max_attempts`` at one place
LAST_RESORT = InterventionRequest.name


@dataclass
class StuckPlace:
    x: float
    y: float
    attempts: int = 0
    history: list[str] = field(default_factory=list)


class Escalation:
    def __init__(self, cfg: RecoveryConfig) -> None:
        unknown = [b for b in cfg.escalation if b not in BEHAVIORS]
        if not cfg.escalation or unknown:
            raise ValueError(f"RecoveryConfig.escalation must name behaviours from {sorted(BEHAVIORS)}: {unknown}")
        self.cfg = cfg
        self.place: StuckPlace | None = None
        self.events: list[dict] = []

    def next_behaviour(self, x: float, y: float, reason: str) -> str:
        """The name of the behaviour for a stuck event at (x, y)."""
        c = self.cfg
        if self.place is None or math.hypot(x - self.place.x, y - self.place.y) > c.same_place_m:
            self.place = StuckPlace(x, y)
        p = self.place
        p.attempts += 1
        behaviour = LAST_RESORT if p.attempts > c.max_attempts else c.escalation[(p.attempts - 1) % len(c.escalation)]
        p.history.append(behaviour)
        self.events.append({"reason": reason, "behaviour": behaviour, "x": x, "y": y, "attempt": p.attempts})
        return behaviour

    def build(self, name: str) -> Behavior:
        return BEHAVIORS[name]()

    def history(self) -> list[str]:
        return self.place.history if self.place else []

    def resolved(self) -> None:
        """Progress was made far from the stuck place: start afresh next time."""
        self.place = None
