"""The mission suite's streamed results file, ``runs.jsonl``: one JSON line per finished run.

Each run's line is appended and fsync'd the moment the run ends, by the one process that drives the
sweep (local or on Ray), so a sweep that is killed keeps every run that finished, and the next sweep into
the same folder skips them. ``missions.json``, ``missions.md`` and ``missions.png`` are built from this file
at the end. A line is ``{"key", "config", "row"}`` for a run that ended, or ``{"key", "config", "error",
"traceback"}`` for one that raised; the last line of a key wins, so a retried run supersedes its error.

A run's key (:func:`run_key`) hashes everything that decides what the run does: the mission, the cell
(scenario, seed, perception and latency, strategy, control mode), the run options, and the code of the
``genie`` and ``missions`` packages. The same command on the same code therefore finds its finished runs,
while a changed option or a code change runs them again instead of reporting stale results.
"""

from __future__ import annotations

import datetime as dt
import functools
import hashlib
import json
import os
import socket
import traceback
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np

from genie.evaluation.options import RunOptions
from missions import Mission

RESULTS_FILE = "runs.jsonl"

#: run options that change where a run writes or how it records, not what it does
_NOT_IN_KEY = frozenset({"out_dir", "rrd", "rrd_frame_every_s", "rrd_frame_width", "vlm", "sim_transport"})


@functools.cache
def code_fingerprint() -> str:
    """A hash of every file of the ``genie`` and ``missions`` packages (code, bundled scenarios, rules,
    weights): what a run's result depends on besides its options. Computed once a process."""
    import genie
    import missions

    h = hashlib.sha256()
    for package in (genie, missions):
        root = Path(package.__file__).parent
        for path in sorted(root.rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts:
                h.update(path.relative_to(root.parent).as_posix().encode())
                h.update(path.read_bytes())
    return h.hexdigest()[:16]


def run_key(mission: Mission, opts: RunOptions, config: dict[str, Any]) -> str:
    """The stable id of one run of the suite (see the module docstring for what goes into it)."""
    options = {f.name: getattr(opts, f.name) for f in fields(opts) if f.name not in _NOT_IN_KEY}
    options["vlm"] = opts.vlm is not None
    blob = {"mission": mission.to_dict(), "config": config, "options": options, "code": code_fingerprint()}
    return hashlib.sha256(json.dumps(blob, sort_keys=True, default=str).encode()).hexdigest()[:20]


def row_entry(key: str, config: dict[str, Any], row: dict[str, Any]) -> dict[str, Any]:
    """The line of a run that ended (whatever its status: completed, timeout, stuck)."""
    return {"key": key, "config": config, "row": row, **_stamp()}


def error_entry(key: str, config: dict[str, Any], exc: BaseException) -> dict[str, Any]:
    """The line of a run that raised, so the sweep goes on and the error is on record; it runs again next
    time, since only rows count as finished."""
    tb = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return {"key": key, "config": config, "error": f"{type(exc).__name__}: {exc}", "traceback": tb, **_stamp()}


def _stamp() -> dict[str, Any]:
    """Where and when the run ended: on a cluster, which node and worker to look at."""
    now = dt.datetime.now(dt.UTC).isoformat(timespec="seconds")
    return {"host": socket.gethostname(), "pid": os.getpid(), "finished": now}


class ResultsLog:
    """Append-only JSON Lines file of run entries; safe against being killed between or during writes."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._drop_torn_tail()

    def read(self) -> dict[str, dict[str, Any]]:
        """Every key's last entry. Lines that do not parse (none, unless edited by hand) are skipped."""
        entries: dict[str, dict[str, Any]] = {}
        if not self.path.exists():
            return entries
        with self.path.open(encoding="utf-8") as f:
            for line in f:
                try:
                    entry = json.loads(line)
                except json.JSONDecodeError:
                    continue
                if isinstance(entry, dict) and "key" in entry:
                    entries[entry["key"]] = entry
        return entries

    def finished(self) -> dict[str, dict[str, Any]]:
        """The entries of runs that ended with a row: what a resumed sweep does not run again."""
        return {k: e for k, e in self.read().items() if "row" in e}

    def append(self, entry: dict[str, Any]) -> None:
        """Write one entry as one line in a single append, and fsync it before returning."""
        data = (json.dumps(entry, default=json_default) + "\n").encode()
        created = not self.path.exists()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view) :]
            os.fsync(fd)
        finally:
            os.close(fd)
        if created:
            _fsync_dir(self.path.parent)

    def clear(self) -> None:
        """Forget every run (a sweep that was asked not to resume)."""
        self.path.unlink(missing_ok=True)

    def _drop_torn_tail(self) -> None:
        """Cut a last line a kill left half-written, so the next append starts on a line of its own."""
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            with self.path.open("r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)
                f.flush()
                os.fsync(f.fileno())


def _fsync_dir(folder: Path) -> None:
    """Make a new file's directory entry durable too (a no-op where directories cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def json_default(o: Any) -> Any:
    """JSON for what run records hold besides plain types: numpy scalars and arrays, anything else as text."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)
