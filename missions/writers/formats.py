"""Which writer serves which format name (the names of :data:`missions.readers.FORMATS`), with the file
extension and media type an exported file gets."""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Callable

from missions.model import Mission
from missions.readers.formats import FORMATS
from missions.writers.csv_rows import write_csv
from missions.writers.gpx import write_gpx
from missions.writers.native_yaml import write_yaml
from missions.writers.qgc_plan import write_qgc_plan
from missions.writers.sdk_json import write_sdk_json

WRITERS: dict[str, Callable[[Mission], str]] = {
    "sdk-json": write_sdk_json,
    "gpx": write_gpx,
    "qgc-plan": write_qgc_plan,
    "csv": write_csv,
    "yaml": write_yaml,
}
#: the extension :func:`missions.readers.detect_format` maps back to the same format
EXTENSIONS = {"sdk-json": ".json", "gpx": ".gpx", "qgc-plan": ".plan", "csv": ".csv", "yaml": ".yaml"}
CONTENT_TYPES = {
    "sdk-json": "application/json",
    "gpx": "application/gpx+xml",
    "qgc-plan": "application/json",
    "csv": "text/csv; charset=utf-8",
    "yaml": "application/yaml",
}
assert set(WRITERS) == set(FORMATS) == set(EXTENSIONS) == set(CONTENT_TYPES)


def write_mission(mission: Mission, fmt: str) -> str:
    """``mission`` as the text of a ``fmt`` file; ValueError for a format no writer knows."""
    writer = WRITERS.get(fmt)
    if writer is None:
        raise ValueError(f"unknown mission format {fmt!r}; known: {', '.join(FORMATS)}")
    return writer(mission)


def export_filename(name: str, fmt: str) -> str:
    """A plain ASCII file name for ``name`` in ``fmt`` (``Campus loop`` → ``campus_loop.gpx``): safe in a
    Content-Disposition header and on every file system, and its extension reads back as the same format."""
    ascii_name = unicodedata.normalize("NFKD", name).encode("ascii", "ignore").decode()
    stem = re.sub(r"[^A-Za-z0-9]+", "_", ascii_name).strip("_").lower()[:80] or "mission"
    return stem + EXTENSIONS[fmt]
