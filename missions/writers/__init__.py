"""Mission writers: the inverse of :mod:`missions.readers`, one module per format.

``parse_mission(write_mission(m, fmt), fmt)`` gives back ``m``'s checkpoints (order, latitude/longitude
exactly: floats are written with ``repr``), and whatever else the format can carry; each module's docstring
says what its format cannot hold and what the reader assumes instead. The server's export route and the
dashboard's editor go through :func:`write_mission`.
"""

from __future__ import annotations

from missions.writers.csv_rows import write_csv
from missions.writers.formats import CONTENT_TYPES, EXTENSIONS, export_filename, write_mission
from missions.writers.gpx import write_gpx
from missions.writers.native_yaml import write_yaml
from missions.writers.qgc_plan import write_qgc_plan
from missions.writers.sdk_json import write_sdk_json

__all__ = [
    "CONTENT_TYPES",
    "EXTENSIONS",
    "export_filename",
    "write_csv",
    "write_gpx",
    "write_mission",
    "write_qgc_plan",
    "write_sdk_json",
    "write_yaml",
]
