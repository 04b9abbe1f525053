"""Server settings from ``GENIE_*`` environment variables (pydantic-settings), one object per app.

Every knob an operator may need at a competition is here, with a default that works on a laptop with no
network: SQLite under ``data/``, the built-in simulator, a generated token, the classical perception.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict

REPO_ROOT = Path(__file__).resolve().parents[2]


class Settings(BaseSettings):
    """Mission-control settings; each field ``x`` is read from ``GENIE_X``."""

    model_config = SettingsConfigDict(env_prefix="GENIE_", extra="ignore")

    data_dir: Path = Path("data")
    database_url: str | None = None  #: None = ``sqlite:///<data_dir>/genie.db``
    rover_url: str | None = None  #: a real Earth Rovers SDK; None = only the built-in simulator
    samtp_checkpoint: str | None = None
    #: a run's recording keeps one camera frame this often, this wide (most of a recording's size)
    recording_frame_every_s: float = Field(1.0, gt=0, le=60)
    recording_frame_width: int = Field(320, ge=64, le=1920)
    #: every planning cycle's camera frame is kept for labelling (``runs/<id>/frames/``), this wide, up to this
    #: many MB per run (past half of it every 2nd, past 3/4 every 4th …; 0 = none kept)
    run_frames_max_mb: float = Field(64.0, ge=0, le=100_000)
    run_frames_width: int = Field(320, ge=64, le=1920)
    token: str | None = None  #: None = generated once and kept in ``<data_dir>/token``
    public_read: bool = True
    cors_origins: Annotated[list[str], NoDecode] = Field(default_factory=list)
    max_upload_bytes: int = Field(1_048_576, gt=0)
    tile_url: str | None = None
    sim_scenario: str = "campus_loop"
    sim_clock: str = "realtime"
    demo_mission: str = "missions/examples/campus_loop.yaml"
    teleop_deadman_s: float = Field(0.5, gt=0, le=5)
    rover_stop_retry_s: float = Field(1.0, gt=0)
    live_fps: float = Field(5.0, gt=0, le=30)  #: camera / BEV frames per second sent to browsers
    rerun: bool = True
    rerun_web_port: int = 9090
    rerun_grpc_port: int = 9876
    host_for_links: str | None = None  #: host name put into viewer links (default: the request's host)
    read_rate_per_s: float = Field(100.0, gt=0)  #: public reads per second per client address (token: no limit)
    read_burst: int = Field(200, ge=1)
    header_timeout_s: float = Field(10.0, gt=0)  #: a connection must send its request headers within this
    max_connections_per_client: int = Field(64, ge=1)  #: open connections per client address
    max_connections: int = Field(512, ge=8)  #: all connections and requests at once (then 503)
    api_threads: int = Field(4, ge=1, le=64)  #: request handlers running at once in threads (the rest wait)
    worker_priority_boost: int = Field(5, ge=0, le=19)  #: run workers this much nicer than the API (needs root
    #: or CAP_SYS_NICE; without, they keep the default priority)
    #: a running run whose newest camera frame is older than this raises the page's stale-camera alert
    alert_stale_camera_s: float = Field(3.0, gt=0, le=600)

    @field_validator("cors_origins", mode="before")
    @classmethod
    def _split_origins(cls, v: object) -> object:
        if isinstance(v, str):
            return [s.strip() for s in v.split(",") if s.strip()]
        return v

    @field_validator("sim_clock")
    @classmethod
    def _clock(cls, v: str) -> str:
        if v not in ("realtime", "fast", "lockstep"):
            raise ValueError(f"GENIE_SIM_CLOCK must be realtime, fast or lockstep, got {v!r}")
        return v

    @property
    def db_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite:///{(self.data_dir / 'genie.db').as_posix()}"

    @property
    def runs_dir(self) -> Path:
        return self.data_dir / "runs"

    def resolved_token(self) -> str:
        """The bearer token: the setting, else one generated on first start and kept in the data folder."""
        if self.token:
            return self.token
        import secrets

        path = self.data_dir / "token"
        if path.is_file() and path.read_text().strip():
            return path.read_text().strip()
        import os

        self.data_dir.mkdir(parents=True, exist_ok=True)
        tok = secrets.token_urlsafe(18)
        # created owner-only: never world-readable, not even for the moment before a chmod
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(tok + "\n")
        return tok

    def demo_mission_path(self) -> Path | None:
        if not self.demo_mission:
            return None
        p = Path(self.demo_mission)
        return p if p.is_absolute() else REPO_ROOT / p
