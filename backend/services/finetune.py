"""Fine-tuning the ground model on a labelled set, as a job beside the server.

Why a separate process: fitting holds a CPU and the interpreter for seconds to minutes; in the server it
would stall the API and the e-stop's event loop. The job is ``python -m backend.services.finetune``, at a
lower priority, and writes its progress to ``progress.json`` in its folder (``<data_dir>/finetune/<id>/``),
which the server reads when the page polls. Cancel terminates it. One job runs at a time.

The training is ``genie train-ground``'s (pixels drawn by :func:`genie.perception.ground.fit.pixel_set`
from the set's ``dev`` split, the same standardised MLP), started from the shipped weights and advanced
one epoch per step so the loss can be shown as it goes; the result is ``weights.npz``, usable with
``GENIE_GROUND_WEIGHTS``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import threading
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

PROGRESS = "progress.json"
FINAL = ("done", "failed", "cancelled")


def write_progress(out: Path, **state: Any) -> None:
    tmp = out / (PROGRESS + ".tmp")
    tmp.write_text(json.dumps(state))
    os.replace(tmp, out / PROGRESS)


def read_progress(out: Path) -> dict[str, Any]:
    try:
        return json.loads((out / PROGRESS).read_text())
    except (OSError, ValueError):
        return {}


# -- the job process --------------------------------------------------------------------------------------


def train(root: Path, out: Path, steps: int, pixels_per_frame: int, seed: int = 0) -> int:
    """Fit and report each step's loss; the weights are written at the end."""
    import numpy as np
    from sklearn.neural_network import MLPClassifier

    from genie.perception.data import split_samples
    from genie.perception.ground.features import NAMES
    from genie.perception.ground.fit import FitConfig, pixel_set
    from genie.perception.ground.mlp import PixelClassifier
    from genie.perception.ground.model import WEIGHTS

    state: dict[str, Any] = {"state": "loading", "step": 0, "steps": steps, "loss": [], "set": str(root)}
    write_progress(out, **state)
    samples = split_samples(root, "dev") if (root / "splits" / "dev.txt").is_file() else []
    if not samples:
        samples = split_samples(root, "all")
    if not samples:
        write_progress(out, **{**state, "state": "failed", "error": "the set has no labelled frames"})
        return 1
    cfg = FitConfig(pixels_per_frame=pixels_per_frame, seed=seed)
    x, y, w, _ = pixel_set(samples, [], cfg)
    start = PixelClassifier.load(WEIGHTS) if WEIGHTS.is_file() else None
    if start is not None and tuple(start.features) != tuple(NAMES):
        start = None
    mean = start.mean if start is not None else x.mean(axis=0)
    scale = start.scale if start is not None else np.maximum(x.std(axis=0), 1e-6)
    xs = (x - mean) / scale
    pos, neg = max(float(w[y].sum()), 1e-6), max(float(w[~y].sum()), 1e-6)
    balanced = w * np.where(y, 0.5 / pos, 0.5 / neg) * len(y)
    hidden = tuple(a.shape[1] for a in start.weights[:-1]) if start is not None else cfg.hidden
    clf = MLPClassifier(hidden_layer_sizes=hidden, alpha=cfg.alpha, random_state=seed, batch_size=256)
    with warnings.catch_warnings():  # a two-pixel batch only builds the layers
        warnings.simplefilter("ignore", UserWarning)
        clf.partial_fit(xs[:2], y[:2], classes=np.array([False, True]))
    if start is not None:  # fine-tune: from the shipped weights, not from scratch
        clf.coefs_ = [a.astype(np.float64) for a in start.weights]
        clf.intercepts_ = [b.astype(np.float64) for b in start.biases]
    state.update(state="running", frames=len(samples), pixels=int(len(y)), start="shipped" if start else "scratch")
    for step in range(1, steps + 1):
        clf.partial_fit(xs, y, sample_weight=balanced)
        state["loss"].append(round(float(clf.loss_), 5))
        state["step"] = step
        write_progress(out, **state)
    result = PixelClassifier(
        mean.astype(np.float32),
        scale.astype(np.float32),
        tuple(c.astype(np.float32) for c in clf.coefs_),
        tuple(b.astype(np.float32) for b in clf.intercepts_),
        NAMES,
        {"fine_tuned_on": str(root), "frames": len(samples), "steps": steps, "loss": state["loss"]},
    )
    result.save(out / "weights.npz")
    write_progress(out, **{**state, "state": "done", "weights": str(out / "weights.npz")})
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m backend.services.finetune")
    p.add_argument("root", type=Path)
    p.add_argument("out", type=Path)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--pixels-per-frame", type=int, default=1200)
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(OSError):
        os.nice(10)  # behind the API and the run workers
    try:
        return train(a.root, a.out, a.steps, a.pixels_per_frame)
    except Exception as exc:
        prev = read_progress(a.out)
        write_progress(a.out, **{**prev, "state": "failed", "error": f"{type(exc).__name__}: {exc}"})
        return 1


# -- the server's side ------------------------------------------------------------------------------------


@dataclass
class Job:
    id: int
    set: str
    steps: int
    out: Path
    proc: subprocess.Popen
    started: float = field(default_factory=time.time)
    cancelled: bool = False

    def view(self) -> dict[str, Any]:
        p = read_progress(self.out)
        code = self.proc.poll()
        state = p.get("state", "starting")
        if self.cancelled:
            state = "cancelled"
        elif code is not None and state not in FINAL:
            state = "failed"
            p.setdefault("error", f"the job ended with exit code {code}")
        return {
            "id": self.id,
            "set": self.set,
            "state": state,
            "step": int(p.get("step", 0)),
            "steps": self.steps,
            "loss": list(p.get("loss", [])),
            "frames": p.get("frames"),
            "pixels": p.get("pixels"),
            "weights": p.get("weights") if state == "done" else None,
            "error": p.get("error"),
            "started": self.started,
        }


class JobError(RuntimeError):
    pass


class FineTuneJobs:
    """The server's fine-tune jobs (in memory; their folders stay on disk)."""

    def __init__(self, data_dir: Path) -> None:
        self.dir = data_dir / "finetune"
        self.jobs: dict[int, Job] = {}
        self._lock = threading.Lock()

    def start(self, set_root: Path, name: str, steps: int, pixels_per_frame: int = 1200) -> Job:
        with self._lock:
            # a job that has written its result is finished even while its interpreter is still exiting
            busy = [j for j in self.jobs.values() if j.proc.poll() is None and j.view()["state"] not in FINAL]
            if busy:
                raise JobError(f"fine-tune job {busy[0].id} is still running (cancel it or wait)")
            job_id = max([0, *self.jobs, *self._on_disk()]) + 1
            out = self.dir / str(job_id)
            out.mkdir(parents=True, exist_ok=True)
            root = Path(__file__).resolve().parents[2]
            cmd = [sys.executable, "-m", "backend.services.finetune", str(set_root.resolve()), str(out.resolve())]
            cmd += ["--steps", str(steps), "--pixels-per-frame", str(pixels_per_frame)]
            log = open(out / "job.log", "wb")  # noqa: SIM115 (the child keeps it)
            env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
            proc = subprocess.Popen(cmd, cwd=root, stdout=log, stderr=subprocess.STDOUT, env=env)
            log.close()
            job = Job(job_id, name, steps, out, proc)
            self.jobs[job_id] = job
            return job

    def get(self, job_id: int) -> Job | None:
        return self.jobs.get(job_id)

    def cancel(self, job_id: int) -> Job | None:
        job = self.jobs.get(job_id)
        if job is None:
            return None
        if job.proc.poll() is None and job.view()["state"] not in FINAL:
            job.cancelled = True
            job.proc.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):
                job.proc.wait(timeout=5)
            if job.proc.poll() is None:
                job.proc.kill()
        return job

    def shutdown(self) -> None:
        for job_id in list(self.jobs):
            self.cancel(job_id)
        for job in self.jobs.values():  # a finished one may still be exiting
            with contextlib.suppress(subprocess.TimeoutExpired):
                job.proc.wait(timeout=5)

    def _on_disk(self) -> list[int]:
        if not self.dir.is_dir():
            return []
        return [int(p.name) for p in self.dir.iterdir() if p.name.isdigit()]


if __name__ == "__main__":
    raise SystemExit(main())
