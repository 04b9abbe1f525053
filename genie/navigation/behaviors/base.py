"""The recovery behaviour interface: ``start`` once, then ``tick`` every loop tick until it is done.

A behaviour answers each tick with a :class:`Command` to send (it keeps running), a :class:`Done` (it ended,
well or not; the navigator sends its command, logs ``recovery_end`` and runs ``then``), or :data:`ABORT`
(the run cannot go on: nobody answered an intervention request). Behaviours reach the navigator only
through :class:`NavigationContext`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Final, Protocol

import numpy as np

from genie.navigation.control.commands import STOP, Command, ControlConfig
from genie.navigation.localization import Pose

if TYPE_CHECKING:
    from genie.navigation.behaviors.escalation import Escalation
    from genie.navigation.config import NavigatorConfig
    from genie.navigation.control.stop_and_go import StopAndGoController
    from genie.navigation.goal import GoalTracker
    from genie.navigation.mapping.local_map import LocalMap
    from genie.navigation.vlm import VlmAdvisor
    from genie.planning import Plan


@dataclass(frozen=True)
class Done:
    ok: bool
    command: Command = STOP
    #: run after ``recovery_end`` is logged (what a successful behaviour leaves behind: a subgoal, a plan)
    then: Callable[[], None] | None = None


class _Abort:
    def __repr__(self) -> str:
        return "ABORT"


ABORT: Final = _Abort()
Outcome = Command | Done | _Abort


class NavigationContext(Protocol):
    """What behaviours may read and use of the navigator."""

    cfg: NavigatorConfig
    ctl: ControlConfig  #: the control config with the measured turn rate
    map: LocalMap | None
    plan: Plan | None
    plan_frame_t: float
    path_odom: np.ndarray | None
    sng: StopAndGoController
    goal: GoalTracker
    escalation: Escalation
    vlm: VlmAdvisor | None
    recent_frames: Any

    def now(self) -> float: ...

    def rover_now(self) -> float: ...

    def odom_now(self) -> np.ndarray: ...

    def pose_now(self) -> Pose | None: ...

    @property
    def guard_active(self) -> bool: ...

    def event(self, kind: str, **data: Any) -> None: ...

    async def send(self, cmd: Command) -> None: ...

    async def ask_operator(self, info: dict) -> bool: ...

    def stuck_history(self) -> list[str]:
        """The behaviours tried at this stuck place so far."""
        ...

    def count_intervention(self) -> None: ...


class Behavior(Protocol):
    name: str

    def start(self, ctx: NavigationContext, pose: Pose) -> bool:
        """Begin at this pose; False when there is nothing to do here (the escalation moves on next time)."""
        ...

    async def tick(self, ctx: NavigationContext, pose: Pose) -> Outcome: ...
