"""Rerun recordings of a run (``.rrd``): what the robot saw, planned and did, on one timeline.

Per perception cycle: the camera image with the traversability overlay and the chosen / fused paths,
the BEV with candidates, fused branches and the chosen path, the fused trajectory and the checkpoints as
map points (ENU metres), telemetry scalars and the navigator's events as a text log. rerun-sdk is
optional: without it :func:`make_recorder` returns a recorder that does nothing, so a run never fails for
want of a viewer.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from genie.geometry.bev import BevMap, BevProjector
from genie.viz.overlay import draw_bev, draw_image_overlay, mask_overlay

log = logging.getLogger(__name__)


class NullRecorder:
    """Records nothing (rerun-sdk not installed, or recording off)."""

    path: Path | None = None

    def cycle(self, info: Any) -> None: ...

    def event(self, ev: dict) -> None: ...

    def checkpoints(self, xy: np.ndarray) -> None: ...

    def close(self) -> None: ...


class RerunRecorder:
    """Writes one ``.rrd`` per run through its own recording stream (parallel runs do not mix)."""

    def __init__(
        self, path: str | Path, projector: BevProjector, app_id: str = "genie_mission", image_width: int = 512
    ):
        import rerun as rr

        self.rr = rr
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rr.RecordingStream(app_id)
        self.rec.save(str(self.path))
        self.projector = projector
        self.image_width = image_width
        self.trail: list[list[float]] = []

    def _time(self, t: float) -> None:
        self.rec.set_time("mission_time", duration=float(t))

    def cycle(self, info: Any) -> None:
        rr = self.rr
        self._time(info.t)
        rgb = info.frame.image
        trav = info.traversability
        if trav.shape != rgb.shape[:2]:
            trav = cv2.resize(trav, (rgb.shape[1], rgb.shape[0]), interpolation=cv2.INTER_LINEAR)
        w, h = self.projector.camera.width, self.projector.camera.height
        small_rgb = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA)
        small_t = cv2.resize(trav, (w, h), interpolation=cv2.INTER_AREA)
        img = (
            draw_image_overlay(small_rgb, small_t, self.projector, info.plan)
            if info.plan is not None
            else mask_overlay(small_rgb, small_t)
        )
        self.rec.log("camera/overlay", rr.Image(img).compress(jpeg_quality=75))
        bev_img = draw_bev(BevMap(info.bev, self.projector.spec), info.plan if info.plan and info.plan.ok else None)
        self.rec.log("bev", rr.Image(bev_img).compress(jpeg_quality=80))
        if info.pose is not None:
            p = info.pose
            self.trail.append([p.east_m, p.north_m])
            self.rec.log("map/robot", rr.Points2D([[p.east_m, p.north_m]], radii=0.6, colors=[[40, 90, 230]]))
            if len(self.trail) >= 2:
                self.rec.log("map/trajectory", rr.LineStrips2D([self.trail], colors=[[40, 90, 230]]))
            self.rec.log("telemetry/speed_mps", rr.Scalars(p.speed_mps))
            self.rec.log("telemetry/position_sigma_m", rr.Scalars(p.position_sigma_m))
        route = getattr(info, "route_xy", None)
        if route is not None and len(route) >= 2:
            self.rec.log("map/route", rr.LineStrips2D([np.asarray(route, float)[::2]], colors=[[255, 152, 0]]))
        to_go = getattr(info, "to_go_m", None)
        if to_go is not None:
            self.rec.log("telemetry/to_go_m", rr.Scalars(float(to_go)))
        self.rec.log("telemetry/guard", rr.Scalars(1.0 if info.guard else 0.0))
        if info.plan is not None:
            self.rec.log("telemetry/plan_ms", rr.Scalars(float(info.plan.timings_ms.get("total", 0.0))))

    def event(self, ev: dict) -> None:
        self._time(float(ev.get("t", 0.0)))
        text = ev.get("event", "?") + " " + " ".join(f"{k}={v}" for k, v in ev.items() if k not in ("t", "event"))
        level = "WARN" if ev.get("event") in ("stuck", "collision_guard", "intervention_requested") else "INFO"
        self.rec.log("events", self.rr.TextLog(text, level=level))

    def checkpoints(self, xy: np.ndarray) -> None:
        if len(xy):
            labels = [f"CP{i + 1}" for i in range(len(xy))]
            self.rec.log(
                "map/checkpoints", self.rr.Points2D(xy, radii=1.5, colors=[[230, 40, 40]], labels=labels), static=True
            )

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()


def make_recorder(path: str | Path | None, projector: BevProjector) -> RerunRecorder | NullRecorder:
    """A Rerun recorder writing ``path``, or a no-op one when path is None or rerun-sdk is missing."""
    if path is None:
        return NullRecorder()
    try:
        return RerunRecorder(path, projector)
    except ImportError:
        log.warning("rerun-sdk is not installed: no .rrd recording (pip install rerun-sdk)")
        return NullRecorder()
