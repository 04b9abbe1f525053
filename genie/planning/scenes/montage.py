"""A PNG contact sheet of scenes and planner paths, for eyeballing what a benchmark got wrong.

matplotlib is imported only when a montage is drawn, so generating and scoring scenes never needs it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from genie.planning.scenes.polylines import _unit
from genie.planning.scenes.scene import SyntheticScene


def save_montage(
    scenes: Sequence[SyntheticScene],
    path: str | Path,
    paths_xy_m: Sequence[np.ndarray | None] | None = None,
    columns: int = 4,
) -> Path:
    """A PNG of scenes: traversability (grey = unobserved) and arm labels, each with the goal direction.

    Optional planner paths are drawn on both panels, so a wrong pick is visible at a glance.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    n = len(scenes)
    columns = max(1, min(columns, n))
    rows = math.ceil(n / columns)
    fig, axes = plt.subplots(rows, 2 * columns, figsize=(4.2 * columns, 2.3 * rows), squeeze=False)
    label_cmap = ListedColormap(["#202020", "#9a9a9a", "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd"])
    trav_cmap = plt.get_cmap("viridis").with_extremes(bad="#c8c8c8")
    for ax in axes.ravel():
        ax.axis("off")
    for i, scene in enumerate(scenes):
        g = scene.grid
        half = 0.5 * g.resolution_m
        x0, _ = g.cell_to_xy(0, 0)
        x1, y1 = g.cell_to_xy(0, g.cols - 1)
        extent = (float(x0) - half, float(x1) + half, -half, float(y1) + half)
        ax_t = axes[i // columns, 2 * (i % columns)]
        ax_l = axes[i // columns, 2 * (i % columns) + 1]
        ax_t.imshow(scene.traversability, cmap=trav_cmap, vmin=0, vmax=1, extent=extent, interpolation="nearest")
        ax_l.imshow(
            np.clip(scene.arm_labels, -1, 5) + 1,
            cmap=label_cmap,
            vmin=0,
            vmax=6,
            extent=extent,
            interpolation="nearest",
        )
        gb = scene.goal_bearing_rad
        dist = float(np.hypot(*scene.goal_xy_m))
        for ax in (ax_t, ax_l):
            ax.annotate(
                "",
                xy=(2.5 * math.sin(gb), 2.5 * math.cos(gb)),
                xytext=(0.0, 0.0),
                arrowprops={"arrowstyle": "->", "color": "red", "lw": 2},
            )
            if paths_xy_m is not None and paths_xy_m[i] is not None and len(paths_xy_m[i]) > 0:
                p = np.asarray(paths_xy_m[i])
                ax.plot(p[:, 0], p[:, 1], "-", color="white" if ax is ax_l else "magenta", lw=1.5)
            ax.set_xlim(extent[0], extent[1])
            ax.set_ylim(extent[2], extent[3])
        for arm, b in enumerate(scene.arm_bearings_rad, start=1):
            origin = np.array(scene.info.get("split_xy_m", (0.0, scene.split_m or 0.0)))
            tip = origin + 1.6 * _unit(b)
            weight = "bold" if arm == scene.correct_arm else "normal"
            ax_l.text(tip[0], tip[1], str(arm), color="white", fontsize=8, ha="center", va="center", weight=weight)
        split = f" split {scene.split_m:.1f} m" if scene.split_m is not None else ""
        target = f" goal arm {scene.correct_arm}" if scene.correct_arm is not None else ""
        ax_t.set_title(f"{scene.name}{split}", fontsize=7)
        ax_l.set_title(f"{scene.kind}{target}, {dist:.0f} m", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
