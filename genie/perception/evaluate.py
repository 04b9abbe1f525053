"""Evaluation: IoU per image, per source, per condition and per split tag for several models side by
side, on the whole labelled frame and on the part of it the BEV uses when the camera is known; a JSON
report, a Markdown table and a PNG grid of the worst frames.

Pixels a frame's ignore mask marks (grass, void) are scored for no model. Group means carry a 95 %
bootstrap interval over frames, since a mean over 20 frames moves by several points with the draw.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from genie.bootstrap import bootstrap_interval
from genie.geometry.grid import GridSpec
from genie.perception.base import TraversabilityModel
from genie.perception.data import TAGS, Sample, read_ignore, read_mask, read_rgb
from genie.perception.frame_geometry import bev_pixels, frame_camera
from genie.perception.metrics import intersection_union, mean_iou, pooled_iou

#: the BEV grid the navigator plans on (8 m × 8 m at 6.7 cm), unless the caller gives another
DEFAULT_BEV = GridSpec(120, 120, 8.0 / 120)


def _score(pred: np.ndarray, gt: np.ndarray, scored: np.ndarray | None) -> dict[str, float | int]:
    i, u = intersection_union(pred, gt, scored)
    return {"iou": 1.0 if u == 0 else i / u, "inter": i, "union": u}


def evaluate(
    models: Mapping[str, TraversabilityModel],
    samples: Sequence[Sample],
    threshold: float = 0.5,
    progress: bool = False,
    bev: GridSpec | None = DEFAULT_BEV,
) -> dict[str, Any]:
    """Run every model on every sample; mask = traversability > threshold (NaN, unknown, counts as not
    ground). ``bev``: also score inside the BEV's footprint for frames whose camera is known."""
    from tqdm import tqdm

    per_image: list[dict[str, Any]] = []
    seconds = dict.fromkeys(models, 0.0)
    for s in tqdm(samples, desc="eval", disable=not progress):
        rgb, gt = read_rgb(s.image), read_mask(s.mask)
        if rgb.shape[:2] != gt.shape:
            raise ValueError(f"{s.id}: image {rgb.shape[:2]} and label {gt.shape} differ in size")
        ignore = read_ignore(s, gt.shape)
        scored = None if ignore is None else ~ignore
        in_bev = None
        cam = frame_camera(s.meta, gt.shape[1], gt.shape[0]) if bev is not None else None
        if cam is not None and bev is not None:
            in_bev = bev_pixels(*cam, bev)
            in_bev = in_bev if scored is None else in_bev & scored
        rec: dict[str, Any] = {
            "id": s.id,
            "tag": s.tag,
            "source": str(s.meta.get("source", "unknown")),
            "condition": str(s.meta.get("condition", "unknown")),
            "gt_fraction": float(gt.mean()),
        }
        for name, m in models.items():
            if hasattr(m, "reset"):  # dataset images are unrelated: no memory from one to the next
                m.reset()
            t0 = time.perf_counter()
            pred = np.nan_to_num(m.predict(rgb), nan=0.0) > threshold
            seconds[name] += time.perf_counter() - t0
            rec[name] = _score(pred, gt, scored)
            if in_bev is not None:
                rec[name]["bev"] = _score(pred, gt, in_bev)
        per_image.append(rec)
    timing = {n: (seconds[n] / len(samples) * 1000 if samples else 0.0) for n in models}
    return {
        "threshold": threshold,
        "models": list(models),
        "summary": summarise(per_image, list(models)),
        "ms_per_frame": timing,
        "images": per_image,
    }


def groups_of(per_image: Sequence[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """all, then per tag, per source (``source:…``) and per condition (``condition:…``)."""
    groups: dict[str, list[dict[str, Any]]] = {"all": list(per_image)}
    for t in TAGS:
        groups[t] = [r for r in per_image if r["tag"] == t]
    for key in ("source", "condition"):
        for v in sorted({str(r.get(key, "unknown")) for r in per_image}):
            groups[f"{key}:{v}"] = [r for r in per_image if str(r.get(key, "unknown")) == v]
    return {g: recs for g, recs in groups.items() if recs}


def _stats(values: list[float], pairs: list[tuple[int, int]]) -> dict[str, Any]:
    lo, hi = bootstrap_interval(values)
    return {"mean_iou": mean_iou(values), "ci95": [lo, hi], "pooled_iou": pooled_iou(pairs)}


def summarise(per_image: Sequence[dict[str, Any]], models: Sequence[str]) -> dict[str, Any]:
    summary: dict[str, Any] = {}
    for g, recs in groups_of(per_image).items():
        row: dict[str, Any] = {"n": len(recs)}
        for name in models:
            row[name] = _stats([r[name]["iou"] for r in recs], [(r[name]["inter"], r[name]["union"]) for r in recs])
            with_bev = [r[name]["bev"] for r in recs if "bev" in r[name]]
            if with_bev:
                row[name]["bev"] = _stats([b["iou"] for b in with_bev], [(b["inter"], b["union"]) for b in with_bev])
                row[name]["bev"]["n"] = len(with_bev)
        summary[g] = row
    return summary


def write_report(result: dict[str, Any], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2))
    return path


def markdown_table(result: dict[str, Any]) -> str:
    """Mean IoU [95 % interval] per group and model; a second column per model inside the BEV."""
    models = result["models"]
    has_bev = any("bev" in row[m] for row in result["summary"].values() for m in models)
    head = ["group", "n"] + [h for m in models for h in ([m, f"{m} (BEV)"] if has_bev else [m])]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def cell(st: dict[str, Any] | None) -> str:
        if not st:
            return "–"
        lo, hi = st["ci95"]
        return f"{st['mean_iou']:.3f} [{lo:.2f}, {hi:.2f}]"

    for g, row in result["summary"].items():
        cells = [g, str(row["n"])]
        for m in models:
            cells.append(cell(row[m]))
            if has_bev:
                cells.append(cell(row[m].get("bev")))
        lines.append("| " + " | ".join(cells) + " |")
    ms = ", ".join(f"{m} {t:.1f} ms" for m, t in result["ms_per_frame"].items())
    lines += ["", f"Per frame at the frames' own size: {ms}."]
    return "\n".join(lines) + "\n"


def _overlay(rgb: np.ndarray, mask: np.ndarray, color: tuple[int, int, int]) -> np.ndarray:
    out = rgb.astype(np.float32)
    out[mask] = out[mask] * 0.45 + np.array(color, np.float32) * 0.55
    return out.astype(np.uint8)


def worst_cases_grid(
    result: dict[str, Any],
    samples: Sequence[Sample],
    models: Mapping[str, TraversabilityModel],
    path: Path,
    k: int = 8,
    rank_by: str | None = None,
    tile: int = 256,
    threshold: float = 0.5,
) -> Path:
    """Rows = the k lowest-IoU images for ``rank_by`` (default: first model); columns = frame with label
    (ignored pixels grey), then each model's mask with its IoU."""
    rank_by = rank_by or next(iter(models))
    by_id = {s.id: s for s in samples}
    worst = sorted(result["images"], key=lambda r: r[rank_by]["iou"])[:k]
    rows = []
    for rec in worst:
        s = by_id[rec["id"]]
        rgb, gt = read_rgb(s.image), read_mask(s.mask)
        first = _overlay(rgb, gt, (0, 200, 255))
        ignore = read_ignore(s, gt.shape)
        if ignore is not None:
            first = _overlay(first, ignore, (128, 128, 128))
        cells = [first]
        labels = [f"{s.id} [{rec['source']}] label"]
        for name, m in models.items():
            if hasattr(m, "reset"):
                m.reset()
            cells.append(_overlay(rgb, np.nan_to_num(m.predict(rgb), nan=0.0) > threshold, (0, 255, 0)))
            labels.append(f"{name} IoU {rec[name]['iou']:.3f}")
        row = []
        for c, text in zip(cells, labels, strict=True):
            h, w = c.shape[:2]
            c = cv2.resize(c, (tile, max(1, round(h * tile / w))), interpolation=cv2.INTER_AREA)
            c = cv2.copyMakeBorder(c, 22, 2, 2, 2, cv2.BORDER_CONSTANT, value=(255, 255, 255))
            cv2.putText(c, text[:34], (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
            row.append(c)
        hmax = max(c.shape[0] for c in row)
        rows.append(np.hstack([cv2.copyMakeBorder(c, 0, hmax - c.shape[0], 0, 0, cv2.BORDER_CONSTANT) for c in row]))
    path.parent.mkdir(parents=True, exist_ok=True)
    if not rows:
        rows = [np.full((32, tile, 3), 255, np.uint8)]
    cv2.imwrite(str(path), cv2.cvtColor(np.vstack(rows), cv2.COLOR_RGB2BGR))
    return path


def plot_groups(result: dict[str, Any], path: Path, title: str = "") -> Path:
    """Mean IoU per group and model with the 95 % intervals as error bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models, groups = result["models"], [g for g in result["summary"] if not g.startswith("condition:")]
    fig, ax = plt.subplots(figsize=(max(6.0, 1.3 * len(groups) * len(models) / 2), 3.6))
    width = 0.8 / len(models)
    for k, m in enumerate(models):
        means = [result["summary"][g][m]["mean_iou"] for g in groups]
        lo = [mu - result["summary"][g][m]["ci95"][0] for g, mu in zip(groups, means, strict=True)]
        hi = [result["summary"][g][m]["ci95"][1] - mu for g, mu in zip(groups, means, strict=True)]
        xs = [i + (k - (len(models) - 1) / 2) * width for i in range(len(groups))]
        ax.bar(xs, means, width, yerr=[lo, hi], capsize=3, label=m)
    ax.set_xticks(range(len(groups)), [f"{g}\n(n={result['summary'][g]['n']})" for g in groups], fontsize=8)
    ax.set_ylim(0, 1)
    ax.set_ylabel("mean IoU (95 % interval)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, ncols=len(models))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
