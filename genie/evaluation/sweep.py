"""Running the suite's runs and recording each one as it finishes: one code path for every backend.

:func:`sweep` skips the runs the results file already holds (resume), hands the rest to a backend — here
(:func:`run_local`: in this process, or in ``jobs`` worker processes) or on a Ray cluster
(:func:`genie.evaluation.ray_runner.run_on_ray`) — and appends each entry the backend reports to the file
the moment it comes, updating the progress bar. Every backend runs a run with :func:`execute`, which turns
an exception into an error entry, so one failing run never ends the sweep.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from genie.evaluation.cores import pin_threads
from genie.evaluation.options import RunOptions
from genie.evaluation.results_log import ResultsLog, error_entry, row_entry
from missions import Mission

if TYPE_CHECKING:
    from tqdm import tqdm

#: a backend runs every given run and calls the callback with each one's entry as it finishes
Backend = Callable[[Sequence["Run"], Callable[[dict[str, Any]], None]], None]


@dataclass(frozen=True)
class Run:
    """One cell of the suite, ready to run anywhere: its key in the results file, mission, options and the
    configuration columns of its row."""

    key: str
    mission: Mission
    opts: RunOptions
    config: dict[str, Any]


def row_of(record: dict[str, Any], config: dict[str, Any]) -> dict[str, Any]:
    """A suite row: a run record (:func:`genie.evaluation.runner.run_mission`) flattened beside its cell."""
    res, score, truth = record["result"], record["score"], record.get("sim_truth") or {}
    return {
        **config,
        "status": res["status"],
        "checkpoints": f"{res['checkpoints_reached']}/{res['checkpoints_total']}",
        "checkpoints_reached": res["checkpoints_reached"],
        "checkpoints_total": res["checkpoints_total"],
        "score": score["score"],
        "max_score": score["max_score"],
        "normalized": score["normalized"],
        "interventions": score["interventions"],
        "interventions_requested": res["interventions_requested"],
        "collisions": truth.get("collisions"),
        "flipped": bool(truth.get("flipped", res["flipped"])),
        "time_s": round(res["elapsed_s"], 1),
        "distance_m": round(res["distance_m"], 1),
        "odometer_m": None if truth.get("odometer_m") is None else round(truth["odometer_m"], 1),
        "longest_moving_gap_s": truth.get("longest_moving_gap_s"),
        "guard_stops": res["guard_stops"],
        "recoveries": res["recoveries"],
        "plans": res["plans"],
        "wall_s": record["wall_s"],
    }


def execute(run: Run, threads: int | None = None) -> dict[str, Any]:
    """Run one cell where this is called and return its results-file entry: the row, or the error it raised.

    ``threads`` pins the process's torch/BLAS/OpenCV pools first (a worker process or Ray task sharing the
    machine with others); None leaves them as they are. A top-level function, so workers can import it.
    """
    from genie.evaluation.runner import run_mission

    if threads:
        pin_threads(threads)
    try:
        return row_entry(run.key, run.config, row_of(run_mission(run.mission, run.opts), run.config))
    except Exception as exc:
        return error_entry(run.key, run.config, exc)


def local_backend(jobs: int, threads: int | None = None) -> Backend:
    """Runs in this process (``jobs`` <= 1, threads left alone) or in ``jobs`` spawned worker processes,
    each pinned to ``threads`` (default: an equal share of this machine's cores)."""
    if jobs > 1 and threads is None:
        threads = max(1, (os.cpu_count() or 1) // jobs)
    return lambda runs, done: run_local(runs, done, jobs, threads)


def run_local(
    runs: Sequence[Run], done: Callable[[dict[str, Any]], None], jobs: int, threads: int | None = None
) -> None:
    """Run every run here or in ``jobs`` worker processes, calling ``done`` with each entry as it finishes."""
    if jobs <= 1:
        for run in runs:
            done(execute(run, threads))
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"))
    try:
        futures = {pool.submit(execute, run, threads): run for run in runs}
        for f in as_completed(futures):
            run = futures[f]
            try:
                entry = f.result()
            except Exception as exc:  # the worker died (killed, out of memory): the run's error, not the sweep's
                entry = error_entry(run.key, run.config, exc)
            done(entry)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)  # Ctrl-C: queued runs never start; finished are on file
        raise
    pool.shutdown()


def sweep(
    runs: Sequence[Run], log: ResultsLog, backend: Backend, progress: bool = True, resume: bool = True
) -> dict[str, dict[str, Any]]:
    """Run what the results file lacks and record each entry as it comes; returns every run's entry by key.

    With ``resume`` the runs the file already holds a row for are not run again (errors are retried);
    without it the file is emptied first. The backend is not called when nothing is left to run. The
    progress bar counts the runs already on file as done, and says when the file holds runs of other cells,
    options or code (kept, not reported: a changed option or code change reruns a cell).
    """
    if not resume:
        log.clear()
    entries = log.finished()
    todo = list({run.key: run for run in runs if run.key not in entries}.values())  # a cell listed twice runs once
    keys = {run.key for run in runs}
    bar = _bar(len(keys), len(keys) - len(todo)) if progress else None
    others = len(set(log.read()) - keys)
    if bar is not None and others:
        bar.write(f"{log.path}: keeps {others} run(s) of other options or code, not reported here")

    def done(entry: dict[str, Any]) -> None:
        log.append(entry)
        entries[entry["key"]] = entry
        if bar is not None:
            c = entry["config"]
            result = f"{entry['row']['normalized']:.2f}" if "row" in entry else "error"
            bar.set_postfix_str(f"{c['scenario']} {c['strategy']} {c['control']}: {result}")
            bar.update(1)

    try:
        if todo:
            backend(todo, done)
    finally:
        if bar is not None:
            bar.close()
    return entries


def _bar(total: int, done: int) -> tqdm:
    from tqdm import tqdm

    return tqdm(total=total, initial=done, desc="missions", unit="run")
