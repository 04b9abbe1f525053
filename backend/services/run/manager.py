"""Runs on the server's side: the manager owns the rovers, one supervisor per active run, the live hub and
the database writer, and the e-stop that acts whatever a run is doing.

Each run drives its rover from a worker process of its own (:mod:`backend.services.run.worker`), so the
API, the database and the browsers can never slow or stall the control loop or its stops. Safety: the
worker ends every way out with a stop; if the worker dies, its supervisor stops the rover on a fresh
connection; the e-stop sends its own stop from the server whatever the worker is doing.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time
from pathlib import Path
from typing import Any

from sqlalchemy.engine import Engine

from backend.services.live import LiveHub
from backend.services.rovers import RoverSlot
from backend.services.run.db_writer import DbWriter
from backend.services.run.spec import Supervision
from backend.services.run.state import RunStateError
from backend.services.run.supervisor import RunSupervisor
from genie.evaluation.options import RunOptions
from genie.rover.stop import stop_url_async
from missions import Mission


class RunManager:
    """Owns the rovers, the supervisors of active runs, the live hub and the database writer."""

    def __init__(self, engine: Engine, rovers: dict[str, RoverSlot], data_dir: Path, rerun: Any = None) -> None:
        self.engine = engine
        self.rovers = rovers
        self.data_dir = data_dir
        self.hub = LiveHub()
        self.writer = DbWriter(engine)
        self.active: dict[int, RunSupervisor] = {}
        self.rerun = rerun
        self._lock = threading.Lock()
        self._tasks: set[asyncio.Task] = set()

    def start(
        self,
        run_id: int,
        mission: Mission,
        origin: tuple[float, float],
        rover_id: str,
        opts: RunOptions,
        supervision: Supervision | None = None,
    ) -> RunSupervisor:
        with self._lock:
            slot = self.rovers[rover_id]
            if slot.active_run_id is not None:
                raise RunStateError(f"rover {rover_id!r} is busy with run {slot.active_run_id}")
            sup = RunSupervisor(self, run_id, mission, origin, slot, opts, supervision or Supervision())
            slot.active_run_id = run_id
            self.active[run_id] = sup
        sup.start()
        return sup

    def get(self, run_id: int) -> RunSupervisor | None:
        return self.active.get(run_id)

    def _finished(self, sup: RunSupervisor) -> None:
        with self._lock:
            self.active.pop(sup.run_id, None)
            if sup.rover.active_run_id == sup.run_id:
                sup.rover.active_run_id = None

    async def estop(self, rover_id: str) -> dict:
        """Stop the rover now: the run's worker is told first (it holds the navigator and sends a stop at
        once on its own link), then a stop goes from here on a fresh connection. No worker thread, no
        database: nothing the API is busy with stands in the way."""
        slot = self.rovers[rover_id]
        run_id = slot.active_run_id
        sup = self.active.get(run_id) if run_id is not None else None
        if sup is not None:  # hold the navigator first so its next tick does not undo the stop
            with contextlib.suppress(RunStateError):
                sup.pause("e-stop")
        ok = await stop_url_async(slot.url)
        if sup is not None:  # a command the loop was already sending may land after ours: stop again soon
            sup.event("estop", {"stop_delivered": ok})
            task = asyncio.get_running_loop().create_task(self._second_stop(slot, sup))
            self._tasks.add(task)
            task.add_done_callback(self._tasks.discard)
        return {"rover": rover_id, "stop_delivered": ok, "run_id": run_id}

    async def _second_stop(self, slot: RoverSlot, sup: RunSupervisor) -> None:
        await asyncio.sleep(0.15)
        if not await stop_url_async(slot.url):
            sup.event("estop_repeat_failed", {"url": slot.url})

    def shutdown(self, timeout_s: float = 15.0) -> None:
        """Server going down: stop every run (each ends with a stop command) and flush the database."""
        for sup in list(self.active.values()):
            sup.final_override = ("interrupted", "the server shut down during the run")
            with contextlib.suppress(RunStateError):
                sup.stop()
        deadline = time.monotonic() + timeout_s
        for sup in list(self.active.values()):
            sup.done.wait(max(0.1, deadline - time.monotonic()))
        self.writer.flush(timeout_s=5.0)
        self.writer.close()
        for slot in self.rovers.values():
            with contextlib.suppress(Exception):
                slot.close()
