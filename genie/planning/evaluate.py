"""Path-selection accuracy per scene family, strategies compared on the same maps with intervals.

Every planner plans every scene; a scene is a hit when :func:`judge` says so. Per family and planner the
report gives the hit rate with a 95 % bootstrap interval, and for the default strategy (fusion) against
each other planner the paired difference (fusion hit − other hit on the same scene) with its own
paired bootstrap interval — a difference whose interval excludes 0 is a result, one that spans it a tie.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from genie.bootstrap import bootstrap_interval
from genie.planning.scenes.scene import SyntheticScene


class AnyPlanner(Protocol):
    def plan(self, traversability_bev: np.ndarray, goal_xy_m: Any, resolution_m: float) -> Any: ...


def judge(scene: SyntheticScene, status: str, path_xy_m: np.ndarray | None) -> bool:
    """A dead end is right only as "no path" (there is no way on: recovery must start); everywhere else the
    path must take the labelled arm, or, where any way is right, stay on drivable ground."""
    if scene.kind == "dead_end":
        return status == "no_path"
    return scene.path_is_correct(path_xy_m if status == "ok" else None)


def bootstrap_mean(values: np.ndarray, n: int = 4000, seed: int = 0) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of the mean (paired differences included: pass the differences)."""
    return bootstrap_interval(values, n=n, seed=seed)


def run_planners(
    families: Mapping[str, Sequence[SyntheticScene]], planners: Mapping[str, AnyPlanner], progress=None
) -> dict[str, dict[str, list[bool]]]:
    """hits[family][planner] = one bool per scene, in scene order (so planners pair up scene by scene)."""
    hits: dict[str, dict[str, list[bool]]] = {}
    for family, scenes in families.items():
        hits[family] = {}
        for name, planner in planners.items():
            row = []
            for s in scenes:
                plan = planner.plan(s.traversability, s.goal_xy_m, s.resolution_m)
                row.append(judge(s, plan.status, plan.path_xy_m))
            hits[family][name] = row
        if progress is not None:
            progress(family)
    return hits


def summarise(hits: Mapping[str, Mapping[str, Sequence[bool]]], baseline: str = "fusion") -> dict[str, Any]:
    """Accuracy with intervals per family and planner, and paired differences against ``baseline``."""
    out: dict[str, Any] = {"families": {}, "baseline": baseline}
    pooled: dict[str, list[bool]] = {}
    for family, rows in hits.items():
        fam: dict[str, Any] = {"n": len(next(iter(rows.values()))), "accuracy": {}, "vs_baseline": {}}
        for name, row in rows.items():
            v = np.asarray(row, np.float64)
            fam["accuracy"][name] = {"mean": float(v.mean()), "ci95": bootstrap_mean(v)}
            pooled.setdefault(name, []).extend(row)
        if baseline in rows:
            base = np.asarray(rows[baseline], np.float64)
            for name, row in rows.items():
                if name != baseline:
                    fam["vs_baseline"][name] = _paired(base, np.asarray(row, np.float64))
        out["families"][family] = fam
    out["all"] = {
        name: {"mean": float(np.mean(r)), "ci95": bootstrap_mean(np.asarray(r, float))} for name, r in pooled.items()
    }
    if baseline in pooled:
        base = np.asarray(pooled[baseline], np.float64)
        out["all_vs_baseline"] = {
            name: _paired(base, np.asarray(r, np.float64)) for name, r in pooled.items() if name != baseline
        }
    return out


def _paired(base: np.ndarray, other: np.ndarray) -> dict[str, Any]:
    d = base - other
    lo, hi = bootstrap_mean(d)
    verdict = "ahead" if lo > 0 else "behind" if hi < 0 else "tie"
    return {
        "diff": float(d.mean()),
        "ci95": (lo, hi),
        "verdict": verdict,
        "wins": int((d > 0).sum()),
        "losses": int((d < 0).sum()),
    }


def markdown(summary: Mapping[str, Any], planners: Sequence[str]) -> str:
    """Accuracy table (mean and interval per family) and the paired-difference table."""
    base = summary["baseline"]
    lines = ["| family | n | " + " | ".join(planners) + " |", "| --- | --- |" + " --- |" * len(planners)]
    for family, fam in summary["families"].items():
        cells = [_cell(fam["accuracy"][p]) for p in planners]
        lines.append(f"| {family} | {fam['n']} | " + " | ".join(cells) + " |")
    lines.append(
        "| **all** | "
        + str(sum(f["n"] for f in summary["families"].values()))
        + " | "
        + " | ".join(_cell(summary["all"][p]) for p in planners)
        + " |"
    )
    others = [p for p in planners if p != base]
    lines += [
        "",
        f"Paired difference, {base} − other (share of scenes; 95 % bootstrap interval; "
        "ahead / behind only when the interval excludes 0):",
        "",
        "| family | " + " | ".join(others) + " |",
        "| --- |" + " --- |" * len(others),
    ]
    rows = [*summary["families"].items(), ("**all**", {"vs_baseline": summary.get("all_vs_baseline", {})})]
    for family, fam in rows:
        cells = []
        for p in others:
            d = fam["vs_baseline"].get(p)
            cells.append(
                "—" if d is None else f"{d['diff']:+.3f} [{d['ci95'][0]:+.2f}, {d['ci95'][1]:+.2f}] {d['verdict']}"
            )
        lines.append(f"| {family} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _cell(acc: Mapping[str, Any]) -> str:
    lo, hi = acc["ci95"]
    return f"{acc['mean']:.3f} [{lo:.2f}, {hi:.2f}]"


def plot(summary: Mapping[str, Any], planners: Sequence[str], path: Path, title: str = "") -> Path:
    """Grouped bars: accuracy per family and planner with the interval as an error bar."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fams = list(summary["families"])
    fig, ax = plt.subplots(figsize=(max(8.0, 0.9 * len(fams) * max(1, len(planners)) / 3), 4.2))
    width = 0.8 / max(1, len(planners))
    x = np.arange(len(fams))
    for k, p in enumerate(planners):
        acc = [summary["families"][f]["accuracy"][p] for f in fams]
        m = np.array([a["mean"] for a in acc])
        lo = m - np.array([a["ci95"][0] for a in acc])
        hi = np.array([a["ci95"][1] for a in acc]) - m
        ax.bar(x + (k - (len(planners) - 1) / 2) * width, m, width, yerr=[lo, hi], capsize=2, label=p)
    ax.set_xticks(x, fams, rotation=30, ha="right", fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("path-selection accuracy")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, ncol=min(4, len(planners)))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write(result: Mapping[str, Any], out_dir: Path, planners: Sequence[str], stem: str = "planner") -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    j = out_dir / f"{stem}.json"
    j.write_text(json.dumps(result, indent=1) + "\n")
    md = out_dir / f"{stem}.md"
    md.write_text(markdown(result["summary"], planners))
    png = plot(result["summary"], planners, out_dir / f"{stem}.png", result.get("title", ""))
    return [j, md, png]
