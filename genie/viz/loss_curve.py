"""The training loss curve (per step, smoothed) with validation IoU per epoch, as a PNG beside history.json."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def plot_loss_curve(history: list[dict[str, Any]], steps: list[tuple[int, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.5))
    if steps:
        x, y = zip(*steps, strict=True)
        ax.plot(x, y, color="tab:blue", alpha=0.35, lw=1, label="train loss (step)")
        k = max(1, len(y) // 50)
        if k > 1:
            sm = [sum(y[max(0, i - k) : i + 1]) / len(y[max(0, i - k) : i + 1]) for i in range(len(y))]
            ax.plot(x, sm, color="tab:blue", lw=2, label="train loss (smoothed)")
    ax.set_xlabel("optimizer step")
    ax.set_ylabel("loss")
    vals = [(h["step"], h["val_iou"]) for h in history if h.get("val_iou") is not None]
    if vals:
        ax2 = ax.twinx()
        ax2.plot(*zip(*vals, strict=True), "o-", color="tab:green", label="val IoU")
        ax2.set_ylabel("val IoU")
        ax2.set_ylim(0, 1)
    ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
