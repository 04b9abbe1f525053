"""Run one GeNIE planning cycle on a real camera frame and write a picture of every stage.

image → traversability (SAM-TP logits → sigmoid) → BEV cost map → path bank → fused branches →
the branch toward the goal. Uses the bundled real frame and the authors' SAM-TP logits for it
unless --image / --logits say otherwise; no weights or network needed.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ASSETS = Path(__file__).resolve().parents[1] / "assets"


@dataclass
class DemoResult:
    plan: object  # genie.planning.Plan
    bev: object  # genie.geometry.bev.BevMap
    traversability: np.ndarray
    picture: np.ndarray  # RGB uint8
    timings_ms: dict[str, float]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--image", type=Path, default=ASSETS / "corridor.jpg", help="camera frame (RGB image file)")
    parser.add_argument(
        "--logits",
        type=Path,
        default=ASSETS / "corridor_samtp_logits.npy",
        help="SAM-TP logits for that frame (.npy, HxW float); traversability = sigmoid(logits)",
    )
    parser.add_argument("--out", type=Path, default=Path("out/demo.png"), help="PNG to write")
    parser.add_argument("--camera", type=Path, help="calibration file (YAML/JSON); default: an assumed pinhole")
    parser.add_argument("--hfov-deg", type=float, default=90.0, help="assumed pinhole horizontal FOV (no --camera)")
    parser.add_argument("--height-m", type=float, default=1.2, help="camera height above the ground")
    parser.add_argument("--pitch-deg", type=float, default=0.0, help="camera pitch, positive = looking down")
    parser.add_argument(
        "--goal", type=float, nargs=2, default=(0.0, 30.0), metavar=("X_RIGHT", "Y_FORWARD"), help="goal in metres"
    )
    parser.add_argument(
        "--strategy", default="fusion", choices=["fusion", "no_fusion", "kmeans_only", "euclidean"], help="planner"
    )


def run_demo(rgb: np.ndarray, logits: np.ndarray, camera, mount, goal_xy_m, strategy: str = "fusion") -> DemoResult:
    from genie.geometry.bev import BevProjector
    from genie.perception import logits_to_traversability
    from genie.planning import Planner, PlannerConfig
    from genie.viz.overlay import caption, draw_bev, draw_image_overlay, side_by_side

    timings: dict[str, float] = {}
    t = time.perf_counter()
    trav = logits_to_traversability(logits)
    timings["traversability"] = (time.perf_counter() - t) * 1e3
    t = time.perf_counter()
    projector = BevProjector(camera, mount)
    timings["bev_setup"] = (time.perf_counter() - t) * 1e3
    t = time.perf_counter()
    bev = projector.project(trav)
    timings["bev"] = (time.perf_counter() - t) * 1e3
    plan = Planner(PlannerConfig(strategy=strategy)).plan(bev.values, goal_xy_m, bev.resolution_m)
    timings["plan (first, builds the bank)"] = plan.timings_ms["total"]

    image_panel = draw_image_overlay(rgb, trav, projector, plan)
    bev_panel = draw_bev(bev, plan, scale=max(1, round(rgb.shape[0] / bev.grid.rows)))
    head = plan.heading_at(1.0) if plan.ok else math.nan
    lines_left = ["camera: SAM-TP traversability (green), candidates (yellow)", "branches (orange), chosen path (red)"]
    lines_right = [
        f"BEV {bev.grid.rows}x{bev.grid.cols} @ {bev.resolution_m * 100:.1f} cm, grey = unobserved",
        f"{plan.status}: {len(plan.branches)} branches, heading {math.degrees(head):+.1f} deg",
    ]
    picture = side_by_side(caption(image_panel, lines_left), caption(bev_panel, lines_right))
    return DemoResult(plan=plan, bev=bev, traversability=trav, picture=picture, timings_ms=timings)


def _load_inputs(args: argparse.Namespace):
    import cv2

    from genie.geometry.camera import PinholeCamera, load_camera
    from genie.geometry.mount import CameraMount

    bgr = cv2.imread(str(args.image), cv2.IMREAD_COLOR)
    if bgr is None:
        raise SystemExit(f"genie demo: cannot read image {args.image}")
    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    try:
        logits = np.load(args.logits)
    except (OSError, ValueError) as exc:
        raise SystemExit(f"genie demo: cannot read logits {args.logits}: {exc}") from None
    if logits.shape != rgb.shape[:2]:
        raise SystemExit(f"genie demo: logits shape {logits.shape} does not match image {rgb.shape[:2]}")
    h, w = rgb.shape[:2]
    if args.camera:
        camera = load_camera(args.camera)
        if (camera.height, camera.width) != (h, w):
            camera = camera.scaled(w, h)
    else:
        f = (w / 2) / math.tan(math.radians(args.hfov_deg) / 2)
        camera = PinholeCamera(w, h, fx=f, fy=f, cx=(w - 1) / 2, cy=(h - 1) / 2)
    mount = CameraMount(height_m=args.height_m, pitch_rad=math.radians(args.pitch_deg))
    return rgb, logits, camera, mount


def run(args: argparse.Namespace) -> int:
    import cv2

    rgb, logits, camera, mount = _load_inputs(args)
    result = run_demo(rgb, logits, camera, mount, tuple(args.goal), args.strategy)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(args.out), cv2.cvtColor(result.picture, cv2.COLOR_RGB2BGR))
    plan = result.plan
    print(f"image      {args.image} ({rgb.shape[1]}x{rgb.shape[0]})")
    print(f"camera     {camera!r}, height {mount.height_m} m, pitch {math.degrees(mount.pitch_rad):.1f} deg")
    print(f"BEV        {result.bev.observed.mean() * 100:.1f} % of cells observed")
    print(
        f"plan       {plan.status}: {plan.reason}; {plan.survivors.size} of {plan.candidates_xy_m.shape[0]} "
        f"candidates survive"
    )
    if plan.ok:
        end = plan.path_xy_m[-1]
        print(
            f"path       {len(plan.path_xy_m)} points to ({end[0]:+.2f}, {end[1]:.2f}) m, "
            f"heading at 1 m {math.degrees(plan.heading_at(1.0)):+.1f} deg"
        )
    print("timings    " + ", ".join(f"{k} {v:.2f} ms" for k, v in result.timings_ms.items()))
    print(f"wrote      {args.out.resolve()}")
    return 0 if plan.ok else 1
