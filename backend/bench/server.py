"""The server under test: the real app under uvicorn in a thread of this process, and finished runs seeded
into its database so that ``GET /api/runs`` answers a realistic list, not an empty one."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

TOKEN = "bench-token"


class Server:
    """``create_app`` under uvicorn in a daemon thread, on a free loopback port; a context manager."""

    def __init__(self, data_dir: Path) -> None:
        import uvicorn

        from backend.core.http_protocol import server_config
        from backend.core.settings import Settings
        from backend.main import create_app

        # public reads unthrottled: the load here is the full load eight clients can make, not what the
        # per-client rate limit would let through
        settings = Settings(data_dir=data_dir, token=TOKEN, rerun=False, sim_clock="realtime", read_rate_per_s=1e6)
        self.app = create_app(settings)
        cfg: uvicorn.Config = server_config(self.app, settings, "127.0.0.1", 0, log_level="warning", lifespan="on")
        self.server = uvicorn.Server(cfg)
        self.thread = threading.Thread(target=self.server.run, daemon=True, name="genie-bench-server")

    def __enter__(self) -> Server:
        self.thread.start()
        deadline = time.monotonic() + 60
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("the server did not start")
            time.sleep(0.02)
        return self

    def __exit__(self, *exc: object) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.servers[0].sockets[0].getsockname()[1]}"


def seed(engine: Any, mission_id: int, n: int) -> None:
    """``n`` finished runs of the mission, each with a score, an intervention and a few events."""
    from sqlmodel import Session

    from backend.models import Intervention, Run, RunEvent, utcnow
    from backend.services.scoring import run_score

    score = run_score(
        rules_name="erc",
        points=1,
        checkpoints_total=4,
        reached_times_s=[60.0, 130.0],
        interventions=1,
        flipped=False,
        elapsed_s=300.0,
        time_limit_s=1800,
    )
    with Session(engine) as s:
        for _ in range(n):
            now = utcnow()
            run = Run(mission_id=mission_id, rover="sim", status="stopped", reason="operator", started_at=now)
            run.ended_at, run.elapsed_s, run.checkpoints_total, run.checkpoints_reached = now, 300.0, 4, 2
            run.score = score
            s.add(run)
            s.flush()
            s.add(Intervention(run_id=run.id, reason="bench", who="bench", ended_at=now))
            for k in range(10):
                s.add(RunEvent(run_id=run.id, t=float(k), kind="bench", data={"k": k}))
        s.commit()
