"""The rover's cameras: frames captured at the link's frame rate, delivered over the link, rendered on demand.

A frame is captured as a pose and a time only; it is rendered (with the link's artefacts) the first
time someone asks for it, so dropped, late and never-requested frames cost nothing. The SDK serves the
newest frame that has *arrived*, and answers 503 when it is older than the SDK's frame timeout.
"""

from __future__ import annotations

import base64
import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from genie.geometry.camera_model import CameraModel
from genie.geometry.fisheye import FisheyeCamera
from genie.geometry.mount import CameraMount
from genie.geometry.robots import RobotProfile
from genie.sim.dynamics import RobotState
from genie.sim.effects import Effects, FrameMotion, encode_jpeg
from genie.sim.environment import Environment
from genie.sim.link import SimulatedLink
from genie.sim.mission import SdkError
from genie.sim.render import Frame, Renderer
from genie.sim.scenarios import RobotConfig, Scenario
from genie.sim.world import World

V2_FRAME_TIMEOUT_S = 2.0
REAR_SIZE = (480, 270)
CAMERA_LABEL = {"front": "Front", "rear": "Rear"}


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
class CameraState:
    name: str
    renderer: Renderer | None = None
    effects: Effects | None = None
    queue: deque = field(default_factory=deque)
    latest: FrameSnap | None = None
    captures: int = 0
    failures: int = 0
    last_error: str | None = None


def built_front_camera(profile: RobotProfile, robot: RobotConfig) -> tuple[CameraModel, CameraMount]:
    """The front camera as this robot was built: the profile's mount and lens moved by the scenario's
    offsets. The navigator keeps the profile's, so an offset is an uncalibrated robot, not a new one."""
    camera, mount = profile.camera, profile.mount
    if robot.camera_height_offset_m or robot.camera_pitch_offset_deg:
        mount = dataclasses.replace(
            mount,
            height_m=mount.height_m + robot.camera_height_offset_m,
            pitch_rad=mount.pitch_rad + math.radians(robot.camera_pitch_offset_deg),
        )
    if robot.lens_focal_scale != 1.0 and isinstance(camera, FisheyeCamera):
        s = robot.lens_focal_scale
        camera = FisheyeCamera(
            camera.width, camera.height, camera.fx * s, camera.fy * s, camera.cx, camera.cy, camera.k,
            mount=mount, notes=camera.notes,
        )  # fmt: skip
    return camera, mount


class CameraRig:
    """The front camera, and the rear one where the scenario's robot has it."""

    def __init__(
        self, scenario: Scenario, profile: RobotProfile, world: World, env: Environment, link: SimulatedLink
    ) -> None:
        self.scenario = scenario
        self.profile = profile
        self.world = world
        self.env = env
        self.link = link
        self.next_frame = 0.0
        self.frame_index = 0
        self.cameras = {"front": CameraState("front")}
        if scenario.has_rear_camera:
            self.cameras["rear"] = CameraState("rear")

    # -- in the simulation step -----------------------------------------------------------------------

    def capture(self, t: float, now: float, down: bool, s: RobotState) -> None:
        """At the frame rate, every camera captures at ``t``; the link may drop or delay each frame."""
        lk = self.scenario.link
        if t < self.next_frame:
            return
        self.next_frame += 1.0 / lk.fps
        self.frame_index += 1
        counters, rng = self.link.counters, self.link.rng
        for cam in self.cameras.values():
            cam.captures += 1
            counters.frames_captured += 1
            if down or rng.random() < lk.frame_drop:
                cam.failures += 1
                counters.frames_dropped += 1
                continue
            delay = self.link.latency(now)
            if rng.random() < lk.late_frame_prob:
                delay += lk.late_frame_ms / 1000.0 * rng.uniform(0.5, 1.5)
                counters.frames_late += 1
            cam.queue.append(
                FrameSnap(self.frame_index, t, t + delay, (s.x, s.y, s.yaw), s.v, s.w, bool(self.link.cmd.lamp))
            )

    def receive(self, t: float) -> None:
        """The frames that reach the SDK by ``t``; a late frame never replaces a newer one."""
        for cam in self.cameras.values():
            arrived = [f for f in cam.queue if f.arrival_t <= t]
            if arrived:
                cam.queue = deque(f for f in cam.queue if f.arrival_t > t)
                newest = max(arrived, key=lambda f: f.capture_t)
                if cam.latest is None or newest.capture_t > cam.latest.capture_t:
                    cam.latest = newest

    # -- on request -----------------------------------------------------------------------------------

    def camera(self, name: str) -> CameraState:
        cam = self.cameras.get(name)
        if cam is None:
            raise SdkError(404, f"{CAMERA_LABEL[name]} camera is not available")
        return cam

    def renderer(self, name: str) -> Renderer:
        cam = self.camera(name)
        if cam.renderer is None:
            p = self.profile
            if name == "front":
                camera, mount = built_front_camera(p, self.scenario.robot)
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

    def fresh_frame(self, name: str, now: float) -> FrameSnap:
        """The newest frame the SDK has at ``now``, or the SDK's 503 when there is no fresh one."""
        cam = self.camera(name)
        label = CAMERA_LABEL[name]
        if self.link.faults.active("frames_503", now):
            cam.last_error = f"{label} frame capture failed (fault injected)"
            raise SdkError(503, cam.last_error)
        snap = cam.latest
        if snap is None or now - snap.capture_t > V2_FRAME_TIMEOUT_S:
            cam.last_error = f"{label} frame capture timed out after {V2_FRAME_TIMEOUT_S:g} s"
            raise SdkError(503, cam.last_error)
        return self.render_snap(name, snap)

    def jpeg_b64(self, snap: FrameSnap) -> str:
        if snap.b64 is None:
            snap.b64 = base64.b64encode(encode_jpeg(snap.rgb, self.scenario.link.jpeg_quality)).decode("ascii")
        return snap.b64
