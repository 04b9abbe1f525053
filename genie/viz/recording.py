"""Rerun recordings of a run (``.rrd``): what the robot saw, believed, planned and did, as data.

Logged on three timelines — ``mission_time`` (seconds since the run started), ``rover_time`` (the rover's
own clock, its frame timestamps) and ``frame`` (the perception cycle's frame index) — so a reviewer can
step through frames or seconds alike:

- ``/camera/image`` the camera frame (JPEG, downscaled) with ``/camera/traversability`` over it as a
  segmentation image (unknown / blocked / marginal / free, colours in an annotation context);
- ``/bev/traversability`` the BEV cost map (8-bit: 0 = unobserved, 1–255 = traversability; one pixel is
  one BEV cell of ``/bev/resolution_m``) with ``/bev/paths/{candidates,fused,chosen}`` as line strips in
  its pixel coordinates;
- ``/map/*`` in the map's ENU frame (the mission's origin where one is given): GPS fixes with their σ as
  radii, the filtered pose and its 1-σ covariance ellipse, the trajectory, the route and the checkpoints
  with their radii, labelled with the time each was reached;
- ``/commands/{linear,angular}`` every command that went to the rover (the loop's, the command keeper's,
  an e-stop's, the last stop), and ``/commands/source`` (navigator, teleop, hold, stop) when it changes;
  ``/telemetry/*`` every telemetry field as scalars; ``/timings/*`` milliseconds per stage (perception, BEV,
  guard, plan, cycle); ``/events`` the navigator's events as a text log with levels.

A blueprint (:mod:`genie.viz.blueprint`) goes with every recording. Frames are logged at most every
``RecordingConfig.frame_every_s`` and rows are batched into chunks for ``flush_s``: a recording is mostly
frames, and an unbatched row costs about 2 KiB of chunk headers. rerun-sdk is optional: without it
:func:`make_recorder` returns a recorder that does nothing, so a run never fails for want of a viewer.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from genie.geometry.bev import BevProjector
from genie.geometry.geo import LocalFrame
from genie.viz.blueprint import run_blueprint

log = logging.getLogger(__name__)

#: traversability classes of the camera mask: (id, label, colour RGBA)
MASK_CLASSES = (
    (0, "unknown", (0, 0, 0, 0)),
    (1, "blocked", (230, 40, 40, 140)),
    (2, "marginal", (255, 190, 0, 110)),
    (3, "free", (40, 200, 90, 100)),
)
BLOCKED_BELOW, FREE_FROM = 0.3, 0.6  #: the route planner's thresholds: the same words mean the same values
WARN_EVENTS = {"stuck", "collision_guard", "stall", "intervention_requested", "link_lost", "checkpoint_error"}
ERROR_EVENTS = {"stop_failed", "cycle_hook_failed", "start_failed", "worker_died"}


@dataclass(frozen=True)
class RecordingConfig:
    frame_every_s: float = 1.0  #: camera frame and mask at most this often (mission time)
    bev_every_s: float = 1.0  #: BEV image and paths at most this often
    frame_width: int = 320  #: camera frames are downscaled to this width (the mask with them)
    jpeg_quality: int = 70
    bev_jpeg_quality: int = 90  #: the BEV as an 8-bit grey JPEG: within a few levels of the values
    max_candidates: int = 24  #: candidate paths drawn per plan (evenly sampled from the survivors) …
    candidate_step: int = 4  #: … every this many points of each (the bank's paths are finely sampled)
    #: the whole trajectory is logged this often (decimated to ``trail_points``), the pose every cycle:
    #: logging the growing trail every cycle makes a recording grow with the square of its length
    trail_every_s: float = 5.0
    trail_points: int = 400
    route_every_s: float = 2.0  #: the route is replanned about once a second; drawn this often
    flush_s: float = 1.0  #: rows are batched into chunks this long (also the live viewer's extra delay)
    #: at close the file's chunks are compacted (``rerun rrd optimize``): a run's many small chunks carry
    #: about 2 KiB of headers each
    optimize_on_close: bool = True


class NullRecorder:
    """Records nothing (rerun-sdk not installed, or recording off)."""

    path: Path | None = None

    def cycle(self, info: Any) -> None: ...

    def event(self, ev: dict) -> None: ...

    def command(self, t: float, cmd: Any) -> None: ...

    def set_checkpoints(self, targets: list[Any]) -> None: ...

    def close(self) -> None: ...


def command_source(reason: str, linear: float, angular: float) -> str:
    """Who a command came from, by the reason the navigator gave it."""
    if reason.startswith("teleop"):
        return "teleop"
    if reason.startswith("hold"):
        return "hold"
    if linear == 0.0 and angular == 0.0:
        return "stop"
    return "navigator"


def ellipse(cov: np.ndarray, centre: tuple[float, float], n: int = 16) -> np.ndarray:
    """The 1-σ ellipse of a 2×2 position covariance, as a closed polyline."""
    vals, vecs = np.linalg.eigh(np.asarray(cov, float)[:2, :2])
    radii = np.sqrt(np.maximum(vals, 0.0))
    a = np.linspace(0.0, 2 * math.pi, n + 1)
    pts = vecs @ (radii[:, None] * np.stack([np.cos(a), np.sin(a)]))
    return pts.T + np.asarray(centre, float)


def circle(centre: tuple[float, float], radius: float, n: int = 48) -> np.ndarray:
    a = np.linspace(0.0, 2 * math.pi, n + 1)
    return np.stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)], axis=1)


class RerunRecorder:
    """Writes one ``.rrd`` per run through its own recording stream (parallel runs do not mix)."""

    def __init__(
        self,
        path: str | Path,
        projector: BevProjector,
        map_frame: LocalFrame | None = None,
        config: RecordingConfig | None = None,
        app_id: str = "genie_mission",
        gps_sigma_m: float = 3.0,
        live_url: str | None = None,
    ) -> None:
        import rerun as rr

        self.rr, self.cfg = rr, config or RecordingConfig()
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        batch = rr.ChunkBatcherConfig(flush_tick=self.cfg.flush_s, flush_num_bytes=4 << 20)
        self.rec = rr.RecordingStream(app_id, batcher_config=batch)
        self._sinks(live_url)
        self.rec.send_blueprint(run_blueprint())
        self.projector, self.map_frame = projector, map_frame
        self.gps_sigma_m = gps_sigma_m  #: drawn as each fix's radius: the pose filter's assumed GPS σ
        self._static()
        self.trail: list[list[float]] = []
        self._last_frame_t = self._last_bev_t = self._last_trail_t = self._last_route_t = -math.inf
        self._source: str | None = None
        self._pending_cps: list[tuple[float, float, float]] | None = None
        self._cps: list[tuple[float, float, float]] = []  #: (east, north, radius) in the map frame
        self._reached: list[float] = []

    def _sinks(self, live_url: str | None) -> None:
        """The file, and a live viewer's gRPC endpoint too when one is given (the same data feeds both); a
        viewer that cannot be set up leaves the file alone."""
        rr = self.rr
        if live_url:
            try:
                self.rec.set_sinks(rr.FileSink(str(self.path)), rr.GrpcSink(live_url))
                return
            except Exception as exc:
                log.warning("live Rerun viewer at %s not used: %s", live_url, exc)
        self.rec.save(str(self.path))

    def _static(self) -> None:
        rr = self.rr
        ctx = rr.AnnotationContext([rr.AnnotationInfo(id=i, label=lab, color=c) for i, lab, c in MASK_CLASSES])
        self.rec.log("camera", ctx, static=True)
        self.rec.log("bev/resolution_m", rr.Scalars(self.projector.spec.resolution_m), static=True)

    # -- time and frames --------------------------------------------------------------------------------------

    def _time(self, t: float, rover_t: float | None = None, frame: int | None = None) -> None:
        """Set this thread's times; what is not given is cleared (a command has no frame of its own)."""
        self.rec.reset_time()
        self.rec.set_time("mission_time", duration=float(t))
        if rover_t is not None:
            self.rec.set_time("rover_time", timestamp=float(rover_t))
        if frame is not None:
            self.rec.set_time("frame", sequence=int(frame))

    def _to_map(self, src: LocalFrame | None, x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
        """Navigator ENU → the map frame (the same when no map frame was given)."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        if self.map_frame is None or src is None or src == self.map_frame:
            return x, y
        lat, lon = src.to_latlon(x, y)
        e, n = self.map_frame.to_enu(lat, lon)
        return np.asarray(e, float), np.asarray(n, float)

    # -- per perception cycle -----------------------------------------------------------------------------------

    def cycle(self, info: Any) -> None:
        self._time(info.t, info.frame.timestamp, getattr(info, "frame_index", None))
        if info.t - self._last_frame_t >= self.cfg.frame_every_s:
            self._last_frame_t = info.t
            self._camera(info.frame.image, info.traversability)
        if info.t - self._last_bev_t >= self.cfg.bev_every_s:
            self._last_bev_t = info.t
            self._bev(info.bev, info.plan)
        src = getattr(info, "enu_frame", None)
        self._flush_checkpoints(src)
        self._map(info, src)
        self._scalars(info)

    def _camera(self, rgb: np.ndarray, trav: np.ndarray) -> None:
        rr, w = self.rr, self.cfg.frame_width
        h = max(1, round(rgb.shape[0] * w / rgb.shape[1]))
        small = cv2.resize(rgb, (w, h), interpolation=cv2.INTER_AREA)
        self.rec.log("camera/image", rr.Image(small).compress(jpeg_quality=self.cfg.jpeg_quality))
        t = cv2.resize(np.asarray(trav, np.float32), (w, h), interpolation=cv2.INTER_AREA)
        classes = np.where(t >= FREE_FROM, 3, np.where(t >= BLOCKED_BELOW, 2, 1)).astype(np.uint8)
        classes[~np.isfinite(t)] = 0
        self.rec.log("camera/traversability", rr.SegmentationImage(classes, opacity=0.5))

    def _bev(self, bev: np.ndarray, plan: Any) -> None:
        rr, grid = self.rr, self.projector.spec
        img = np.where(np.isfinite(bev), 1 + np.round(np.nan_to_num(bev) * 254), 0).astype(np.uint8)
        self.rec.log("bev/traversability", rr.Image(img, color_model="L").compress(self.cfg.bev_jpeg_quality))

        def pix(xy: np.ndarray, step: int = 1) -> np.ndarray:
            xy = np.concatenate([xy[:-1:step], xy[-1:]]) if step > 1 and len(xy) > 2 else xy
            r, c = grid.xy_to_cell(xy[:, 0], xy[:, 1])
            return np.stack([c + 0.5, r + 0.5], axis=1).astype(np.float32)

        cands: list[np.ndarray] = []
        fused: list[np.ndarray] = []
        chosen: list[np.ndarray] = []
        if plan is not None:
            cands = [pix(c, self.cfg.candidate_step) for c in plan.free_candidates(self.cfg.max_candidates)]
            fused = [pix(b.path_xy_m) for b in getattr(plan, "branches", []) if len(b.path_xy_m) >= 2]
            if plan.ok and plan.path_xy_m is not None:
                chosen = [pix(plan.path_xy_m)]
        self.rec.log("bev/paths/candidates", rr.LineStrips2D(cands, colors=[[200, 200, 200]], radii=0.3))
        self.rec.log("bev/paths/fused", rr.LineStrips2D(fused, colors=[[255, 152, 0]], radii=0.8))
        self.rec.log("bev/paths/chosen", rr.LineStrips2D(chosen, colors=[[40, 220, 90]], radii=1.2))

    def _map(self, info: Any, src: LocalFrame | None) -> None:
        rr, p = self.rr, info.pose
        if p is not None:
            e, n = self._to_map(src, p.east_m, p.north_m)
            xy = (float(e), float(n))
            self.trail.append(list(xy))
            self.rec.log("map/pose", rr.Points2D([xy], radii=0.6, colors=[[40, 90, 230]]))
            self.rec.log("map/pose/covariance", rr.LineStrips2D([ellipse(p.covariance, xy)], colors=[[40, 90, 230]]))
            if len(self.trail) >= 2 and info.t - self._last_trail_t >= self.cfg.trail_every_s:
                self._last_trail_t = info.t
                self._log_trail()
        route = getattr(info, "route_xy", None)
        if route is not None and len(route) >= 2 and info.t - self._last_route_t >= self.cfg.route_every_s:
            self._last_route_t = info.t
            r = np.asarray(route, float)[::2]
            e, n = self._to_map(src, r[:, 0], r[:, 1])
            self.rec.log("map/route", rr.LineStrips2D([np.stack([e, n], axis=1)], colors=[[255, 152, 0]]))
        tel = getattr(info, "telemetry", None)
        if tel is not None and tel.has_fix and (self.map_frame is not None or src is not None):
            frame = self.map_frame or src
            assert frame is not None
            ge, gn = frame.to_enu(tel.latitude, tel.longitude)
            fix = [[float(ge), float(gn)]]
            self.rec.log("map/gps", rr.Points2D(fix, radii=self.gps_sigma_m, colors=[[160, 60, 200, 90]]))

    def _log_trail(self) -> None:
        step = max(1, len(self.trail) // self.cfg.trail_points)
        pts = self.trail[::step] + ([self.trail[-1]] if (len(self.trail) - 1) % step else [])
        self.rec.log("map/trajectory", self.rr.LineStrips2D([pts], colors=[[40, 90, 230]]))

    def _scalars(self, info: Any) -> None:
        rr, log_ = self.rr, self.rec.log
        p = info.pose
        if p is not None:
            log_("telemetry/speed_mps", rr.Scalars(p.speed_mps))
            log_("telemetry/position_sigma_m", rr.Scalars(p.position_sigma_m))
            log_("telemetry/yaw_sigma_deg", rr.Scalars(math.degrees(p.yaw_sigma_rad)))
        if getattr(info, "to_go_m", None) is not None:
            log_("telemetry/to_go_m", rr.Scalars(float(info.to_go_m)))
        log_("telemetry/guard", rr.Scalars(1.0 if info.guard else 0.0))
        log_("telemetry/checkpoint_index", rr.Scalars(float(info.target_index)))
        tel = getattr(info, "telemetry", None)
        if tel is not None:
            for name in ("battery", "signal_level", "orientation_deg", "speed", "gps_signal", "vibration"):
                v = getattr(tel, name)
                if isinstance(v, int | float) and math.isfinite(v):
                    log_(f"telemetry/rover_{name}", rr.Scalars(float(v)))
            if tel.timestamp is not None:
                log_("telemetry/frame_age_s", rr.Scalars(max(0.0, float(tel.timestamp) - info.frame.timestamp)))
        for stage, ms in (getattr(info, "timings_ms", None) or {}).items():
            log_(f"timings/{stage}_ms", rr.Scalars(float(ms)))
        if info.plan is not None:
            log_("timings/planner_ms", rr.Scalars(float(info.plan.timings_ms.get("total", 0.0))))

    # -- commands, events, checkpoints --------------------------------------------------------------------------

    def command(self, t: float, cmd: Any) -> None:
        rr = self.rr
        self._time(t)
        self.rec.log("commands/linear", rr.Scalars(float(cmd.linear)))
        self.rec.log("commands/angular", rr.Scalars(float(cmd.angular)))
        source = command_source(cmd.reason, cmd.linear, cmd.angular)
        if source != self._source:
            self._source = source
            self.rec.log("commands/source", rr.TextLog(f"{source}: {cmd.reason}", level="INFO"))

    def event(self, ev: dict) -> None:
        kind = ev.get("event", "?")
        t = float(ev.get("t", 0.0))
        self._time(t)
        text = kind + " " + " ".join(f"{k}={v}" for k, v in ev.items() if k not in ("t", "event"))
        failed = kind == "run_end" and ev.get("status") in ("error", "lost_link", "stale_frames", "flipped")
        level = "ERROR" if kind in ERROR_EVENTS or failed else "WARN" if kind in WARN_EVENTS else "INFO"
        self.rec.log("events", self.rr.TextLog(text.strip(), level=level))
        if kind == "checkpoint_reached":
            self._reached.append(t)
            self._log_checkpoints()

    def set_checkpoints(self, targets: list[Any]) -> None:
        """The mission's checkpoints (``Target``: latitude, longitude, radius_m); drawn once a frame to draw
        them in is known."""
        self._pending_cps = [(t.latitude, t.longitude, t.radius_m) for t in targets]
        self._flush_checkpoints(None)

    def _flush_checkpoints(self, src: LocalFrame | None) -> None:
        frame = self.map_frame or src
        if self._pending_cps is None or frame is None:
            return
        cps, self._pending_cps = self._pending_cps, None
        self._cps = []
        for lat, lon, radius in cps:
            e, n = frame.to_enu(lat, lon)
            self._cps.append((float(e), float(n), float(radius)))
        self._log_checkpoints()

    def _log_checkpoints(self) -> None:
        if not self._cps:
            return
        rr = self.rr
        labels = [
            f"CP{i + 1}" + (f" ✓ {self._reached[i]:.0f} s" if i < len(self._reached) else "")
            for i in range(len(self._cps))
        ]
        xy = [[e, n] for e, n, _r in self._cps]
        self.rec.log("map/checkpoints", rr.Points2D(xy, radii=0.8, colors=[[230, 40, 40]], labels=labels))
        rings = [circle((e, n), r) for e, n, r in self._cps]
        self.rec.log("map/checkpoints/radius", rr.LineStrips2D(rings, colors=[[230, 40, 40, 120]]))

    def close(self) -> None:
        if len(self.trail) >= 2:
            self._log_trail()
        self.rec.flush()
        self.rec.disconnect()
        if self.cfg.optimize_on_close:
            optimize(self.path)


def optimize(path: Path, timeout_s: float = 120.0) -> bool:
    """Compact a finished recording's chunks in place with the ``rerun`` CLI; False (file untouched) when
    the CLI is missing or fails."""
    import subprocess

    from genie.viz.rrd_contents import rerun_cli

    tmp = path.with_suffix(".optimizing.rrd")
    try:
        subprocess.run(
            [rerun_cli(), "rrd", "optimize", str(path), "-o", str(tmp)],
            check=True,
            capture_output=True,
            timeout=timeout_s,
        )
        tmp.replace(path)
        return True
    except (OSError, subprocess.SubprocessError) as exc:
        log.warning("recording %s left as written (not compacted): %s", path, exc)
        tmp.unlink(missing_ok=True)
        return False


def make_recorder(
    path: str | Path | None,
    projector: BevProjector,
    map_frame: LocalFrame | None = None,
    config: RecordingConfig | None = None,
    gps_sigma_m: float = 3.0,
    live_url: str | None = None,
) -> RerunRecorder | NullRecorder:
    """A Rerun recorder writing ``path`` (and streaming to ``live_url``, a viewer's gRPC URL), or a no-op one
    when path is None or rerun-sdk is missing."""
    if path is None:
        return NullRecorder()
    try:
        return RerunRecorder(path, projector, map_frame, config, gps_sigma_m=gps_sigma_m, live_url=live_url)
    except ImportError:
        log.warning("rerun-sdk is not installed: no .rrd recording (pip install rerun-sdk)")
        return NullRecorder()
