"""The simulated rover behind the SDK API: one lock, one clock, and the fixed step that moves every part.

All state moves in fixed 20 ms steps of simulation time, caught up lazily to the clock whenever anything
is asked (and by the server's ticker), so behaviour depends only on *when in simulation time* requests
arrive — never on how fast the host is — and a lock-step run repeats exactly. The watchdog, frame
ticks, telemetry ticks and link delays are all evaluated inside those steps.

Link model: a command reaches the rover one latency later (or is lost); a telemetry message or a frame
reaches the SDK one latency after it was produced (frames may be dropped or arrive late). Only
*delivered* commands refresh the watchdog, exactly as the SDK's confirmed deliveries do.

The parts are collaborators rebuilt on every scenario load: the link (:mod:`genie.sim.link`), the
telemetry feed (:mod:`genie.sim.telemetry`), the cameras (:mod:`genie.sim.cameras`), the injected
faults (:mod:`genie.sim.faults`) and the SDK's mission backend (:mod:`genie.sim.mission`). This class
is the SDK's operations over them, each taken under the lock after catching up time.
"""

from __future__ import annotations

import base64
import functools
import threading
import time
from collections import deque
from typing import Any

import numpy as np

from genie.geometry.robots import RobotProfile, get_profile
from genie.sim.cameras import REAR_SIZE, V2_FRAME_TIMEOUT_S, CameraRig, CameraState, FrameSnap
from genie.sim.clock import SimClock
from genie.sim.drive_command import parse_control
from genie.sim.dynamics import Dynamics, RobotState
from genie.sim.effects import encode_png
from genie.sim.environment import Environment
from genie.sim.faults import FAULT_KINDS, Fault, FaultSchedule, check_fault_request
from genie.sim.link import Counters, SimulatedLink
from genie.sim.map_view import map_view
from genie.sim.mission import MissionBackend, SdkError
from genie.sim.render import Renderer
from genie.sim.reports import sdk_status, true_state
from genie.sim.scenario_world import build_world
from genie.sim.scenarios import Scenario, hours
from genie.sim.sensors import Compass
from genie.sim.telemetry import TelemetryFeed, sensor_configs
from genie.sim.world import World

__all__ = [
    "DT",
    "FAULT_KINDS",
    "REAR_SIZE",
    "V2_FRAME_TIMEOUT_S",
    "Counters",
    "Fault",
    "FrameSnap",
    "Simulator",
    "build_world",
    "sensor_configs",
]

DT = 0.02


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
            sx, sy = self.world.start_xy
            self.state = RobotState(float(sx), float(sy), float(self.world.start_yaw))
            self.t = 0.0
            self.t_base = self.clock.now()  # simulation time when this scenario was loaded
            self.faults = FaultSchedule()
            self.counters = Counters()
            self.link = SimulatedLink(sc, np.random.default_rng(seed + 1000), self.faults, self.counters)
            self.feed = TelemetryFeed(sc, self.profile, self.world.frame, self.link, self.epoch)
            self.rig = CameraRig(sc, self.profile, self.world, self.env, self.link)
            self.cameras: dict[str, CameraState] = self.rig.cameras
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

    @property
    def compass(self) -> Compass:
        return self.feed.compass

    @property
    def gps_xy(self) -> tuple[float, float] | None:
        """The newest GPS fix on the rover (ENU metres), before it crosses the link."""
        return self.feed.gps_xy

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

    def link_down(self, t: float | None = None) -> bool:
        return self.link.down(self.t if t is None else t)

    def _substep(self) -> None:
        # the parts' order is the order of their draws from the link's random generator: keep it
        t, now = self.t + DT, self.t
        down = self.link.down(t)
        self.link.deliver(t, down)
        s, cmd = self.state, self.link.cmd
        self.dynamics.step(s, cmd.linear, cmd.angular, DT, t)
        self.feed.sample(t, DT, s)
        self.feed.send(t, now, down, s)
        self.feed.receive(t)
        self.rig.capture(t, now, down, s)
        self.rig.receive(t)
        self.t = t

    # -- SDK operations: control and telemetry --------------------------------------------------------

    def control(self, body: Any) -> dict:
        with self.lock:
            self.advance()
            self.mission.gate()
            link = self.link
            c = parse_control(body, link.cmd.lamp, self.scenario.strict_control)
            self.counters.commands_received += 1
            self.command_log.append((time.time(), c.linear, c.angular))
            link.received(c, self.t)
            if link.down(self.t):
                raise SdkError(500, "Failed to send control command: rover link is down")
            if link.stop_pending and c.moving:
                raise SdkError(500, "Failed to send control command: watchdog safety stop pending")
            link.send(c, self.t)
            return {"message": "Command sent successfully"}

    def data(self) -> dict:
        with self.lock:
            self.advance()
            self.mission.gate()
            return dict(self.feed.telemetry)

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
            return sdk_status(self)

    # -- SDK operations: frames -------------------------------------------------------------------------

    def _camera(self, name: str) -> CameraState:
        return self.rig.camera(name)

    def warm(self) -> None:
        """Build the renderers now (textures, shadows, ray tables) so the first frame request is fast."""
        with self.lock:
            for name in self.cameras:
                self.renderer(name)

    def renderer(self, name: str) -> Renderer:
        return self.rig.renderer(name)

    def fresh_frame(self, name: str) -> FrameSnap:
        """The newest frame the SDK has, or the SDK's 503 when there is no fresh one."""
        return self.rig.fresh_frame(name, self.t)

    def v2_frame(self, name: str) -> dict:
        with self.lock:
            self.advance()
            self.mission.gate()
            snap = self.fresh_frame(name)
            return {f"{name}_frame": self.rig.jpeg_b64(snap), "timestamp": self.epoch(snap.capture_t)}

    def v2_screenshot(self) -> dict:
        with self.lock:
            self.advance()
            self.mission.gate()
            out: dict[str, Any] = {}
            newest = None
            for name in self.cameras:
                snap = self.fresh_frame(name)
                ts = self.epoch(snap.capture_t)
                out[f"{name}_frame"] = self.rig.jpeg_b64(snap)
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
        return map_view(self.world, self.state, width, height, m_per_px)

    # -- SDK operations: missions and interventions -------------------------------------------------------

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
            lat, lon = self.feed.latlon()
            confirm_stop = functools.partial(self.link.confirm_stop, self.t)
            return self.mission.checkpoint_reached(lat, lon, self.epoch(), confirm_stop)

    def end_mission(self) -> dict:
        with self.lock:
            self.advance()
            return self.mission.end(self.epoch(), functools.partial(self.link.confirm_stop, self.t))

    def intervention_start(self) -> dict:
        with self.lock:
            self.advance()
            lat, lon = self.feed.latlon()
            return self.mission.intervention_start(lat, lon, self.epoch())

    def intervention_end(self) -> dict:
        with self.lock:
            self.advance()
            return self.mission.intervention_end(self.epoch())

    # -- simulator-only -----------------------------------------------------------------------------

    def add_fault(self, kind: str, duration_s: float, latency_ms: float = 0.0) -> Fault:
        check_fault_request(kind, duration_s)
        with self.lock:
            self.advance()
            return self.faults.add(kind, self.t, duration_s, latency_ms)

    def active_faults(self) -> list[dict]:
        with self.lock:
            self.advance()
            return [
                {"kind": f.kind, "remaining_s": round(f.end - self.t, 3), "latency_ms": f.latency_ms}
                for f in self.faults.active_at(self.t)
            ]

    def true_state(self) -> dict:
        with self.lock:
            self.advance()
            return true_state(self)

    def teleport(self, x: float, y: float, yaw: float) -> None:
        with self.lock:
            self.advance()
            s = self.state
            s.x, s.y, s.yaw, s.v, s.w = x, y, yaw, 0.0, 0.0
            s.in_contact = False
