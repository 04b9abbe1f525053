"""Mission file readers: the SDK's checkpoints JSON, GPX, QGroundControl ``.plan``, CSV and native YAML.

All readers share one validation path (:func:`~missions.readers.common.make_checkpoint`) so that every format
rejects the same problems the same way — latitude/longitude out of range or not numbers, no checkpoints,
duplicate ids, too many points, oversize files — with a :class:`~missions.model.MissionError` naming the file,
the line (where the format has lines we can track: CSV, GPX, YAML, JSON syntax) or the field path (JSON), and
the problem.

Mission files arrive as uploads, so every reader also bounds what a small hostile file can cost: readers stop
at the first checkpoint past :data:`~missions.model.MAX_CHECKPOINTS`, JSON and YAML nesting is capped at
:data:`MAX_NESTING`, YAML anchors/aliases and GPX DTDs (the ways a few hundred bytes expand to gigabytes) are
refused before anything is expanded, and a YAML file is capped at :data:`YAML_MAX_NODES` nodes.
"""

from __future__ import annotations

import yaml

from missions.readers.common import MAX_NESTING
from missions.readers.csv_rows import read_csv
from missions.readers.formats import FORMATS, detect_format, load_mission, parse_mission
from missions.readers.gpx import read_gpx
from missions.readers.native_yaml import MAX_TIME_LIMIT_S, read_yaml
from missions.readers.qgc_plan import read_qgc_plan
from missions.readers.sdk_json import read_sdk_json
from missions.readers.yaml_loading import YAML_MAX_NODES

#: the C parser (libyaml) where PyYAML was built with it: the same events, several times faster; every YAML
#: read looks it up here, so setting this one name picks the parser for all of them
_YAML_LOADER: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

__all__ = [
    "FORMATS",
    "MAX_NESTING",
    "MAX_TIME_LIMIT_S",
    "YAML_MAX_NODES",
    "detect_format",
    "load_mission",
    "parse_mission",
    "read_csv",
    "read_gpx",
    "read_qgc_plan",
    "read_sdk_json",
    "read_yaml",
]
