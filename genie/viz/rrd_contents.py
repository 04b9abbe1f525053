"""What a ``.rrd`` recording holds, read back with the ``rerun`` CLI (``rerun rrd print -vv``): per entity,
its rows, archetypes and timelines. For checks of a recording against its run record, and for size reports."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

_CHUNK = re.compile(r"^Chunk\(\S+\) with (\d+) rows \([^)]*\) - (\S+) - ")
_INDEX = re.compile(r"index_name: (\w+)")
_ARCHETYPE = re.compile(r"archetype: (\w+)")


@dataclass
class EntityContents:
    rows: int = 0
    chunks: int = 0
    archetypes: set[str] = field(default_factory=set)
    timelines: set[str] = field(default_factory=set)


def rerun_cli() -> str:
    return shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))


def read_contents(path: str | Path, timeout_s: float = 120.0) -> dict[str, EntityContents]:
    """Entity path → what the recording holds for it (the blueprint's entities included)."""
    out = subprocess.run(
        [rerun_cli(), "rrd", "print", "-vv", str(path)], check=True, capture_output=True, text=True, timeout=timeout_s
    ).stdout
    entities: dict[str, EntityContents] = {}
    current: EntityContents | None = None
    for line in out.splitlines():
        m = _CHUNK.match(line)
        if m:
            current = entities.setdefault(m.group(2), EntityContents())
            current.rows += int(m.group(1))
            current.chunks += 1
            continue
        if current is not None:
            current.timelines.update(_INDEX.findall(line))
            current.archetypes.update(_ARCHETYPE.findall(line))
    for e in entities.values():
        e.timelines.discard("log_time")  # the SDK's wall clock, on every row
    return entities
