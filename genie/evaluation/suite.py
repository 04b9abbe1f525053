"""The mission-suite evaluation: worlds (bundled scenarios × seeds, generated family worlds) × planner
strategies × control modes × perceptions × latencies.

Each cell is one headless run (:func:`genie.evaluation.runner.run_mission`) on the built-in simulator's
lock-step clock, scored with the ERC rules. Writes ``missions.json`` (every run), ``missions.md`` (a table
per configuration: checkpoints, score, normalized score, interventions, collisions, flips, time) and
``missions.png`` (normalized score per configuration and scenario or family), with the statistics over
worlds (:mod:`genie.evaluation.statistics`: means with bootstrap intervals, paired comparisons).
Ground-truth perception is an upper bound and is reported in its own rows, never mixed into the real
perception's. A perception run at an imposed latency (``latencies``: a cycle delivers that many simulated
seconds after it started, as a slower model would) has rows of its own, named ``<perception>@<latency>s``,
e.g. ``classical@1.5s``.

The runs go through :func:`genie.evaluation.sweep.sweep`: each finished run is appended to ``runs.jsonl``
at once, a sweep into the same folder resumes from it, and the three files are built from it at the end,
whether the runs ran here, in worker processes or on a Ray cluster.
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from genie.evaluation.options import RunOptions
from genie.evaluation.results_log import RESULTS_FILE, ResultsLog, run_key
from genie.evaluation.sweep import Run, local_backend, sweep
from missions import Mission, MissionCheckpoint


def mission_from_scenario(name_or_path: str, seed: int | None = None) -> Mission:
    """A mission whose checkpoints are the scenario's own (what ``genie sim`` serves)."""
    return scenario_mission(name_or_path, seed)[0]


def scenario_mission(name_or_path: str, seed: int | None = None) -> tuple[Mission, float]:
    """The scenario's mission and the length of its route (m): the path-graph route through its
    checkpoints, which path efficiency divides the distance driven by. ``name_or_path`` may name a
    generated world (``campus@17``)."""
    from genie.sim.catalog import resolve_scenario
    from genie.sim.simulator import build_world

    sc = resolve_scenario(name_or_path)
    if seed is not None:
        sc = sc.model_copy(update={"world": sc.world.model_copy(update={"seed": seed})})
    world = build_world(sc)
    cps = []
    for i, (x, y) in enumerate(world.checkpoints_xy):
        lat, lon = world.frame.to_latlon(float(x), float(y))
        cps.append(MissionCheckpoint(i + 1, float(lat), float(lon), name=f"CP{i + 1}"))
    radius = sc.mission.radius_m if sc.mission else 15.0
    mission = Mission(sc.name, cps, sc.description, radius, sc.points, scenario=name_or_path, source=name_or_path)
    route_m = float(np.linalg.norm(np.diff(world.route_xy, axis=0), axis=1).sum()) if len(world.route_xy) > 1 else 0.0
    return mission, round(route_m, 1)


def summarize(rows: list[dict]) -> list[dict]:
    """One line per (perception, strategy, control): sums over scenarios and seeds."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r["perception"], r["strategy"], r["control"]), []).append(r)
    out = []
    for (perc, strat, ctrl), rs in groups.items():
        score, best = sum(r["score"] for r in rs), sum(r["max_score"] for r in rs)
        out.append(
            {
                "perception": perc,
                "strategy": strat,
                "control": ctrl,
                "runs": len(rs),
                "checkpoints": f"{sum(r['checkpoints_reached'] for r in rs)}/{sum(r['checkpoints_total'] for r in rs)}",
                "score": round(score, 3),
                "max_score": best,
                "normalized": round(score / best, 4) if best else 0.0,
                "interventions": sum(r["interventions"] for r in rs),
                "collisions": sum(r["collisions"] or 0 for r in rs),
                "flips": sum(r["flipped"] for r in rs),
                "time_s": round(sum(r["time_s"] for r in rs), 1),
                "completed": sum(r["status"] == "completed" for r in rs),
            }
        )
    return sorted(out, key=lambda s: (s["perception"].startswith("ground-truth"), -s["normalized"]))


def markdown(
    summary: list[dict],
    rows: list[dict],
    errors: list[dict] | None = None,
    split: str | None = None,
    stats: dict[str, Any] | None = None,
) -> str:
    cols = ["perception", "strategy", "control", "runs", "checkpoints", "score", "max_score", "normalized",
            "interventions", "collisions", "flips", "time_s", "completed"]  # fmt: skip
    lines = ["# Mission suite", ""]
    if split:
        lines += [f"Generated worlds of the **{split}** split ({_split_text(split)}).", ""]
    lines += ["Ground-truth perception is the simulator's label mask (perfect perception).", ""]
    lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(str(s[c]) for c in cols) + " |" for s in summary]
    if stats is not None:
        lines += _statistics_markdown(stats)
    lines += ["", "## Runs", ""]
    rcols = ["scenario", "seed", "perception", "strategy", "control", "status", "checkpoints", "score", "normalized",
             "collisions", "flipped", "time_s", "recoveries", "wall_s"]  # fmt: skip
    lines += ["| " + " | ".join(rcols) + " |", "|" + "---|" * len(rcols)]
    lines += ["| " + " | ".join(str(r[c]) for c in rcols) + " |" for r in rows]
    if errors:
        ecols = ["scenario", "seed", "perception", "strategy", "control", "error"]
        lines += ["", "## Failed runs", "", "Not in the tables above; a sweep into this folder runs them again.", ""]
        lines += ["| " + " | ".join(ecols) + " |", "|" + "---|" * len(ecols)]
        lines += ["| " + " | ".join(_cell_text(e[c]) for c in ecols) + " |" for e in errors]
    return "\n".join(lines) + "\n"


def _split_text(split: str) -> str:
    from genie.sim.world_seeds import SPLITS

    seeds = SPLITS.get(split)
    return f"seeds {seeds.start}–{seeds.stop - 1}" if seeds is not None else "unknown split"


def _statistics_markdown(stats: dict[str, Any]) -> list[str]:
    """The per-family table (mean over worlds [95 % bootstrap interval]) and the paired comparisons."""
    from genie.evaluation.statistics import interval_text

    names = ["normalized", "completion_time_s", "path_efficiency", "collisions", "interventions", "flips",
             "longest_command_gap_s"]  # fmt: skip
    lines = ["", "## Per family: mean over worlds [95 % bootstrap interval]", ""]
    lines += ["Completion time is over the completed runs only; path efficiency is distance driven ÷ route "
              "length; flips is the fraction of runs that flipped.", ""]  # fmt: skip
    cols = ["family", "perception", "strategy", "control", "worlds", "completed", *names]
    lines += ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for line in stats["families"]:
        cells = [str(line[c]) for c in cols[:6]] + [interval_text(line[n], 1 if "_s" in n else 3) for n in names]
        lines.append("| " + " | ".join(cells) + " |")
    if stats["paired"]:
        lines += ["", "## Paired comparisons: normalized score, a − b on the same worlds", ""]
        lines += ["Verdict for a: ahead / behind when the 95 % bootstrap interval of the mean difference excludes "
                  "0, tie when it includes 0.", ""]  # fmt: skip
        pcols = ["family", "a", "b", "worlds", "mean difference [95 %]", "verdict"]
        lines += ["| " + " | ".join(pcols) + " |", "|" + "---|" * len(pcols)]
        for c in stats["paired"]:
            cells = [c["family"], c["a"], c["b"], str(c["worlds"]), interval_text(c["difference"]), c["verdict"]]
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def _cell_text(value: Any) -> str:
    """A value as one Markdown table cell (an error message may hold pipes and line breaks)."""
    return str(value).replace("|", "/").replace("\n", " ")


def plot(rows: list[dict], path: Path) -> None:
    """Mean normalized score per configuration: per family (with its 95 % bootstrap interval) for the
    generated worlds, per scenario for the named ones."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from genie.evaluation.statistics import bootstrap_mean

    configs = sorted({(r["perception"], r["strategy"], r["control"]) for r in rows})
    groups = sorted({_plot_group(r) for r in rows})
    fig, ax = plt.subplots(figsize=(min(14.0, max(6.0, 0.3 * len(groups) * max(1, len(configs)))), 4.5))
    width = 0.8 / max(1, len(configs))
    for k, cfg in enumerate(configs):
        stats = [bootstrap_mean([r["normalized"] for r in rows if _plot_group(r) == g and
                                 (r["perception"], r["strategy"], r["control"]) == cfg]) for g in groups]  # fmt: skip
        vals = np.array([s["mean"] if s["mean"] is not None else 0.0 for s in stats])
        lo = np.array([s["lo"] if s["lo"] is not None else 0.0 for s in stats])
        hi = np.array([s["hi"] if s["hi"] is not None else 0.0 for s in stats])
        ax.bar(np.arange(len(groups)) + k * width, vals, width, label=" / ".join(cfg),
               yerr=np.vstack([vals - lo, hi - vals]), capsize=2)  # fmt: skip
    ax.set_xticks(np.arange(len(groups)) + width * (len(configs) - 1) / 2, groups, rotation=20, fontsize=8)
    ax.set_ylim(0, 1.35)  # room for the legend above the bars
    ax.set_yticks(np.linspace(0, 1, 6))
    ax.set_ylabel("normalized score")
    ax.set_title("mission suite: mean normalized ERC score\n(bars: 95 % bootstrap interval over a family's "
                 "worlds; ground truth = perfect perception)", fontsize=8)  # fmt: skip
    ax.legend(fontsize=7, ncol=3, loc="upper center")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_group(row: dict) -> str:
    """A bar group: the family of a generated world (``campus (10 worlds)`` reads from the table), else
    the scenario."""
    return f"family {row['family']}" if row.get("family") else row["scenario"]


def evaluate_missions(
    scenarios: Iterable[str] | None = None,
    seeds: Iterable[int | None] = (None,),
    strategies: Iterable[str] = ("fusion", "no_fusion", "euclidean"),
    controls: Iterable[str] = ("continuous", "stop-and-go"),
    perceptions: Iterable[str] = ("classical",),
    out_dir: str | Path = "out/eval/missions",
    time_limit_s: float | None = None,
    missions: list[Mission] | None = None,
    base: RunOptions | None = None,
    progress: bool = True,
    record_runs: bool = False,
    ablation_controls: Iterable[str] | None = None,
    jobs: int = 1,
    latencies: Iterable[float] = (0.0,),
    resume: bool = True,
    ray: bool = False,
    ray_address: str | None = None,
    cpus_per_run: int | None = None,
    families: Iterable[str] | None = None,
    worlds: int = 10,
    split: str = "dev",
    world_seeds: Iterable[int] | None = None,
) -> dict[str, Any]:
    """Run the suite; returns ``{"rows", "summary", "wall_s", "files"}`` (and ``"errors"`` when runs
    failed) and writes JSON, Markdown and PNG.

    ``ablation_controls``: the control modes for the strategies other than fusion (None = ``controls``),
    so the ablations need not be run in every mode. ``jobs`` > 1 runs that many cells at once, each in
    its own process (each with its own simulator); rows keep the cells' order. Every perception runs at each
    of ``latencies`` (simulated seconds a cycle takes to deliver, lock-step; 0 = as fast as it computes).

    Each run's entry goes to ``runs.jsonl`` in ``out_dir`` as it finishes (:mod:`genie.evaluation.results_log`);
    with ``resume`` the runs already there are not run again. ``ray`` runs one Ray task per run, on the
    cluster at ``ray_address`` or on a local Ray of ``jobs`` × ``cpus_per_run`` CPUs
    (:mod:`genie.evaluation.ray_runner`). ``cpus_per_run`` pins each worker's threads (Ray: default 1;
    worker processes: default an equal share of the cores). A run that raises is reported under
    ``"errors"`` and left out of the rows; the next sweep retries it.

    ``families`` adds generated worlds (:mod:`genie.sim.families`): ``worlds`` of each family, the first
    seeds of ``split`` (``dev`` or ``test``, :mod:`genie.sim.world_seeds`), or the given ``world_seeds``,
    each of which must lie in ``split``. With families and no ``scenarios`` only the generated worlds run;
    the bundled scenarios run when ``scenarios`` is None and no family is given."""
    if ray:
        from genie.evaluation.ray_runner import preflight, ray_backend

        preflight(ray_address)  # before the worlds are built: a wrong address fails in seconds
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    variants = [(p, float(s)) for s in (list(latencies) or [0.0]) for p in perceptions]
    worlds_plan = _plan_worlds(scenarios, seeds, missions, families, worlds, split, world_seeds)
    cells = _plan_cells(worlds_plan, strategies, controls, variants, ablation_controls)
    t0 = time.perf_counter()
    runs = [_work_item(cell, base, time_limit_s, out, record_runs) for cell in cells]
    if ray:
        backend = ray_backend(ray_address, jobs * (cpus_per_run or 1), cpus_per_run or 1)
    else:
        backend = local_backend(jobs, cpus_per_run)
    entries = sweep(runs, ResultsLog(out / RESULTS_FILE), backend, progress=progress, resume=resume)
    rows, errors = _collect(runs, entries)
    return _write_results(rows, errors, out, t0, split if families else None)


#: a world to run: its mission, seed override and the configuration columns it adds (family, split, route)
World = tuple[Mission, int | None, dict[str, Any]]
Cell = tuple[Mission, int | None, dict[str, Any], tuple[str, float], str, str]


def _plan_worlds(
    scenarios: Iterable[str] | None,
    seeds: Iterable[int | None],
    missions: list[Mission] | None,
    families: Iterable[str] | None,
    worlds: int,
    split: str,
    world_seeds: Iterable[int] | None,
) -> list[World]:
    """The worlds of the sweep, in report order: given missions as they are (seed None), else each named
    scenario (all bundled ones when neither scenarios nor families are given) once per seed; then each
    family's worlds of ``split``."""
    from genie.sim.scenarios import bundled
    from genie.sim.world_seeds import check_split, split_seeds, world_name

    families = list(families or [])
    plan: list[World] = []
    if missions:
        plan += [(m, None, {}) for m in missions]
    else:
        names = list(scenarios) if scenarios is not None else ([] if families else list(bundled()))
        for name in names:
            for seed in seeds:
                m, route = scenario_mission(name, seed)
                plan.append((m, seed, {"route_m": route}))
    if families:
        picked = list(world_seeds) if world_seeds is not None else split_seeds(split, worlds)
        for seed in picked:
            check_split(seed, split)
        for family in families:
            for seed in picked:
                m, route = scenario_mission(world_name(family, seed))
                plan.append((m, None, {"family": family, "split": split, "world_seed": seed, "route_m": route}))
    return plan


def _plan_cells(
    worlds: list[World],
    strategies: Iterable[str],
    controls: Iterable[str],
    perceptions: Iterable[tuple[str, float]],
    ablation_controls: Iterable[str] | None,
) -> list[Cell]:
    """Every (world, (perception, latency), strategy, control) to run, in the order the rows are reported.
    Fusion runs in every mode of ``controls``, the ablations in ``ablation_controls``."""
    controls = list(controls)
    other = list(ablation_controls) if ablation_controls is not None else controls
    return [
        (m, seed, extra, perc, strat, ctrl)
        for m, seed, extra in worlds
        for perc in perceptions
        for strat in strategies
        for ctrl in (controls if strat == "fusion" else other)
    ]


def perception_label(perception: str, latency_s: float) -> str:
    """A row's perception column: the model, and the latency imposed on it when there is one."""
    return f"{perception}@{latency_s:g}s" if latency_s > 0 else perception


def _work_item(
    cell: Cell,
    base: RunOptions | None,
    time_limit_s: float | None,
    out: Path,
    record_runs: bool,
) -> Run:
    """A cell's run: its options, the configuration columns of its row and its key in the results file."""
    m, seed, extra, (model, latency), strat, ctrl = cell
    perc = perception_label(model, latency)
    opts = replace(
        base or RunOptions(),
        perception=model,
        perception_latency_s=latency,
        strategy=strat,
        control=ctrl,
        seed=seed,
        time_limit_s=time_limit_s,
        out_dir=str(out / "runs" / f"{m.name}_{seed}_{perc}_{strat}_{ctrl}") if record_runs else None,
    )
    config = {
        "scenario": m.name, "seed": seed, "perception": perc, "perception_latency_s": latency, "strategy": strat,
        "control": ctrl, **extra,
    }  # fmt: skip
    return Run(run_key(m, opts, config), m, opts, config)


def _collect(runs: list[Run], entries: dict[str, dict[str, Any]]) -> tuple[list[dict], list[dict]]:
    """The rows of the runs that ended, in the cells' order, and the cells whose run raised (with why)."""
    rows: list[dict] = []
    errors: list[dict] = []
    for run in runs:
        entry = entries.get(run.key, {})
        if "row" in entry:
            rows.append(entry["row"])
        else:
            errors.append({**run.config, "error": entry.get("error", "did not run")})
    return rows, errors


def _write_results(
    rows: list[dict], errors: list[dict], out: Path, t0: float, split: str | None = None
) -> dict[str, Any]:
    """Summarise and write missions.json, missions.md and missions.png; returns what the JSON holds. The
    statistics are over worlds (:mod:`genie.evaluation.statistics`); ``split`` names the seed split of the
    generated worlds (None: only named scenarios ran)."""
    from genie.evaluation.statistics import family_table, paired_comparisons

    summary = summarize(rows)
    stats = {"families": family_table(rows), "paired": paired_comparisons(rows)}
    files = {
        "json": str(out / "missions.json"),
        "markdown": str(out / "missions.md"),
        "plot": str(out / "missions.png"),
        "runs": str(out / RESULTS_FILE),
    }
    payload = {
        "rows": rows, "summary": summary, "statistics": stats, "split": split,
        "wall_s": round(time.perf_counter() - t0, 1), "files": files,
    }  # fmt: skip
    if errors:
        payload["errors"] = errors
    Path(files["json"]).write_text(json.dumps(payload, indent=1))
    Path(files["markdown"]).write_text(markdown(summary, rows, errors, split, stats))
    plot(rows, Path(files["plot"]))
    return payload
