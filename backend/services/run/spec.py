"""What a run worker is started with: the mission, the prepared rover, how the run drives (the shared
:class:`~genie.evaluation.options.RunOptions`) and the server's supervision settings. All picklable."""

from __future__ import annotations

from dataclasses import dataclass, field

from genie.evaluation.options import RunOptions
from genie.geometry.robots import RobotProfile
from missions import Mission

#: navigator result status → run status (lost link and stale frames pause the run: the worker waits)
FINAL_STATUS = {
    "completed": "completed",
    "cancelled": "stopped",
    "timeout": "timeout",
    "stuck": "stuck",
    "flipped": "flipped",
    "error": "failed",
    "lost_link": "paused",
    "stale_frames": "paused",
}


@dataclass(frozen=True)
class Supervision:
    """The server's side of a run: live view rate, teleop dead man, stop retries, the worker's priority."""

    live_fps: float = 5.0
    teleop_deadman_s: float = 0.5  #: teleop commands older than this stop the rover
    stop_retry_s: float = 1.0  #: while the link is down, a stop is retried this often
    priority_boost: int = 5  #: the worker's nice value this much below the server's, where allowed (0 = leave)
    frames_max_mb: float = 64.0  #: camera frames kept for labelling, at most this much per run (0 = none)
    frames_width: int = 320  #: kept frames are downscaled to this width


@dataclass(frozen=True)
class WorkerSpec:
    run_id: int
    mission: Mission
    frame_origin: tuple[float, float]  #: the mission's ENU origin (lat, lon): the API's and the map's frame
    rover_url: str
    profile: RobotProfile
    scenario: str | None
    lamp: int | None
    options: RunOptions = field(default_factory=RunOptions)
    supervision: Supervision = field(default_factory=Supervision)
    recording_path: str | None = None
    rerun_grpc_url: str | None = None
    rover_id: str = "sim"
    frames_dir: str | None = None  #: where the frames kept for labelling go (None = none kept)
