"""BEV projection benchmark: the precomputed sparse projector against per-frame forward projection.

The reference does what the authors' code does each frame: intersect every pixel's ray with the
ground and write its value into the cell it lands in (last write wins). Both run here, interleaved.
"""

from __future__ import annotations

import numpy as np

from genie.bench.stats import summary, time_ms
from genie.geometry.bev import BevProjector, ground_points
from genie.geometry.camera import CameraModel, PinholeCamera
from genie.geometry.grid import GridSpec
from genie.geometry.mount import CameraMount


def forward_projection_reference(
    trav: np.ndarray, camera: CameraModel, mount: CameraMount, grid: GridSpec
) -> np.ndarray:
    """Per-frame forward projection of every pixel (the authors' approach), for comparison only."""
    xy, hit = ground_points(camera.rays(), mount)
    rows, cols = grid.xy_to_cell(xy[..., 0], xy[..., 1])
    ok = hit & grid.contains_xy(xy[..., 0], xy[..., 1])
    out = np.full(grid.shape, np.nan, np.float32)
    out[np.rint(rows[ok]).astype(int), np.rint(cols[ok]).astype(int)] = trav[ok]
    return out


def run(repeats: int = 50) -> dict:
    from genie.geometry.robots import get_profile

    zero = get_profile("earth_rover_zero")
    cases = {
        "earth_rover_zero fisheye 1024x576": (zero.camera, zero.mount),
        "pinhole 640x480": (
            PinholeCamera(640, 480, fx=320.0, fy=320.0, cx=319.5, cy=239.5),
            CameraMount(height_m=0.5, pitch_rad=np.radians(15)),
        ),
    }
    grid = GridSpec()
    rng = np.random.default_rng(0)
    results = {}
    for name, (camera, mount) in cases.items():
        trav = rng.random((camera.height, camera.width), dtype=np.float32)
        setup = time_ms(lambda c=camera, m=mount: BevProjector(c, m, grid), repeats=3, warmup=0)
        projector = BevProjector(camera, mount, grid)
        ours, ref = [], []
        for _ in range(repeats):  # interleaved, so drift hits both alike
            ours += time_ms(lambda p=projector, t=trav: p.project(t), repeats=1, warmup=0)
            ref += time_ms(
                lambda t=trav, c=camera, m=mount: forward_projection_reference(t, c, m, grid), repeats=1, warmup=0
            )
        o, r = summary(ours), summary(ref)
        results[name] = {
            "ours": o,
            "reference_forward_projection": r,
            "speedup_median": r["median_ms"] / o["median_ms"],
            "setup_ms": summary(setup),
            "observed_cells": float(projector.observed.mean()),
        }
    return {"grid": {"rows": grid.rows, "cols": grid.cols, "resolution_m": grid.resolution_m}, "cases": results}
