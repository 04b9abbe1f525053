"""Mission files and rules: readers and writers for mission formats, ERC scoring, bundled examples and sim scenarios.

Imports only ``genie`` geo helpers (DESIGN.md): the server and the CLI both use these readers and
:func:`missions.scoring.score_run`, so a mission means and scores the same everywhere.
"""

from missions.model import MAX_CHECKPOINTS, MAX_FILE_BYTES, Mission, MissionCheckpoint, MissionError
from missions.readers import FORMATS, detect_format, load_mission, parse_mission
from missions.scoring import RulesError, ScoreBreakdown, ScoringRules, load_rules, score_run
from missions.writers import write_mission

__all__ = [
    "FORMATS",
    "MAX_CHECKPOINTS",
    "MAX_FILE_BYTES",
    "Mission",
    "MissionCheckpoint",
    "MissionError",
    "RulesError",
    "ScoreBreakdown",
    "ScoringRules",
    "detect_format",
    "load_mission",
    "load_rules",
    "parse_mission",
    "score_run",
    "write_mission",
]
