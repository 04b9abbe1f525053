"""The camera frames a run saw, kept for labelling: one downscaled JPEG per planning cycle in
``<data_dir>/runs/<id>/frames/``, within a size budget.

Why a thread and a tiny queue: the control loop hands a frame over without waiting and a full queue
drops it, so encoding and a slow disk cost kept frames, never loop time. Past half the budget only every
2nd cycle is kept, past three quarters every 4th, and so on; at the budget the store stops. ``info.json``
says how many were kept, dropped and thinned, and whether the budget was hit.

Layout: ``index.jsonl`` (one ``{"i", "t", "file", "w", "h"}`` per kept frame), ``info.json`` (robot,
camera profile, budget, counts), ``NNNNNN.jpg``.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

if TYPE_CHECKING:
    from backend.services.run.spec import WorkerSpec

log = logging.getLogger("genie.run_worker")

INDEX, INFO = "index.jsonl", "info.json"


@dataclass(frozen=True)
class FrameBudget:
    """How much of a run's camera is kept (``GENIE_RUN_FRAMES_*``)."""

    max_bytes: int = 64 * 1024 * 1024
    width: int = 320
    quality: int = 80


def stride_for(used: int, budget: int) -> int | None:
    """Keep every k-th cycle: 1 below half the budget, 2 below 3/4, 4 below 7/8 …; None at the budget."""
    if used >= budget:
        return None
    k = 1
    while used >= budget * (1.0 - 0.5 / k) and k < 64:
        k *= 2
    return k


def encode(rgb: np.ndarray, width: int, quality: int) -> tuple[bytes, int, int]:
    """RGB → downscaled JPEG bytes (never upscaled), with its size."""
    h, w = rgb.shape[:2]
    if w > width:
        nh = max(1, round(h * width / w))
        rgb = cv2.resize(rgb, (width, nh), interpolation=cv2.INTER_AREA)
        h, w = nh, width
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return buf.tobytes(), w, h


class FrameStore:
    """Writes a run's frames from its own thread; :meth:`offer` never blocks."""

    def __init__(
        self,
        folder: str | Path,
        budget: FrameBudget,
        meta: dict[str, Any],
        on_budget: Callable[[dict], None] | None = None,
    ) -> None:
        self.dir = Path(folder)
        self.budget = budget
        self.meta = dict(meta)
        self.on_budget = on_budget
        self.q: queue.Queue = queue.Queue(maxsize=4)
        self.kept = self.bytes = self.dropped_busy = self.thinned = self.cycles = 0
        self.stride = 1
        self.stopped = False
        self._told = False
        self.thread = threading.Thread(target=self._main, daemon=True, name="genie-frames")

    def start(self) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        self._write_info()
        self.thread.start()

    def offer(self, t: float, rgb: np.ndarray) -> None:
        """One cycle's camera frame (the caller's array is not modified); dropped when the writer is behind."""
        if self.stopped:
            return
        try:
            self.q.put_nowait((t, rgb))
        except queue.Full:
            self.dropped_busy += 1

    def close(self, timeout_s: float = 5.0) -> None:
        with contextlib.suppress(queue.Full):
            self.q.put(None, timeout=timeout_s)
        self.thread.join(timeout=timeout_s)
        with contextlib.suppress(OSError):
            self._write_info()

    def info(self) -> dict[str, Any]:
        return {
            **self.meta,
            "max_bytes": self.budget.max_bytes,
            "width": self.budget.width,
            "kept": self.kept,
            "bytes": self.bytes,
            "cycles": self.cycles,
            "dropped_busy": self.dropped_busy,
            "thinned": self.thinned,
            "stride": self.stride,
            "budget_reached": self.stopped,
        }

    def _write_info(self) -> None:
        tmp = self.dir / (INFO + ".tmp")
        tmp.write_text(json.dumps(self.info(), indent=1))
        os.replace(tmp, self.dir / INFO)

    def _main(self) -> None:
        with open(self.dir / INDEX, "a", encoding="utf-8") as index:
            while True:
                item = self.q.get()
                if item is None:
                    return
                try:
                    self._one(index, *item)
                except Exception:
                    log.exception("keeping a run frame failed")

    def _one(self, index: Any, t: float, rgb: np.ndarray) -> None:
        self.cycles += 1
        k = stride_for(self.bytes, self.budget.max_bytes)
        if k is None:
            self._stop()
            return
        if k != self.stride:
            self.stride = k
            self._tell("thinned")
        if (self.cycles - 1) % k:
            self.thinned += 1
            return
        data, w, h = encode(np.asarray(rgb), self.budget.width, self.budget.quality)
        if self.bytes + len(data) > self.budget.max_bytes:
            self._stop()
            return
        name = f"{self.kept:06d}.jpg"
        (self.dir / name).write_bytes(data)
        index.write(json.dumps({"i": self.kept, "t": round(float(t), 3), "file": name, "w": w, "h": h}) + "\n")
        index.flush()
        self.kept += 1
        self.bytes += len(data)
        if self.kept % 50 == 0:
            self._write_info()

    def _stop(self) -> None:
        self.stopped = True
        self._write_info()
        self._tell("stopped")

    def _tell(self, what: str) -> None:
        if self.on_budget is not None:
            with contextlib.suppress(Exception):
                self.on_budget({"frames": what, "stride": self.stride, "kept": self.kept, "bytes": self.bytes})


def store_for_run(spec: WorkerSpec, event: Callable[[str, dict], None]) -> FrameStore | None:
    """A run's store, started, with its robot and camera profile (the labels' provenance); a folder that
    cannot be made costs the frames, never the run."""
    sup = spec.supervision
    if spec.frames_dir is None or sup.frames_max_mb <= 0:
        return None
    meta = {
        "run_id": spec.run_id,
        "robot": spec.rover_id,
        "profile": spec.profile.name,
        "perception": spec.options.perception,
        "scenario": spec.scenario,
    }
    budget = FrameBudget(max_bytes=int(sup.frames_max_mb * 1024 * 1024), width=sup.frames_width)
    store = FrameStore(spec.frames_dir, budget, meta, on_budget=lambda d: event("frames_budget", d))
    try:
        store.start()
    except OSError as exc:
        event("frames_off", {"error": f"{type(exc).__name__}: {exc}"})
        return None
    return store


def read_index(folder: str | Path) -> list[dict[str, Any]]:
    """The kept frames in order (a torn last line from a killed worker is skipped)."""
    path = Path(folder) / INDEX
    out: list[dict[str, Any]] = []
    if not path.is_file():
        return out
    for line in path.read_text(encoding="utf-8").splitlines():
        with contextlib.suppress(ValueError):
            rec = json.loads(line)
            if isinstance(rec, dict) and "file" in rec:
                out.append(rec)
    return out


def read_info(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / INFO
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
