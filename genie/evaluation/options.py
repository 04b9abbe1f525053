"""How a mission run drives: the one options type the CLI (``genie mission run``), the evaluation suite
and the server's run workers share, and the navigator config it makes."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from genie.navigation.config import CheckpointConfig, NavigatorConfig, navigator_planner
from genie.navigation.control import ControlConfig
from genie.navigation.types import Target
from genie.viz.recording import RecordingConfig
from missions import Mission


@dataclass
class RunOptions:
    rover_url: str | None = None  #: None = the built-in simulator with the mission's scenario
    perception: str = "classical"  #: one of :data:`genie.perception.factory.PERCEPTIONS`
    samtp_checkpoint: str | None = None
    strategy: str = "fusion"
    control: str = "continuous"
    scenario: str | None = None  #: override the mission's scenario (bundled name or file)
    clock: str = "lockstep"  #: simulator clock: lockstep | fast | realtime
    speed: float = 8.0  #: for clock fast
    seed: int | None = None  #: override the scenario's world seed
    robot: str = "earth_rover_zero"  #: profile for a real rover (the simulator's scenario names its own)
    time_limit_s: float | None = None  #: default: the mission's, else the rule file's
    out_dir: str | None = None  #: run record (JSON) and recording (.rrd) go here; None = nothing written
    rrd: bool = True
    #: the recording keeps one camera frame (and mask) this often, at this width: most of its size
    rrd_frame_every_s: float = 1.0
    rrd_frame_width: int = 320
    vlm: Any = None
    navigator: dict = field(default_factory=dict)  #: NavigatorConfig overrides (see ``with_overrides``)
    camera_scale: float = 1.0  #: built-in simulator: render the front camera at this fraction of its size
    #: lock-step only: each perception cycle delivers this many simulated seconds after it started (a model
    #: that slow, e.g. SAM-TP on a CPU, with the classical one's masks); real time has its model's own latency
    perception_latency_s: float = 0.0
    #: how the navigator reaches the built-in simulator's SDK app: ``auto`` = in process on the lock-step clock
    #: (the same app, routes and JSON, without sockets or a server thread), on a loopback port otherwise;
    #: ``loopback`` always serves it on a port (the HTTP stack a real SDK has)
    sim_transport: str = "auto"

    def recording_config(self) -> RecordingConfig:
        return RecordingConfig(frame_every_s=self.rrd_frame_every_s, frame_width=self.rrd_frame_width)

    def navigator_config(self, mission: Mission, time_limit_s: float | None, lamp: int | None) -> NavigatorConfig:
        """The navigator's config for this mission: control mode, planner strategy, time limit, the
        mission's checkpoint radius, the lamp, then the overrides."""
        cfg = NavigatorConfig(
            control=ControlConfig(mode=self.control),  # type: ignore[arg-type]
            planner=navigator_planner(self.strategy),
            time_limit_s=time_limit_s,
            checkpoints=CheckpointConfig(radius_m=mission.radius_m),
            lamp=lamp,
            perception_latency_s=self.perception_latency_s,
        )
        return cfg.with_overrides(self.navigator) if self.navigator else cfg

    def check_latency(self) -> None:
        """A perception latency is simulated on the lock-step clock only: anywhere else time is real, and
        the model's own latency is what the navigator gets."""
        if self.perception_latency_s < 0:
            raise ValueError(f"perception latency must be >= 0 s, got {self.perception_latency_s:g}")
        if self.perception_latency_s > 0 and (self.rover_url is not None or self.clock != "lockstep"):
            raise ValueError(
                "--perception-latency needs the built-in simulator on the lock-step clock; with real time "
                "(a rover, --clock realtime or fast) the model's own latency applies"
            )


def mission_targets(mission: Mission) -> list[Target]:
    """The mission's checkpoints as the navigator's targets, each with the radius the mission gives it."""
    return [Target(c.sequence, c.latitude, c.longitude, mission.radius_for(c), c.name) for c in mission.checkpoints]
