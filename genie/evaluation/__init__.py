"""Mission runs and the mission-suite evaluation (simulator, seeds, strategies, control modes)."""

from genie.evaluation.options import RunOptions
from genie.evaluation.runner import run_mission, run_mission_async
from genie.perception.factory import PERCEPTIONS

__all__ = ["PERCEPTIONS", "RunOptions", "run_mission", "run_mission_async"]
