"""Which mission formats exist and how a file reaches its reader: by extension (a ``.json`` that says it is a
QGroundControl plan is one), after the size and encoding checks every upload gets before any parsing."""

from __future__ import annotations

from pathlib import Path

from missions.model import MAX_FILE_BYTES, Mission, MissionError
from missions.readers.csv_rows import read_csv
from missions.readers.gpx import read_gpx
from missions.readers.native_yaml import read_yaml
from missions.readers.qgc_plan import read_qgc_plan
from missions.readers.sdk_json import read_sdk_json

FORMATS = ("sdk-json", "gpx", "qgc-plan", "csv", "yaml")
_EXT = {".json": "sdk-json", ".gpx": "gpx", ".plan": "qgc-plan", ".csv": "csv", ".yaml": "yaml", ".yml": "yaml"}


def detect_format(path: str | Path, text: str | None = None) -> str:
    """By extension; ``.json`` content with ``fileType: Plan`` is a QGroundControl plan."""
    ext = Path(path).suffix.lower()
    fmt = _EXT.get(ext)
    if fmt is None:
        raise MissionError(str(path), f"unknown mission file type {ext or '(none)'!r}; known: {', '.join(_EXT)}")
    if fmt == "sdk-json" and text and '"fileType"' in text[:2000] and '"Plan"' in text[:2000]:
        return "qgc-plan"
    return fmt


def load_mission(path: str | Path, fmt: str | None = None) -> Mission:
    """Read and validate a mission file of any supported format."""
    p = Path(path)
    source = str(p)
    if not p.is_file():
        raise MissionError(source, "file not found")
    size = p.stat().st_size
    if size > MAX_FILE_BYTES:
        raise MissionError(source, f"file is too large: {size} bytes (at most {MAX_FILE_BYTES})")
    raw = p.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MissionError(source, f"not UTF-8 text (byte {exc.start})") from None
    return parse_mission(text, fmt or detect_format(p, text), source)


def parse_mission(text: str, fmt: str, source: str = "<text>") -> Mission:
    """Parse mission text in ``fmt`` (one of :data:`FORMATS`); uploads go through here too."""
    if len(text.encode("utf-8", "ignore")) > MAX_FILE_BYTES:
        raise MissionError(source, f"mission text is too large (at most {MAX_FILE_BYTES} bytes)")
    readers = {
        "sdk-json": read_sdk_json,
        "gpx": read_gpx,
        "qgc-plan": read_qgc_plan,
        "csv": read_csv,
        "yaml": read_yaml,
    }
    if fmt not in readers:
        raise MissionError(source, f"unknown mission format {fmt!r}; known: {', '.join(FORMATS)}")
    return readers[fmt](text, source)
