"""The operator's side of a run as a state machine: pause, e-stop, resume, interventions, teleop, link loss.

Each control either raises :class:`RunStateError` (it makes no sense now: the API answers 409) or returns
the directives for the worker and the new run status. No I/O here: the supervisor sends, writes and
publishes what a step says, so the rules can be read (and tested) on their own.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from backend.models import ACTIVE_STATUSES
from backend.services.run import channel as ch


class RunStateError(Exception):
    """The request does not fit the run's state (the API answers 409)."""


@dataclass
class Step:
    directives: list[Any] = field(default_factory=list)
    status: tuple[str, str] | None = None  #: (status, reason) the run moves to, if it changes
    score_changed: bool = False


class OperatorState:
    def __init__(self, run_id: int) -> None:
        self.run_id = run_id
        self.status = "starting"
        self.reason = ""
        self.pause_reason: str | None = None
        self.intervention_id: int | None = None
        self.iv_seq = 0
        self.interventions = 0
        self.link_back = False  #: the rover answers again after a link loss; the operator resumes
        self.stop_requested = False

    def hold_directive(self) -> Any:
        """What the navigator should do now, from the operator's state."""
        if self.pause_reason == "e-stop":
            return ch.Hold("e-stop")
        if self.intervention_id is not None:
            return ch.Hold("intervention", teleop=True)
        if self.pause_reason is not None:
            return ch.Hold(self.pause_reason)
        return ch.Release()

    def pause(self, reason: str = "operator") -> Step:
        if self.status not in ("running", "paused", "starting"):
            raise RunStateError(f"run {self.run_id} is {self.status}: cannot pause")
        if self.pause_reason == "link_lost":
            return Step()
        if reason != "e-stop" and self.pause_reason == "e-stop":
            return Step()  # an e-stop stays until resumed
        self.pause_reason = reason
        shown = reason if self.intervention_id is None or reason == "e-stop" else "intervention"
        return Step([self.hold_directive()], ("paused", shown))

    def resume(self) -> Step:
        if self.status != "paused":
            raise RunStateError(f"run {self.run_id} is {self.status}, not paused")
        if self.pause_reason == "e-stop" and self.intervention_id is not None:
            # clear the e-stop; the intervention goes on (teleop allowed again), the navigator still holds
            self.pause_reason = None
            return Step([self.hold_directive()], ("paused", "intervention"))
        if self.intervention_id is not None:
            raise RunStateError("an intervention is active: end it first")
        if self.pause_reason == "link_lost":
            if not self.link_back:
                raise RunStateError("the rover link is still down: the run resumes once the rover answers")
            self.pause_reason = None
            self.link_back = False
            return Step([ch.ResumeLink()], ("running", ""))
        self.pause_reason = None
        return Step([ch.Release()], ("running", ""))

    def stop(self) -> Step:
        if self.status not in ACTIVE_STATUSES:
            raise RunStateError(f"run {self.run_id} already ended ({self.status})")
        self.stop_requested = True
        return Step([ch.Cancel()])

    def check_intervention_possible(self) -> None:
        if self.status not in ("running", "paused", "starting"):
            raise RunStateError(f"run {self.run_id} is {self.status}: no intervention possible")
        if self.intervention_id is not None:
            raise RunStateError("an intervention is already active")

    def start_intervention(self, intervention_id: int) -> Step:
        self.check_intervention_possible()
        self.intervention_id = intervention_id
        self.interventions += 1
        self.iv_seq += 1
        directives = [ch.InterventionState(True, self.iv_seq), self.hold_directive()]
        shown = "e-stop" if self.pause_reason == "e-stop" else "intervention"
        return Step(directives, ("paused", shown), score_changed=True)

    def end_intervention(self) -> Step:
        if self.intervention_id is None:
            raise RunStateError("no intervention is active")
        self.intervention_id = None
        directives = [ch.InterventionState(False, self.iv_seq), self.hold_directive()]
        if self.pause_reason is None:
            return Step(directives, ("running", ""))
        return Step(directives, ("paused", self.pause_reason))

    def teleop(self, linear: float, angular: float) -> Step:
        if self.intervention_id is None:
            raise RunStateError("teleop needs an active intervention")
        if self.pause_reason == "e-stop":
            raise RunStateError("the e-stop is on: resume the run to teleop again")
        return Step([ch.Teleop(max(-1.0, min(1.0, linear)), max(-1.0, min(1.0, angular)))])

    def worker_started(self) -> Step:
        if self.status != "starting":
            return Step()
        return Step(status=("running" if self.pause_reason is None else "paused", self.pause_reason or ""))

    def link_lost(self) -> Step:
        self.pause_reason = "link_lost"
        self.link_back = False
        return Step(status=("paused", "link_lost"))

    def catch_up(self) -> list[Any]:
        """The directives a worker that just started needs: what the operator decided meanwhile."""
        out = [self.hold_directive()]
        if self.intervention_id is not None:
            out.append(ch.InterventionState(True, self.iv_seq, mirror=False))
        if self.stop_requested:
            out.append(ch.Cancel())
        return out
