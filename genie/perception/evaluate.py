"""Evaluation: IoU per image and per split tag (Normal / Difficult / Cross-embodiment) for several
models side by side, a JSON report and a PNG grid of the worst cases."""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from genie.perception.base import TraversabilityModel
from genie.perception.data import TAGS, Sample, read_mask, read_rgb
from genie.perception.metrics import intersection_union, mean_iou, pooled_iou


def evaluate(
    models: Mapping[str, TraversabilityModel],
    samples: Sequence[Sample],
    threshold: float = 0.5,
    progress: bool = False,
) -> dict[str, Any]:
    """Run every model on every sample; mask = traversability > threshold."""
    from tqdm import tqdm

    per_image: list[dict[str, Any]] = []
    seconds = dict.fromkeys(models, 0.0)
    for s in tqdm(samples, desc="eval", disable=not progress):
        rgb, gt = read_rgb(s.image), read_mask(s.mask)
        rec: dict[str, Any] = {"id": s.id, "tag": s.tag, "gt_fraction": float(gt.mean())}
        for name, m in models.items():
            if hasattr(m, "reset"):  # dataset images are unrelated: no memory from one to the next
                m.reset()
            t0 = time.perf_counter()
            pred = m.predict(rgb) > threshold
            seconds[name] += time.perf_counter() - t0
            i, u = intersection_union(pred, gt)
            rec[name] = {"iou": 1.0 if u == 0 else i / u, "inter": i, "union": u}
        per_image.append(rec)
    summary: dict[str, Any] = {}
    groups = {"all": per_image} | {t: [r for r in per_image if r["tag"] == t] for t in TAGS}
    for g, recs in groups.items():
        if not recs:
            continue
        summary[g] = {"n": len(recs)} | {
            name: {
                "mean_iou": mean_iou(r[name]["iou"] for r in recs),
                "pooled_iou": pooled_iou((r[name]["inter"], r[name]["union"]) for r in recs),
            }
            for name in models
        }
    timing = {n: (seconds[n] / len(samples) * 1000 if samples else 0.0) for n in models}
    return {
        "threshold": threshold,
        "models": list(models),
        "summary": summary,
        "ms_per_frame": timing,
        "images": per_image,
    }


def write_report(result: dict[str, Any], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2))
    return path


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
    """Rows = the k lowest-IoU images for ``rank_by`` (default: first model); columns = frame with label,
    then each model's mask with its IoU."""
    rank_by = rank_by or next(iter(models))
    by_id = {s.id: s for s in samples}
    worst = sorted(result["images"], key=lambda r: r[rank_by]["iou"])[:k]
    rows = []
    for rec in worst:
        s = by_id[rec["id"]]
        rgb, gt = read_rgb(s.image), read_mask(s.mask)
        cells = [_overlay(rgb, gt, (0, 200, 255))]
        labels = [f"{s.id} [{s.tag}] label"]
        for name, m in models.items():
            if hasattr(m, "reset"):
                m.reset()
            cells.append(_overlay(rgb, m.predict(rgb) > threshold, (0, 255, 0)))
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
