"""Runs on the server: the manager and its supervisors (server process), the worker that drives the rover
(one process per run), the typed channel between them, and the run's database record."""

from backend.services.run.db_writer import DbWriter
from backend.services.run.manager import RunManager
from backend.services.run.records import close_open_interventions, mark_interrupted
from backend.services.run.spec import Supervision, WorkerSpec
from backend.services.run.state import OperatorState, RunStateError
from backend.services.run.supervisor import RunSupervisor

__all__ = [
    "DbWriter",
    "OperatorState",
    "RunManager",
    "RunStateError",
    "RunSupervisor",
    "Supervision",
    "WorkerSpec",
    "close_open_interventions",
    "mark_interrupted",
]
