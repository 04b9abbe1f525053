"""Mission uploads: size limit, format detection, the ``missions`` readers' validation, and the rule that a
mission file may name only bundled rules and scenarios (a request never chooses a path on this machine).
Missions drawn in the dashboard go through the same checkpoint checks, and are stored as native YAML.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import PurePath
from typing import TYPE_CHECKING

from backend.models import Mission as MissionRow
from missions import Mission, MissionCheckpoint, MissionError, detect_format, load_rules, parse_mission
from missions.readers import MAX_TIME_LIMIT_S
from missions.readers.common import finish_mission, make_checkpoint
from missions.writers import export_filename, write_mission

if TYPE_CHECKING:
    from backend.schemas import MissionEdit

_SAFE_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


class UploadError(ValueError):
    """A rejected upload; ``status`` is the HTTP status to answer with."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def safe_filename(name: str | None) -> str:
    """The base name of an uploaded file, stripped of any folders and odd characters."""
    base = PurePath((name or "").replace("\\", "/")).name
    base = re.sub(r"[^A-Za-z0-9_.() -]", "_", base).strip(" .")
    return base[:120] or "mission"


def bundled_scenarios() -> list[str]:
    from genie.sim.scenarios import bundled

    return list(bundled())


def _check_bundled(mission: Mission, source: str) -> None:
    for what, value in (("rules", mission.rules), ("scenario", mission.scenario)):
        if value is None:
            continue
        if not _SAFE_NAME.match(value) or "/" in value or value.startswith("."):
            raise UploadError(422, f"{source}: {what}: must name a bundled {what} file, not a path ({value!r})")
    try:
        load_rules(mission.rules)
    except Exception as exc:
        raise UploadError(422, f"{source}: rules: {exc}") from None
    if mission.scenario is not None:
        names = bundled_scenarios()
        if not any(mission.scenario in (n, n.split("_", 1)[-1]) for n in names):
            raise UploadError(
                422, f"{source}: scenario: no bundled scenario {mission.scenario!r}; bundled: {', '.join(names)}"
            )


def parse_upload(filename: str | None, raw: bytes, max_bytes: int) -> tuple[Mission, str, str]:
    """Validate an upload → (mission, safe file name, format). Raises :class:`UploadError`."""
    name = safe_filename(filename)
    if len(raw) > max_bytes:
        raise UploadError(413, f"{name}: file is too large: {len(raw)} bytes (at most {max_bytes})")
    if not raw.strip():
        raise UploadError(422, f"{name}: the file is empty")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise UploadError(422, f"{name}: not UTF-8 text (byte {exc.start})") from None
    if "\x00" in text:
        raise UploadError(422, f"{name}: binary file (NUL bytes), not a mission")
    try:
        fmt = detect_format(name, text)
        mission = parse_mission(text, fmt, name)
    except MissionError as exc:
        raise UploadError(422, str(exc)) from None
    except (ValueError, TypeError, KeyError, RecursionError) as exc:  # a reader's surprise is still a 422
        raise UploadError(422, f"{name}: could not be read as {PurePath(name).suffix or 'a mission'}: {exc}") from None
    _check_bundled(mission, name)
    return mission, name, fmt


def mission_from_edit(body: MissionEdit, source: str = "mission") -> Mission:
    """The checkpoints and fields the editor sent, checked as the readers check a file (ranges, radii, count)
    and as an upload is (bundled rules and scenario only). Raises :class:`UploadError` (422) naming the field."""
    name = body.name.strip()
    if not name:
        raise UploadError(422, f"{source} (name): must not be empty")
    if not 0 < body.radius_m <= 500:
        raise UploadError(422, f"{source} (radius_m): must be in (0, 500], got {body.radius_m:g}")
    if body.time_limit_s is not None and not 0 < body.time_limit_s <= MAX_TIME_LIMIT_S:
        raise UploadError(
            422, f"{source} (time_limit_s): must be in (0, {MAX_TIME_LIMIT_S:g}] seconds, got {body.time_limit_s:g}"
        )
    try:
        cps = [
            make_checkpoint(
                source, i + 1, c.lat, c.lon, fld=f"checkpoints[{i}]", name=c.name.strip(), radius_m=c.radius_m
            )
            for i, c in enumerate(body.checkpoints)
        ]
        mission = finish_mission(
            source,
            "yaml",
            cps,
            name=name,
            description=body.description,
            radius_m=body.radius_m,
            points=body.points,
            rules=body.rules,
            time_limit_s=body.time_limit_s,
            scenario=body.scenario or None,
        )
    except MissionError as exc:
        raise UploadError(422, str(exc)) from None
    _check_bundled(mission, source)
    return mission


def edited_row(mission: Mission) -> MissionRow:
    """A drawn mission's row: its "original file" is the native YAML the export would give."""
    return to_row(mission, export_filename(mission.name, "yaml"), "yaml", write_mission(mission, "yaml").encode())


def to_row(mission: Mission, filename: str, fmt: str, raw: bytes) -> MissionRow:
    return MissionRow(
        name=mission.name[:200] or filename,
        description=mission.description,
        filename=filename,
        format=fmt,
        sha256=hashlib.sha256(raw).hexdigest(),
        original=raw,
        checkpoints=[
            {"sequence": c.sequence, "lat": c.latitude, "lon": c.longitude, "name": c.name, "radius_m": c.radius_m}
            for c in mission.checkpoints
        ],
        points=mission.points,
        radius_m=mission.radius_m,
        rules=mission.rules,
        time_limit_s=mission.time_limit_s,
        scenario=mission.scenario,
    )


def from_row(row: MissionRow) -> Mission:
    """The domain mission the navigator and the scorer use, rebuilt from the stored row."""
    cps = [
        MissionCheckpoint(
            sequence=int(c["sequence"]),
            latitude=float(c["lat"]),
            longitude=float(c["lon"]),
            name=c.get("name") or "",
            radius_m=c.get("radius_m"),
        )
        for c in row.checkpoints
    ]
    return Mission(
        name=row.name,
        checkpoints=cps,
        description=row.description,
        radius_m=row.radius_m,
        points=row.points,
        rules=row.rules,
        time_limit_s=row.time_limit_s,
        scenario=row.scenario,
        source=row.filename,
        format=row.format,
    )
