"""The simulated rover behind the SDK API: world, dynamics, sensors, link, frames and missions.

All state moves in fixed 20 ms steps of simulation time, caught up lazily to the clock whenever anything
is asked (and by the server's ticker), so behaviour depends only on *when in simulation time* requests
arrive — never on how fast the host is — and a lock-step run repeats exactly. The watchdog, frame
ticks, telemetry ticks and link delays are all evaluated inside those steps.

Link model: a command reaches the rover one latency later (or is lost); a telemetry message or a frame
reaches the SDK one latency after it was produced (frames may be dropped or arrive late). Only
*delivered* commands refresh the watchdog, exactly as the SDK's confirmed deliveries do.
"""

from __future__ import annotations

import base64
import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from genie.geometry.geo import wrap_360
from genie.geometry.mount import CameraMount
from genie.geometry.robots import RobotProfile, get_profile
from genie.sim import materials as M
from genie.sim.clock import SimClock
from genie.sim.dynamics import Dynamics, RobotState
from genie.sim.effects import Effects, FrameMotion, encode_jpeg, encode_png
from genie.sim.environment import Environment
from genie.sim.mission import MissionBackend, SdkError
from genie.sim.render import Frame, Renderer
from genie.sim.scenarios import Scenario, hours
from genie.sim.sensors import Battery, Compass, CompassConfig, Gps, GpsConfig, Imu, wheel_rpms
from genie.sim.world import World
from genie.sim.worldgen import generate

DT = 0.02
V2_FRAME_TIMEOUT_S = 2.0
FAULT_KINDS = ("link_down", "frames_503", "gps_loss", "latency_spike")
REAR_SIZE = (480, 270)
_CAMERA_LABEL = {"front": "Front", "rear": "Rear"}


def build_world(sc: Scenario) -> World:
    w = sc.world
    world = generate(
        w.layout,
        w.seed,
        size_m=w.size_m,
        resolution_m=w.resolution_m,
        origin=(w.origin.lat, w.origin.lon),
        pedestrians=w.pedestrians,
        clutter=w.clutter,
        trees=w.trees,
        puddles=w.puddles,
        n_checkpoints=sc.mission.checkpoints if sc.mission else None,
        name=sc.name,
    )
    if sc.mission and sc.mission.checkpoint_list:
        pts = [world.frame.to_enu(p.lat, p.lon) for p in sc.mission.checkpoint_list]
        world.checkpoints_xy = np.array(pts, dtype=np.float64)
    if sc.robot.start is not None:
        world.start_xy = (sc.robot.start.east_m, sc.robot.start.north_m)
        world.start_yaw = math.radians(90.0 - sc.robot.start.heading_deg)
    return world


def sensor_configs(sc: Scenario) -> tuple[GpsConfig, CompassConfig]:
    """Profile defaults (the Zero's GPS is steadier than the Mini's), overridden by the scenario."""
    mini = "mini" in sc.robot.profile
    s = sc.sensors
    gps = GpsConfig(
        noise_m=s.gps_noise_m if s.gps_noise_m is not None else (2.0 if mini else 0.8),
        bias_sigma_m=s.gps_bias_m if s.gps_bias_m is not None else (2.5 if mini else 1.2),
        jump_prob=s.gps_jump_prob if s.gps_jump_prob is not None else (0.03 if mini else 0.008),
        jump_m=s.gps_jump_m,
    )
    compass = CompassConfig(
        noise_deg=s.compass_noise_deg if s.compass_noise_deg is not None else (4.0 if mini else 2.0),
        bias_deg=s.compass_bias_deg if s.compass_bias_deg is not None else (6.0 if mini else 3.0),
    )
    return gps, compass


@dataclass
class FrameSnap:
    """A camera frame as captured: the pose it shows and when the SDK gets it."""

    index: int
    capture_t: float
    arrival_t: float
    pose: tuple[float, float, float]
    v: float
    w: float
    lamp: bool
    b64: str | None = None
    rgb: np.ndarray | None = None
    render: Frame | None = None


@dataclass
class Fault:
    kind: str
    start: float
    end: float
    latency_ms: float = 0.0


@dataclass
class _Cmd:
    linear: float = 0.0
    angular: float = 0.0
    lamp: int = 0

    @property
    def moving(self) -> bool:
        return self.linear != 0.0 or self.angular != 0.0


@dataclass
class Counters:
    commands_received: int = 0
    commands_delivered: int = 0
    commands_lost: int = 0
    watchdog_stops: int = 0
    frames_captured: int = 0
    frames_dropped: int = 0
    frames_late: int = 0
    telemetry_sent: int = 0
    telemetry_lost: int = 0


@dataclass
class _CameraState:
    name: str
    renderer: Renderer | None = None
    effects: Effects | None = None
    queue: deque = field(default_factory=deque)
    latest: FrameSnap | None = None
    captures: int = 0
    failures: int = 0
    last_error: str | None = None


class Simulator:
    """One simulated rover. Thread-safe: every public method takes the lock and catches up time first."""

    def __init__(self, scenario: Scenario, clock: SimClock | None = None, world: World | None = None) -> None:
        self.lock = threading.RLock()
        #: (wall time, linear, angular) of the last commands taken, across scenario loads (GET /sim/commands)
        self.command_log: deque[tuple[float, float, float]] = deque(maxlen=4000)
        self.load(scenario, clock, world)

    # -- setup ------------------------------------------------------------------------------------

    def load(self, scenario: Scenario, clock: SimClock | None = None, world: World | None = None) -> None:
        with self.lock:
            sc = scenario
            self.scenario = sc
            self.clock = clock or SimClock(sc.clock.mode, sc.clock.speed, sc.clock.epoch)
            self.profile: RobotProfile = get_profile(sc.robot.profile)
            self.world = world if world is not None else build_world(sc)
            self.env = Environment(hours(sc.environment.time_of_day), sc.environment.weather, sc.environment.glare)
            self.dynamics = Dynamics(self.world, self.profile)
            seed = sc.world.seed
            self.rng = np.random.default_rng(seed + 1000)  # link
            gps_cfg, compass_cfg = sensor_configs(sc)
            self.gps = Gps(gps_cfg, np.random.default_rng(seed + 1001))
            self.compass = Compass(compass_cfg, np.random.default_rng(seed + 1002))
            self.imu = Imu(np.random.default_rng(seed + 1003))
            self.battery = Battery(sc.robot.battery_pct)
            sx, sy = self.world.start_xy
            self.state = RobotState(float(sx), float(sy), float(self.world.start_yaw))
            self.t = 0.0
            self.t_base = self.clock.now()  # simulation time when this scenario was loaded
            self.cmd = _Cmd()
            self.pending: list[tuple[float, _Cmd]] = []
            self.last_delivered_t: float | None = None
            self.last_received_t: float | None = None
            self.stop_pending = False
            self.telemetry: dict[str, Any] = {}
            self.telemetry_t: float | None = None
            self.tel_queue: deque = deque()
            self.gps_xy: tuple[float, float] | None = None
            self.gps_signal = 0.0
            self.imu_batch: dict[str, list] = {"accels": [], "gyros": [], "mags": []}
            self._imu_cur: dict[str, list] = {"accels": [], "gyros": [], "mags": []}
            self._rpms: deque = deque(maxlen=10)
            self.next_tel = 0.0
            self.next_gps = 0.0
            self.next_imu_batch = 2.0
            self.next_frame = 0.0
            self.frame_index = 0
            self.cameras = {"front": _CameraState("front")}
            if sc.has_rear_camera:
                self.cameras["rear"] = _CameraState("rear")
            self.faults: list[Fault] = []
            self.counters = Counters()
            cps = [self.world.frame.to_latlon(float(x), float(y)) for x, y in self.world.checkpoints_xy]
            self.mission = MissionBackend(
                slug=sc.mission_slug,
                checkpoints_latlon=[(float(a), float(b)) for a, b in cps],
                radius_m=sc.mission.radius_m if sc.mission else 15.0,
                rng=np.random.default_rng(seed + 1004),
            )
            self.start_wall_epoch = self.clock.epoch()

    def reset(self) -> None:
        """Back to the start of the same scenario and world (mission history cleared too)."""
        with self.lock:
            self.load(self.scenario, self.clock, self.world)

    # -- time -------------------------------------------------------------------------------------

    def sim_now(self) -> float:
        """Seconds since this scenario was loaded (the time the physics runs on)."""
        return self.clock.now() - self.t_base

    def epoch(self, t: float | None = None) -> float:
        return self.clock.epoch((self.t if t is None else t) + self.t_base)

    def advance(self) -> None:
        """Catch the world up with the clock."""
        with self.lock:
            self.advance_to(self.sim_now())

    def advance_to(self, t_target: float) -> None:
        with self.lock:
            while self.t + DT <= t_target + 1e-9:
                self._substep()

    def step(self, seconds: float) -> None:
        """Lock-step: move the clock and the world forward by ``seconds``."""
        with self.lock:
            self.clock.advance(seconds)
            self.advance()

    def _fault(self, kind: str, t: float | None = None) -> Fault | None:
        t = self.t if t is None else t
        return next((f for f in self.faults if f.kind == kind and f.start <= t < f.end), None)

    def link_down(self, t: float | None = None) -> bool:
        return self._fault("link_down", t) is not None

    def _latency(self) -> float:
        lk = self.scenario.link
        lat = lk.latency_ms + self.rng.uniform(-1, 1) * lk.jitter_ms
        spike = self._fault("latency_spike")
        if spike:
            lat += spike.latency_ms
        return max(0.0, lat) / 1000.0

    # -- the step ---------------------------------------------------------------------------------

    def _substep(self) -> None:
        t = self.t + DT
        lk = self.scenario.link
        down = self.link_down(t)
        # commands reaching the rover
        if self.pending and not down:
            keep = []
            for arrival, c in self.pending:
                if arrival <= t:
                    self.cmd = c
                    self.last_delivered_t = arrival
                    self.counters.commands_delivered += 1
                else:
                    keep.append((arrival, c))
            self.pending = keep
        # the SDK's dead-man watchdog, in simulation time
        wd = self.scenario.watchdog_s
        if wd > 0 and self.cmd.moving and self.last_delivered_t is not None and t - self.last_delivered_t >= wd:
            self.cmd = _Cmd(0.0, 0.0, self.cmd.lamp)
            self.counters.watchdog_stops += 1
            self.stop_pending = down
        if self.stop_pending and not down:
            self.stop_pending = False
            self.last_delivered_t = t
        s = self.state
        self.dynamics.step(s, self.cmd.linear, self.cmd.angular, DT, t)
        self.battery.step(DT, s.v)
        rough = float(M.ROUGHNESS[s.material])
        self._imu_cur["accels"].append(self.imu.accel(s.accel_fwd, s.v, s.w, rough, self.epoch(t)))
        if t >= self.next_imu_batch:  # the rover reports its IMU every 2 s
            self._imu_cur["gyros"].append(self.imu.gyro(s.w, self.epoch(t)))
            self._imu_cur["mags"].append(self.imu.mag(s.yaw, self.epoch(t)))
            self.imu_batch = self._imu_cur
            self._imu_cur = {"accels": [], "gyros": [], "mags": []}
            self.next_imu_batch += 2.0
        if t >= self.next_gps:
            self.next_gps += 1.0 / self.gps.cfg.rate_hz
            if self._fault("gps_loss", t):
                self.gps_signal = 0.0
            else:
                self.gps_xy = self.gps.fix(s.x, s.y, t)
                self.gps_signal = float(np.clip(31.25 + self.rng.normal(0, 1.5), 20, 40))
        if t >= self.next_tel:
            self.next_tel += 1.0 / lk.telemetry_hz
            track = self.profile.footprint_width_m * 0.85
            radius = 0.05 if "mini" in self.profile.name else 0.075
            self._rpms.append(wheel_rpms(s.v, s.w, track, radius, self.epoch(t)))
            if down or self.rng.random() < lk.loss:
                self.counters.telemetry_lost += 1
            else:
                self.tel_queue.append((t + self._latency(), self._telemetry_message(t)))
                self.counters.telemetry_sent += 1
        while self.tel_queue and self.tel_queue[0][0] <= t:
            arrival, msg = self.tel_queue.popleft()
            msg["timestamp"] = self.epoch(arrival)
            self.telemetry, self.telemetry_t = msg, arrival
        if t >= self.next_frame:
            self.next_frame += 1.0 / lk.fps
            self.frame_index += 1
            for cam in self.cameras.values():
                cam.captures += 1
                self.counters.frames_captured += 1
                if down or self.rng.random() < lk.frame_drop:
                    cam.failures += 1
                    self.counters.frames_dropped += 1
                    continue
                delay = self._latency()
                if self.rng.random() < lk.late_frame_prob:
                    delay += lk.late_frame_ms / 1000.0 * self.rng.uniform(0.5, 1.5)
                    self.counters.frames_late += 1
                cam.queue.append(
                    FrameSnap(self.frame_index, t, t + delay, (s.x, s.y, s.yaw), s.v, s.w, bool(self.cmd.lamp))
                )
        for cam in self.cameras.values():
            arrived = [f for f in cam.queue if f.arrival_t <= t]
            if arrived:
                cam.queue = deque(f for f in cam.queue if f.arrival_t > t)
                newest = max(arrived, key=lambda f: f.capture_t)
                if cam.latest is None or newest.capture_t > cam.latest.capture_t:
                    cam.latest = newest
        self.t = t

    def _telemetry_message(self, t: float) -> dict[str, Any]:
        s = self.state
        lat = lon = None
        if self.gps_xy is not None:
            lat, lon = self.world.frame.to_latlon(*self.gps_xy)
        signal = self.scenario.link.signal_level
        if self._fault("latency_spike", t):
            signal = max(0, signal - 2)
        return {
            "battery": round(self.battery.pct, 1),
            "signal_level": signal,
            "orientation": int(round(float(wrap_360(self.compass.heading_deg(s.yaw))))) % 360,
            "lamp": int(self.cmd.lamp),
            "speed": round(abs(s.v), 3),
            "gps_signal": round(self.gps_signal, 2),
            "latitude": None if lat is None else float(lat),
            "longitude": None if lon is None else float(lon),
            "vibration": round(
                float(M.ROUGHNESS[s.material]) * min(abs(s.v), 1.2) * 0.8 + abs(self.rng.normal(0, 0.01)), 3
            ),
            "timestamp": None,
            "accels": [list(r) for r in self.imu_batch["accels"]],
            "gyros": [list(r) for r in self.imu_batch["gyros"]],
            "mags": [list(r) for r in self.imu_batch["mags"]],
            "rpms": [list(r) for r in self._rpms],
        }

    # -- SDK operations ---------------------------------------------------------------------------

    def control(self, body: Any) -> dict:
        with self.lock:
            self.advance()
            self.mission.gate()
            cmd = body.get("command") if isinstance(body, dict) else None
            if not cmd:
                raise SdkError(400, "Command not provided")
            if not isinstance(cmd, dict):
                raise SdkError(400, "Invalid command: expected an object with linear, angular and lamp")
            values = {}
            for key in ("linear", "angular"):
                v = cmd.get(key, 0.0)
                if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                    raise SdkError(400, f"Invalid command: {key} must be a number in [-1, 1], got {v!r}")
                if abs(v) > 1.0:
                    if self.scenario.strict_control:
                        raise SdkError(400, f"Invalid command: {key} must be within [-1, 1], got {v!r}")
                    v = max(-1.0, min(1.0, float(v)))
                values[key] = float(v)
            lamp = cmd.get("lamp", self.cmd.lamp)
            if isinstance(lamp, str) or lamp not in (0, 1):
                raise SdkError(400, f"Invalid command: lamp must be 0 or 1, got {lamp!r}")
            c = _Cmd(values["linear"], values["angular"], int(lamp))
            self.counters.commands_received += 1
            self.command_log.append((time.time(), c.linear, c.angular))
            self.last_received_t = self.t
            if self.link_down():
                raise SdkError(500, "Failed to send control command: rover link is down")
            if self.stop_pending and c.moving:
                raise SdkError(500, "Failed to send control command: watchdog safety stop pending")
            if self.rng.random() < self.scenario.link.loss:
                self.counters.commands_lost += 1
            else:
                # the SDK's link to the rover is an ordered channel: jitter delays, never reorders
                arrival = self.t + self._latency()
                if self.pending:
                    arrival = max(arrival, self.pending[-1][0])
                self.pending.append((arrival, c))
            return {"message": "Command sent successfully"}

    def data(self) -> dict:
        with self.lock:
            self.advance()
            self.mission.gate()
            return dict(self.telemetry)

    def _camera(self, name: str) -> _CameraState:
        cam = self.cameras.get(name)
        if cam is None:
            raise SdkError(404, f"{_CAMERA_LABEL[name]} camera is not available")
        return cam

    def warm(self) -> None:
        """Build the renderers now (textures, shadows, ray tables) so the first frame request is fast."""
        with self.lock:
            for name in self.cameras:
                self.renderer(name)

    def renderer(self, name: str) -> Renderer:
        cam = self._camera(name)
        if cam.renderer is None:
            p = self.profile
            if name == "front":
                camera, mount = p.camera, p.mount
                k = self.scenario.robot.front_camera_scale
                if k != 1.0:
                    camera = camera.scaled(round(camera.width * k), round(camera.height * k))
            else:
                camera = p.camera.scaled(*REAR_SIZE)
                mount = CameraMount(
                    height_m=p.mount.height_m, pitch_rad=p.mount.pitch_rad, yaw_rad=math.pi, x_m=-p.mount.x_m
                )
            cam.renderer = Renderer(self.world, camera, mount, self.env)
            fx = getattr(camera, "fx", 500.0)
            cam.effects = Effects(camera.width, camera.height, self.env, self.scenario.world.seed, fx)
        return cam.renderer

    def render_snap(self, name: str, snap: FrameSnap) -> FrameSnap:
        """Render (once) what a captured frame shows, with the link's artefacts."""
        if snap.rgb is None:
            r = self.renderer(name)
            x, y, yaw = snap.pose
            fr = r.render(x, y, yaw, snap.capture_t, snap.lamp)
            rgb = fr.rgb
            if self.scenario.link.effects:
                cam = self.cameras[name]
                rgb = cam.effects.apply(rgb, snap.index, FrameMotion(snap.v, snap.w), r.sun_pixel(yaw))
            snap.rgb, snap.render = rgb, fr
        return snap

    def fresh_frame(self, name: str) -> FrameSnap:
        """The newest frame the SDK has, or the SDK's 503 when there is no fresh one."""
        cam = self._camera(name)
        label = _CAMERA_LABEL[name]
        if self._fault("frames_503"):
            cam.last_error = f"{label} frame capture failed (fault injected)"
            raise SdkError(503, cam.last_error)
        snap = cam.latest
        if snap is None or self.t - snap.capture_t > V2_FRAME_TIMEOUT_S:
            cam.last_error = f"{label} frame capture timed out after {V2_FRAME_TIMEOUT_S:g} s"
            raise SdkError(503, cam.last_error)
        return self.render_snap(name, snap)

    def jpeg_b64(self, name: str, snap: FrameSnap) -> str:
        if snap.b64 is None:
            snap.b64 = base64.b64encode(encode_jpeg(snap.rgb, self.scenario.link.jpeg_quality)).decode("ascii")
        return snap.b64

    def v2_frame(self, name: str) -> dict:
        with self.lock:
            self.advance()
            self.mission.gate()
            snap = self.fresh_frame(name)
            return {f"{name}_frame": self.jpeg_b64(name, snap), "timestamp": self.epoch(snap.capture_t)}

    def v2_screenshot(self) -> dict:
        with self.lock:
            self.advance()
            self.mission.gate()
            out: dict[str, Any] = {}
            newest = None
            for name in self.cameras:
                snap = self.fresh_frame(name)
                ts = self.epoch(snap.capture_t)
                out[f"{name}_frame"] = self.jpeg_b64(name, snap)
                out[f"{name}_timestamp"] = ts
                newest = ts if newest is None else max(newest, ts)
            if not out:
                raise SdkError(404, "Frames not available")
            out["timestamp"] = newest
            return out

    def screenshot(self, view_types: str | None) -> dict:
        with self.lock:
            self.advance()
            self.mission.gate()
            views = [v.strip() for v in (view_types or "rear,map,front").split(",") if v.strip()]
            for v in views:
                if v not in ("front", "rear", "map"):
                    raise SdkError(400, f"Invalid view type: {v}")
            missing = [v for v in views if v != "map" and v not in self.cameras]
            if missing:
                raise SdkError(404, f"Views not available: {', '.join(missing)}")
            out: dict[str, Any] = {}
            for v in views:
                img = self.map_view() if v == "map" else self.fresh_frame(v).rgb
                out[f"{v}_frame"] = base64.b64encode(encode_png(img)).decode("ascii")
            out["timestamp"] = self.epoch()
            return out

    def map_view(self, width: int = 1024, height: int = 576, m_per_px: float = 0.1) -> np.ndarray:
        """North-up top-down map around the robot with the route and checkpoints."""
        w, s = self.world, self.state
        xs = s.x + (np.arange(width) - width / 2) * m_per_px
        ys = s.y - (np.arange(height) - height / 2) * m_per_px
        mat = w.material_at(xs[None, :], ys[:, None])
        img = M.MEAN_RGB[mat].astype(np.uint8)

        def px(p: np.ndarray) -> np.ndarray:
            p = np.asarray(p, float).reshape(-1, 2)
            return np.stack(
                [(p[:, 0] - s.x) / m_per_px + width / 2, -(p[:, 1] - s.y) / m_per_px + height / 2], 1
            ).astype(np.int32)

        for x, y, r, *_ in w.cylinders.data:
            cv2.circle(img, tuple(px([x, y])[0]), max(1, int(r / m_per_px)), (40, 40, 40), -1)
        if len(w.route_xy):
            cv2.polylines(img, [px(w.route_xy)], False, (250, 200, 40), 1, cv2.LINE_AA)
        for k, (x, y) in enumerate(w.checkpoints_xy):
            cv2.circle(img, tuple(px([x, y])[0]), 6, (230, 40, 40), 2, cv2.LINE_AA)
            cv2.putText(img, str(k + 1), tuple(px([x, y])[0] + 8), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (230, 40, 40), 1)
        tip = px([s.x + 1.2 * math.cos(s.yaw), s.y + 1.2 * math.sin(s.yaw)])[0]
        cv2.arrowedLine(img, tuple(px([s.x, s.y])[0]), tuple(tip), (20, 90, 230), 3, cv2.LINE_AA, tipLength=0.4)
        return img

    def _confirm_stop(self) -> bool:
        """The SDK's own stop before the final checkpoint / end of mission; False when it cannot be confirmed."""
        if self.link_down():
            return False
        self.cmd = _Cmd(0.0, 0.0, self.cmd.lamp)
        self.pending = []
        self.last_delivered_t = self.t
        self.stop_pending = False
        return True

    def _telemetry_latlon(self) -> tuple[float | None, float | None]:
        return self.telemetry.get("latitude"), self.telemetry.get("longitude")

    def start_mission(self) -> dict:
        with self.lock:
            self.advance()
            return self.mission.start(self.epoch())

    def checkpoints_list(self) -> dict:
        with self.lock:
            self.advance()
            return self.mission.checkpoints_list()

    def checkpoint_reached(self) -> dict:
        with self.lock:
            self.advance()
            lat, lon = self._telemetry_latlon()
            return self.mission.checkpoint_reached(lat, lon, self.epoch(), self._confirm_stop)

    def end_mission(self) -> dict:
        with self.lock:
            self.advance()
            return self.mission.end(self.epoch(), self._confirm_stop)

    def intervention_start(self) -> dict:
        with self.lock:
            self.advance()
            lat, lon = self._telemetry_latlon()
            return self.mission.intervention_start(lat, lon, self.epoch())

    def intervention_end(self) -> dict:
        with self.lock:
            self.advance()
            return self.mission.intervention_end(self.epoch())

    def speak(self, body: Any) -> dict:
        with self.lock:
            self.advance()
            self.mission.gate()
            text = body.get("text") if isinstance(body, dict) else None
            if not text or not isinstance(text, str):
                raise SdkError(400, "Text not provided")
            return {"message": "Speech sent to rover"}

    def status(self) -> dict:
        with self.lock:
            self.advance()
            down = self.link_down()
            video = {}
            for name, cam in self.cameras.items():
                age = None if cam.latest is None else round(self.t - cam.latest.capture_t, 3)
                video[name] = {
                    "loop_running": True,
                    "latest_frame_age_s": age,
                    "captures_total": cam.captures,
                    "failures_total": cam.failures,
                    "last_error": cam.last_error,
                }
            if "rear" not in video:
                video["rear"] = {
                    "loop_running": False,
                    "latest_frame_age_s": None,
                    "captures_total": 0,
                    "failures_total": 0,
                    "last_error": "Rear camera is not available",
                }
            c = self.counters
            return {
                "browser_ready": True,
                "browser_error": None,
                "mission_started": self.mission.session is not None,
                "rtm": {
                    "ready": not down,
                    "aborted": False,
                    "dispatched": c.commands_received,
                    "delivered": c.commands_delivered,
                    "failed": c.commands_lost,
                    "last_error": "rover link is down" if down else None,
                    "last_delivered_at": None if self.last_delivered_t is None else self.epoch(self.last_delivered_t),
                },
                "video": video,
                "ingest_connected": not down,
                "ingest_connections": 0 if down else 1,
                "telemetry_age_s": None if self.telemetry_t is None else round(self.t - self.telemetry_t, 3),
            }

    # -- simulator-only -----------------------------------------------------------------------------

    def add_fault(self, kind: str, duration_s: float, latency_ms: float = 0.0) -> Fault:
        if kind not in FAULT_KINDS:
            raise SdkError(400, f"unknown fault kind {kind!r}; known: {', '.join(FAULT_KINDS)}")
        if not (duration_s > 0 and math.isfinite(duration_s)):
            raise SdkError(400, f"duration_s must be a positive number, got {duration_s!r}")
        with self.lock:
            self.advance()
            f = Fault(kind, self.t, self.t + duration_s, latency_ms)
            self.faults.append(f)
            return f

    def active_faults(self) -> list[dict]:
        with self.lock:
            self.advance()
            return [
                {"kind": f.kind, "remaining_s": round(f.end - self.t, 3), "latency_ms": f.latency_ms}
                for f in self.faults
                if f.start <= self.t < f.end
            ]

    def true_state(self) -> dict:
        with self.lock:
            self.advance()
            s = self.state
            lat, lon = self.world.frame.to_latlon(s.x, s.y)
            return {
                "sim_time_s": round(self.t, 4),
                "timestamp": self.epoch(),
                "clock": self.clock.describe(),
                "scenario": self.scenario.name,
                "profile": self.profile.name,
                "east_m": s.x,
                "north_m": s.y,
                "yaw_rad": s.yaw,
                "heading_deg": float(wrap_360(90.0 - math.degrees(s.yaw))),
                "latitude": float(lat),
                "longitude": float(lon),
                "speed_mps": s.v,
                "yaw_rate_rps": s.w,
                "surface": M.MATERIALS[s.material].name,
                "collisions": s.collisions,
                "in_contact": s.in_contact,
                "flipped": s.flipped,
                "flip_reason": s.flip_reason,
                "odometer_m": s.odometer_m,
                "command": {"linear": self.cmd.linear, "angular": self.cmd.angular, "lamp": self.cmd.lamp},
                "watchdog_stops": self.counters.watchdog_stops,
                "stop_pending": self.stop_pending,
                "counters": self.counters.__dict__.copy(),
                "checkpoints_enu": self.world.checkpoints_xy.tolist(),
                "faults": [f.kind for f in self.faults if f.start <= self.t < f.end],
            }

    def teleport(self, x: float, y: float, yaw: float) -> None:
        with self.lock:
            self.advance()
            s = self.state
            s.x, s.y, s.yaw, s.v, s.w = x, y, yaw, 0.0, 0.0
            s.in_contact = False
