"""The typed messages between the server and a run worker process (one pipe each way, pickled dataclasses).

The server sends *directives* (what the operator decided); the worker sends *reports* (what the robot did).
The worker owns the navigator and the rover link, so no directive ever waits on the navigator, and no
report ever waits on the server: the worker drops droppable reports (telemetry, frames) when the server
falls behind, never events or the final report.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

# -- server → worker ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Hold:
    """Hold the navigator (stops sent every tick); ``teleop`` lets an intervention's teleop drive instead."""

    reason: str
    teleop: bool = False


@dataclass(frozen=True)
class Release:
    """The navigator drives again."""


@dataclass(frozen=True)
class Cancel:
    """End the run: the navigator leaves its loop with a stop."""


@dataclass(frozen=True)
class Teleop:
    """A joystick command; the worker stamps it on arrival and its dead man replaces a stale one by a stop."""

    linear: float
    angular: float


@dataclass(frozen=True)
class InterventionState:
    """An intervention started (``active``) or ended; ``mirror`` also tells the rover's SDK."""

    active: bool
    seq: int
    mirror: bool = True


@dataclass(frozen=True)
class ResumeLink:
    """After a lost link came back: the operator resumes the run."""


@dataclass(frozen=True)
class Live:
    """Someone watches the run live: encode camera / BEV frames (off = save the CPU)."""

    on: bool


# -- worker → server ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Started:
    """A navigator segment is driving (the first one: the run is running)."""


@dataclass(frozen=True)
class Clock:
    """Run time so far and whether it is running (between segments it stands still)."""

    elapsed_s: float
    running: bool


@dataclass(frozen=True)
class Event:
    kind: str
    data: dict[str, Any]
    t: float


@dataclass(frozen=True)
class Trajectory:
    """New trajectory points ``[t_s, east_m, north_m, yaw_rad]``, run time, the mission's ENU frame."""

    points: list[list[float]]


@dataclass(frozen=True)
class HubMessage:
    """A JSON message for the run's live viewers (telemetry, plan); droppable."""

    msg: dict[str, Any]
    droppable: bool = True


@dataclass(frozen=True)
class Frame:
    """A JPEG for the live viewers (``kind``: camera or BEV); droppable."""

    kind: int
    data: bytes


@dataclass(frozen=True)
class Attention:
    """The navigator asks for an operator (``pending`` True) or no longer waits for one (False)."""

    pending: bool
    info: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class LinkLost:
    message: str


@dataclass(frozen=True)
class LinkBack:
    """The rover took a stop again after a lost link; the run waits for :class:`ResumeLink`."""


@dataclass(frozen=True)
class Finished:
    """The last report: the rover has been sent its final stop and the recording is closed."""

    status: str
    reason: str
    flipped: bool
    elapsed_s: float
    recording: str | None


#: reports the worker may drop when the server falls behind
DROPPABLE = (HubMessage, Frame)
