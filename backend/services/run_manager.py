"""One supervised navigator per run, and the manager that owns them.

Each run's navigator lives in its own thread with its own event loop, so perception and planning never
hold up the API or the live streams, and a browser closing its tab changes nothing about the run. The API
thread talks to a run only through the thread-safe methods of :class:`RunSupervisor` (pause, resume, stop,
interventions, teleop). Database writes from the control loop go through one writer thread, so a slow disk
never stalls the robot.

Safety: the navigator ends every way out of its loop with a stop; when the rover link is lost the run
pauses (``link_lost``), stops keep being sent until the rover answers one, and the operator can resume.
"""

from __future__ import annotations

import asyncio
import contextlib
import datetime as dt
import json
import logging
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy.engine import Engine
from sqlmodel import select

from backend.db import session_scope
from backend.models import ACTIVE_STATUSES, CheckpointEvent, Intervention, Run, RunEvent, utcnow
from backend.services.live import LiveHub
from backend.services.overlays import FRAME_BEV, FRAME_CAMERA, bev_jpeg, camera_jpeg, plan_message
from backend.services.rover_stop import stop_url
from backend.services.rovers import RoverSlot
from backend.services.scoring import run_score
from genie.control import Command, ControlConfig
from genie.geo import LocalFrame
from genie.navigator import CycleInfo, Navigator, NavigatorConfig, RunResult, Target
from genie.planning import PlannerConfig
from missions import Mission

log = logging.getLogger(__name__)

#: navigator result status → run status
FINAL_STATUS = {
    "completed": "completed",
    "cancelled": "stopped",
    "timeout": "timeout",
    "stuck": "stuck",
    "flipped": "flipped",
    "error": "failed",
    "lost_link": "paused",
    "stale_frames": "paused",
}


class RunStateError(Exception):
    """The request does not fit the run's current state (the API answers 409)."""


class DbWriter:
    """A single thread that applies database writes in order; ``submit`` never blocks the caller."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self.q: queue.Queue[Callable[[Any], None] | None] = queue.Queue()
        self.thread = threading.Thread(target=self._work, daemon=True, name="genie-db-writer")
        self.thread.start()

    def submit(self, fn: Callable[[Any], None]) -> None:
        self.q.put(fn)

    def flush(self, timeout_s: float = 10.0) -> None:
        done = threading.Event()
        self.q.put(lambda _s: done.set())
        done.wait(timeout_s)

    def close(self) -> None:
        self.q.put(None)
        self.thread.join(timeout=10)

    def _work(self) -> None:
        while True:
            fn = self.q.get()
            if fn is None:
                return
            try:
                with session_scope(self.engine) as s:
                    fn(s)
            except Exception:
                log.exception("database write failed")


@dataclass
class RunOptions:
    strategy: str = "fusion"
    control: str = "continuous"
    perception: str = "classical"
    samtp_checkpoint: str | None = None
    sim_clock: str = "realtime"
    live_fps: float = 5.0
    teleop_deadman_s: float = 0.5
    stop_retry_s: float = 1.0
    navigator: dict | None = None  #: NavigatorConfig field overrides (tests)


class RunSupervisor:
    """Runs one mission on one rover in a thread; restarts the navigator after a lost link on resume."""

    def __init__(
        self,
        manager: RunManager,
        run_id: int,
        mission: Mission,
        frame_origin: tuple[float, float],
        rover: RoverSlot,
        opts: RunOptions,
    ) -> None:
        self.m, self.run_id, self.mission, self.rover, self.opts = manager, run_id, mission, rover, opts
        self.frame_origin = frame_origin
        self.loop: asyncio.AbstractEventLoop | None = None
        self.nav: Navigator | None = None
        self.status = "starting"
        self.reason = ""
        self.pause_reason: str | None = None
        self.started_at: dt.datetime | None = None
        self.intervention_id: int | None = None
        self.teleop: tuple[float, float, float] | None = None  #: (linear, angular, monotonic time)
        self.reached_times: list[float] = []
        self.elapsed_before = 0.0
        self.segment_t0: float | None = None
        self.segment_offset = 0.0  #: run time at which the current navigator segment started
        self.nav_running = False  #: a navigator segment is driving (its trajectory is not absorbed yet)
        self.interventions = 0
        self.flipped = False
        self.trajectory: list[list[float]] = []
        self._resume = threading.Event()
        self._stop = threading.Event()
        self._last_live = 0.0
        self._last_persist = time.monotonic()
        self._last_tel = 0.0
        self.recorder: Any = None
        #: cycles waiting for the media thread (recording + live frames); full = drop, never wait
        self.media: queue.Queue = queue.Queue(maxsize=3)
        self.media_dropped = 0
        self.robot_request_pending = False  #: the navigator is waiting for an operator intervention
        self.final_override: tuple[str, str] | None = None  #: (status, reason) to end with instead (shutdown)
        self.media_thread = threading.Thread(target=self._media_main, daemon=True, name=f"genie-media-{run_id}")
        self.thread = threading.Thread(target=self._thread_main, daemon=True, name=f"genie-run-{run_id}")
        self.done = threading.Event()

    # -- thread-safe controls (called from the API) -----------------------------------------------------

    def start(self) -> None:
        self.media_thread.start()
        self.thread.start()

    @property
    def elapsed_s(self) -> float:
        if self.segment_t0 is None:
            return self.elapsed_before
        return self.elapsed_before + (time.monotonic() - self.segment_t0)

    def _call(self, fn: Callable[[], None]) -> None:
        loop = self.loop
        if loop is not None and not loop.is_closed():
            loop.call_soon_threadsafe(fn)

    def pause(self, reason: str = "operator") -> None:
        if self.status not in ("running", "paused", "starting"):
            raise RunStateError(f"run {self.run_id} is {self.status}: cannot pause")
        if self.pause_reason == "link_lost":
            return
        self.pause_reason = reason
        nav = self.nav
        if reason == "e-stop":  # overrides everything, teleop of an active intervention included
            self.teleop = None
            if nav is not None:
                self._call(lambda: nav.hold("e-stop"))
        elif nav is not None and self.intervention_id is None:
            self._call(lambda: nav.hold(reason))
        self._set_status("paused", reason)

    def resume(self) -> None:
        if self.status != "paused":
            raise RunStateError(f"run {self.run_id} is {self.status}, not paused")
        if self.pause_reason == "e-stop" and self.intervention_id is not None:
            # clear the e-stop; the intervention goes on (teleop allowed again), the navigator still holds
            self.pause_reason = None
            nav = self.nav
            if nav is not None:
                self._call(lambda: nav.hold("intervention", self._teleop_command))
            self._set_status("paused", "intervention")
            return
        if self.intervention_id is not None:
            raise RunStateError("an intervention is active: end it first")
        if self.pause_reason == "link_lost":
            if not self._link_back:
                raise RunStateError("the rover link is still down: the run resumes once the rover answers")
            self.pause_reason = None
            self._resume.set()
            return
        self.pause_reason = None
        nav = self.nav
        if nav is not None:
            self._call(nav.release)
        self._set_status("running", "")

    def stop(self) -> None:
        if self.status not in ACTIVE_STATUSES:
            raise RunStateError(f"run {self.run_id} already ended ({self.status})")
        self._stop.set()
        self._resume.set()
        nav = self.nav
        if nav is not None:
            self._call(nav.cancel)

    def start_intervention(self, intervention_id: int) -> None:
        if self.status not in ("running", "paused", "starting"):
            raise RunStateError(f"run {self.run_id} is {self.status}: no intervention possible")
        if self.intervention_id is not None:
            raise RunStateError("an intervention is already active")
        self.intervention_id = intervention_id
        self.interventions += 1
        self.teleop = None
        nav = self.nav
        estop = self.pause_reason == "e-stop"
        if nav is not None:
            if not estop:
                self._call(lambda: nav.hold("intervention", self._teleop_command))
            self._mirror("intervention_start")
        self._set_status("paused", "e-stop" if estop else "intervention")
        self._publish_score()

    def end_intervention(self) -> None:
        if self.intervention_id is None:
            raise RunStateError("no intervention is active")
        self.intervention_id = None
        self.teleop = None
        nav = self.nav
        if nav is not None:
            self._mirror("intervention_end")
        if self.pause_reason is None and nav is not None:
            self._call(nav.release)
            self._set_status("running", "")
        elif self.pause_reason is not None and nav is not None:
            reason = self.pause_reason
            self._call(lambda: nav.hold(reason))
            self._set_status("paused", reason)

    def set_teleop(self, linear: float, angular: float) -> None:
        if self.intervention_id is None:
            raise RunStateError("teleop needs an active intervention")
        if self.pause_reason == "e-stop":
            raise RunStateError("the e-stop is on: resume the run to teleop again")
        self.teleop = (max(-1.0, min(1.0, linear)), max(-1.0, min(1.0, angular)), time.monotonic())

    def _teleop_command(self) -> Command | None:
        tp = self.teleop
        if self.pause_reason == "e-stop" or tp is None or time.monotonic() - tp[2] > self.opts.teleop_deadman_s:
            return None  # dead man: a stop
        return Command(tp[0], tp[1], "teleop")

    def _mirror(self, what: str) -> None:
        """Mirror an intervention to the rover's /interventions/* (on the run's loop; errors logged as events)."""
        nav = self.nav
        loop = self.loop
        if nav is None or loop is None:
            return

        async def go() -> None:
            fn = getattr(nav.rover, what)
            try:
                await asyncio.wait_for(fn(), timeout=5.0)
                self.event(f"rover_{what}", {})
            except Exception as exc:
                self.event("intervention_mirror_failed", {"call": what, "error": f"{type(exc).__name__}: {exc}"})

        asyncio.run_coroutine_threadsafe(go(), loop)

    # -- state + persistence ----------------------------------------------------------------------------

    def _set_status(self, status: str, reason: str) -> None:
        self.status, self.reason = status, reason
        if status == "running" and self.started_at is None:
            self.started_at = utcnow()
        run_id = self.run_id

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is None:
                return
            run.status, run.reason = status, reason
            if self.started_at is not None and run.started_at is None:
                run.started_at = self.started_at
            s.add(run)

        self.m.writer.submit(write)
        self.event("status", {"status": status, "reason": reason})
        self.m.hub.publish(
            run_id,
            {
                "type": "run_state",
                "status": status,
                "reason": reason,
                "intervention_active": self.intervention_id is not None,
            },
        )

    def event(self, kind: str, data: dict, t: float | None = None) -> None:
        t = round(self.elapsed_s if t is None else t, 2)
        run_id = self.run_id
        clean = json.loads(json.dumps(data, default=_plain))

        def write(s: Any) -> None:
            ev = RunEvent(run_id=run_id, t=t, kind=kind, data=clean)
            s.add(ev)
            s.flush()
            self.m.hub.publish(run_id, {"type": "event", "id": ev.id, "t": t, "kind": kind, "data": clean})

        self.m.writer.submit(write)

    def score(self) -> dict:
        mission = self.mission
        return run_score(
            rules_name=mission.rules,
            points=mission.points,
            checkpoints_total=len(mission.checkpoints),
            reached_times_s=self.reached_times,
            interventions=self.interventions,
            flipped=self.flipped,
            elapsed_s=self.elapsed_s,
            time_limit_s=mission.time_limit_s,
        )

    def _publish_score(self) -> None:
        sc = self.score()
        run_id = self.run_id
        reached = len(self.reached_times)

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is not None:
                run.score, run.checkpoints_reached = sc, reached
                run.elapsed_s = round(self.elapsed_s, 2)
                s.add(run)

        self.m.writer.submit(write)
        self.m.hub.publish(run_id, {"type": "score", **sc})

    # -- the run thread ---------------------------------------------------------------------------------

    def _thread_main(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException:  # the supervisor itself failed: make sure the rover stops
            log.exception("run %s supervisor failed", self.run_id)
            self.rover.stop_now()
            self._finish("failed", "supervisor error (see the server log)")
        finally:
            self.m._finished(self)  # free the rover before anyone waiting on done is told the run ended
            self.done.set()

    async def _main(self) -> None:
        self.loop = asyncio.get_running_loop()
        from genie.evaluation.runner import RunOptions as EvalOptions
        from genie.evaluation.runner import build_model
        from genie.rover import EarthRoverClient

        mission, opts = self.mission, self.opts
        try:
            prep = await asyncio.to_thread(self.rover.prepare, mission, opts.sim_clock)
            model = await asyncio.to_thread(
                build_model, EvalOptions(perception=opts.perception, samtp_checkpoint=opts.samtp_checkpoint), None
            )
        except Exception as exc:
            self.event("start_failed", {"error": f"{type(exc).__name__}: {exc}"})
            self._finish("failed", f"could not start: {exc}")
            return
        rules_limit = mission.time_limit_s
        cfg = NavigatorConfig(
            control=ControlConfig(mode=opts.control),
            planner=PlannerConfig(strategy=opts.strategy),
            time_limit_s=rules_limit,
            checkpoint_radius_m=mission.radius_m,
            lamp=prep.lamp,
        )
        if opts.navigator:
            cfg = replace(cfg, **opts.navigator)
        targets = [
            Target(c.sequence, c.latitude, c.longitude, mission.radius_for(c), c.name) for c in mission.checkpoints
        ]
        self.recorder = self.m.make_recorder(self.run_id, cfg.bev_projector(prep.profile))
        self.event("run_start", {"rover": self.rover.id, "url": prep.url, "scenario": prep.scenario})
        final: tuple[str, str] | None = None
        while final is None:
            rover = EarthRoverClient(prep.url, timeout_s=5.0)
            limit = None if rules_limit is None else max(1.0, rules_limit - self.elapsed_before)
            nav = Navigator(
                rover,
                model,
                prep.profile,
                replace(cfg, time_limit_s=limit),
                targets=targets,
                start_index=len(self.reached_times),
                on_event=self._on_nav_event,
                on_cycle=self._on_cycle,
                on_intervention=self._await_operator,
            )
            self.nav = nav
            if self.intervention_id is not None:
                nav.hold("intervention", self._teleop_command)
            elif self.pause_reason is not None:
                nav.hold(self.pause_reason)
            if self._stop.is_set():
                nav.cancel()
            if self.status == "starting":
                self._set_status("running" if self.pause_reason is None else "paused", self.pause_reason or "")
            self.segment_t0 = time.monotonic()
            self.segment_offset = self.elapsed_before
            self.nav_running = True
            try:
                result = await nav.run()
            finally:
                self.nav_running = False
                self.elapsed_before += time.monotonic() - self.segment_t0
                self.segment_t0 = None
                await rover.aclose()
            self._absorb(result)
            if result.status in ("lost_link", "stale_frames") and not self._stop.is_set():
                await self._link_lost(prep.url, result)
                if self._stop.is_set():
                    final = ("stopped", "stopped by the operator while the link was down")
                continue
            status = FINAL_STATUS.get(result.status, "failed")
            if status == "paused":
                status = "stopped"
            final = (status, result.message)
        with contextlib.suppress(Exception):
            if hasattr(model, "aclose"):
                await model.aclose()
        # a second stop after the navigator's own: a drive command still in flight (a jittery link can deliver
        # it after the stop) or a lost stop must not leave the rover driving once the run has ended
        await asyncio.sleep(0.3)
        await asyncio.to_thread(stop_url, prep.url)
        self._finish(*final)

    def _absorb(self, result: RunResult) -> None:
        """Fold one navigator segment into the run (checkpoint times are run time, across segments)."""
        self.flipped = self.flipped or result.flipped
        self.trajectory.extend(self.segment_trajectory(self.nav, result.trajectory))

    def mission_enu(self, src: LocalFrame, east_m: Any, north_m: Any) -> tuple[Any, Any]:
        """Points in a navigator's own ENU frame → the mission's ENU frame, the one the API and the map use."""
        lat, lon, _alt = src.to_geodetic(east_m, north_m)
        return LocalFrame(*self.frame_origin).to_enu(lat, lon)

    def route_enu(self, nav: Navigator, info: CycleInfo) -> np.ndarray | None:
        """The navigator's route in the mission's ENU frame, for the map."""
        route, src = info.route_xy, nav.loc.frame
        if route is None or src is None or len(route) < 2:
            return None
        e, n = self.mission_enu(src, route[:, 0], route[:, 1])
        return np.stack([np.asarray(e, float), np.asarray(n, float)], axis=1)

    def segment_trajectory(self, nav: Navigator | None, points: list[list[float]]) -> list[list[float]]:
        """A navigator's ``[t, east, north, yaw]`` points (its own ENU frame, segment time) → run time and
        the mission's ENU frame."""
        offset = self.segment_offset
        src = nav.loc.frame if nav is not None else None
        if not points or src is None:
            return []
        arr = np.asarray(points, float)
        e, n = self.mission_enu(src, arr[:, 1], arr[:, 2])
        t = arr[:, 0] + offset
        return [
            [round(float(a), 2), round(float(b), 2), round(float(c), 2), round(float(d), 4)]
            for a, b, c, d in zip(t, e, n, arr[:, 3], strict=True)
        ]

    _link_back = False

    async def _link_lost(self, url: str, result: RunResult) -> None:
        """Pause: keep sending stops until the rover takes one, then wait for the operator to resume."""
        self._link_back = False
        self.segment_t0 = time.monotonic()  # the run's clock (ERC time) keeps going while the link is down
        try:
            await self._link_lost_wait(url, result)
        finally:
            self.elapsed_before += time.monotonic() - self.segment_t0
            self.segment_t0 = None

    async def _link_lost_wait(self, url: str, result: RunResult) -> None:
        self.pause_reason = "link_lost"
        self._resume.clear()
        self._set_status("paused", "link_lost")
        self.event("link_lost", {"message": result.message})
        while not self._stop.is_set():
            ok = await asyncio.to_thread(stop_url, url)
            if ok:
                break
            await asyncio.sleep(self.opts.stop_retry_s)
        if self._stop.is_set():
            return
        self._link_back = True
        self.event("link_restored", {"stop_sent": True})
        self.m.hub.publish(
            self.run_id,
            {
                "type": "run_state",
                "status": "paused",
                "reason": "link_lost",
                "link_back": True,
                "intervention_active": self.intervention_id is not None,
            },
        )
        while not self._resume.is_set():
            await asyncio.sleep(0.1)
        if not self._stop.is_set():
            self.pause_reason = None
            self._set_status("running", "")
            self.event("resumed", {"after": "link_lost"})

    async def _await_operator(self, info: dict) -> bool:
        """The navigator asks for help (recovery exhausted): hold and drive teleop until an intervention ends."""
        nav = self.nav
        assert nav is not None
        self.m.hub.publish(self.run_id, {"type": "attention", "message": "the robot asks for an intervention", **info})
        start_id = self.intervention_id
        self.robot_request_pending = True
        try:
            return await self._operator_loop(nav, start_id)
        finally:
            self.robot_request_pending = False

    async def _operator_loop(self, nav: Navigator, start_id: int | None) -> bool:
        while not self._stop.is_set():
            if self.intervention_id is None and start_id is not None:
                return True
            if self.intervention_id is not None:
                start_id = self.intervention_id
            cmd = self._teleop_command() if self.intervention_id is not None else None
            with contextlib.suppress(Exception):
                await nav.rover.control(cmd.linear if cmd else 0.0, cmd.angular if cmd else 0.0, nav.cfg.lamp)
            await asyncio.sleep(nav.cfg.tick_s)
        return False

    # -- navigator callbacks (run thread) ---------------------------------------------------------------

    def _on_nav_event(self, ev: dict) -> None:
        kind = ev.get("event", "?")
        data = {k: v for k, v in ev.items() if k not in ("t", "event")}
        t = self.elapsed_before + float(ev.get("t", 0.0))
        if self.recorder is not None:
            with contextlib.suppress(Exception):
                self.recorder.event({**ev, "t": t})
        self.event(kind, data, t=t)
        if kind == "checkpoint_reached":
            self.reached_times.append(round(t, 2))
            seq = int(data.get("sequence", len(self.reached_times)))
            run_id = self.run_id

            def write(s: Any) -> None:
                s.add(CheckpointEvent(run_id=run_id, sequence=seq, mission_time_s=round(t, 2)))

            self.m.writer.submit(write)
            self._publish_score()

    def _on_cycle(self, info: CycleInfo) -> None:
        """Per perception cycle (run thread): hand the recording and the live frames to the media thread.
        When it falls behind, cycles are dropped there, never waited for here."""
        t = self.elapsed_before + info.t
        nav = self.nav
        if nav is None:
            return
        now = time.monotonic()
        if now - self._last_persist >= 10.0:  # a crash then loses at most this much time and trajectory
            self._last_persist = now
            self._persist_progress(nav)
        live = self.m.hub.watchers(self.run_id) > 0
        if live and now - self._last_tel >= 0.2:
            self._last_tel = now
            self.m.hub.publish(self.run_id, self._telemetry(t, info, nav))
        frames = live and now - self._last_live >= 1.0 / self.opts.live_fps
        if frames:
            self._last_live = now
        try:
            self.media.put_nowait((t, info, nav, frames))
        except queue.Full:
            self.media_dropped += 1

    def _persist_progress(self, nav: Navigator) -> None:
        run_id, elapsed = self.run_id, round(self.elapsed_s, 2)
        points = list(nav.result.trajectory)

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is not None and run.status in ACTIVE_STATUSES:
                run.elapsed_s = elapsed
                run.trajectory = (self.trajectory + self.segment_trajectory(nav, points))[-4000:]
                s.add(run)

        self.m.writer.submit(write)

    def _media_main(self) -> None:
        """Media thread: Rerun logging and JPEG encoding of the live camera / BEV frames."""
        while True:
            item = self.media.get()
            if item is None:
                return
            t, info, nav, frames = item
            if self.recorder is not None:
                try:
                    self.recorder.cycle(replace(info, t=t))
                except Exception:
                    log.exception("recording failed")
            if not frames:
                continue
            hub = self.m.hub
            hub.publish(self.run_id, plan_message(t, info.plan, info.goal_xy_m, route_enu=self.route_enu(nav, info)))
            try:
                cam = camera_jpeg(info.frame.image, info.traversability, nav.projector, info.plan)
                hub.publish_frame(self.run_id, FRAME_CAMERA, cam)
                hub.publish_frame(self.run_id, FRAME_BEV, bev_jpeg(info.bev, nav.projector, info.plan))
            except Exception:
                log.exception("live frame encoding failed")

    def _telemetry(self, t: float, info: CycleInfo, nav: Navigator) -> dict:
        frame = LocalFrame(*self.frame_origin)
        msg: dict[str, Any] = {
            "type": "telemetry",
            "t": round(t, 2),
            "target_index": nav.index,
            "command": {
                "linear": round(nav.cmd.linear, 3),
                "angular": round(nav.cmd.angular, 3),
                "reason": nav.cmd.reason,
            },
            "frame_age_s": round(max(0.0, nav.rover_now() - info.frame.timestamp), 3),
            "cycle_ms": round(nav._cycle_ms[-1], 1) if nav._cycle_ms else None,
        }
        d = nav.target_distance()
        msg["distance_to_go_m"] = None if d is None else round(d, 2)
        p = info.pose
        loc_frame = nav.loc.frame
        if p is not None and loc_frame is not None:
            e, n = self.mission_enu(loc_frame, p.east_m, p.north_m)
            msg.update(
                east_m=round(float(e), 2),
                north_m=round(float(n), 2),
                yaw_rad=round(p.yaw_rad, 4),
                heading_deg=round((90.0 - math.degrees(p.yaw_rad)) % 360.0, 1),
                speed_mps=round(p.speed_mps, 2),
                position_sigma_m=round(p.position_sigma_m, 2),
            )
        tel = nav.last_telemetry
        if tel is not None:
            msg.update(battery=tel.battery, signal_level=tel.signal_level, orientation_deg=tel.orientation_deg)
            if tel.has_fix:
                ge, gn = frame.to_enu(tel.latitude, tel.longitude)
                msg["gps"] = {
                    "lat": tel.latitude,
                    "lon": tel.longitude,
                    "east_m": round(float(ge), 2),
                    "north_m": round(float(gn), 2),
                    "sigma_m": nav.cfg.localization.gps_sigma_m,
                    "signal": tel.gps_signal,
                }
            else:
                msg["gps"] = None
        return msg

    def _finish(self, status: str, reason: str) -> None:
        if self.final_override is not None:
            status, reason = self.final_override
        self.status, self.reason = status, reason
        score = self.score()
        run_id = self.run_id
        traj = self.trajectory[-4000:]
        rec_path = (
            str(self.recorder.path) if self.recorder is not None and getattr(self.recorder, "path", None) else None
        )
        self.media.put(None)  # the media thread finishes what is queued, then the recording is closed
        if self.media_thread.is_alive():
            self.media_thread.join(timeout=10)
        if self.recorder is not None:
            with contextlib.suppress(Exception):
                self.recorder.close()
        reached = len(self.reached_times)
        elapsed = round(self.elapsed_s, 2)
        flipped = self.flipped

        def write(s: Any) -> None:
            run = s.get(Run, run_id)
            if run is None:
                return
            run.status, run.reason, run.ended_at = status, reason, utcnow()
            run.score, run.checkpoints_reached, run.elapsed_s, run.flipped = score, reached, elapsed, flipped
            run.trajectory, run.recording_path = traj, rec_path
            s.add(run)
            close_open_interventions(s, run_id, "closed when the run ended")

        self.m.writer.submit(write)
        self.event("run_finished", {"status": status, "reason": reason, "score": score["score"]})
        self.m.writer.flush()
        self.m.hub.publish(
            run_id, {"type": "run_state", "status": status, "reason": reason, "intervention_active": False}
        )
        self.m.hub.publish(run_id, {"type": "score", **score})


def _plain(o: Any) -> Any:
    try:
        import numpy as np

        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:  # pragma: no cover
        pass
    if isinstance(o, dt.datetime):
        return o.isoformat()
    return str(o)


class RunManager:
    """Owns the rovers, the supervisors of active runs, the live hub and the database writer."""

    def __init__(self, engine: Engine, rovers: dict[str, RoverSlot], data_dir: Path, rerun: Any = None) -> None:
        self.engine = engine
        self.rovers = rovers
        self.data_dir = data_dir
        self.hub = LiveHub()
        self.writer = DbWriter(engine)
        self.active: dict[int, RunSupervisor] = {}
        self.rerun = rerun
        self._lock = threading.Lock()

    def make_recorder(self, run_id: int, projector: Any) -> Any:
        from genie.recording import make_recorder

        path = self.data_dir / "runs" / str(run_id) / "run.rrd"
        rec = make_recorder(path, projector)
        if self.rerun is not None:
            with contextlib.suppress(Exception):
                self.rerun.attach(rec, run_id)
        return rec

    def start(
        self, run_id: int, mission: Mission, origin: tuple[float, float], rover_id: str, opts: RunOptions
    ) -> RunSupervisor:
        with self._lock:
            slot = self.rovers[rover_id]
            if slot.active_run_id is not None:
                raise RunStateError(f"rover {rover_id!r} is busy with run {slot.active_run_id}")
            sup = RunSupervisor(self, run_id, mission, origin, slot, opts)
            slot.active_run_id = run_id
            self.active[run_id] = sup
        sup.start()
        return sup

    def get(self, run_id: int) -> RunSupervisor | None:
        return self.active.get(run_id)

    def _finished(self, sup: RunSupervisor) -> None:
        with self._lock:
            self.active.pop(sup.run_id, None)
            if sup.rover.active_run_id == sup.run_id:
                sup.rover.active_run_id = None

    def estop(self, rover_id: str) -> dict:
        """Stop the rover now (a fresh connection, not the run's loop), then hold its active run."""
        slot = self.rovers[rover_id]
        run_id = slot.active_run_id
        sup = self.active.get(run_id) if run_id is not None else None
        if sup is not None:  # hold the navigator first so its next tick does not undo the stop
            with contextlib.suppress(RunStateError):
                sup.pause("e-stop")
        ok = slot.stop_now()
        if sup is not None:  # a command the loop was already sending may land after ours: stop again
            time.sleep(0.15)
            ok = slot.stop_now() or ok
            sup.event("estop", {"stop_delivered": ok})
        return {"rover": rover_id, "stop_delivered": ok, "run_id": run_id}

    def shutdown(self, timeout_s: float = 15.0) -> None:
        """Server going down: stop every run (each ends with a stop command) and flush the database."""
        for sup in list(self.active.values()):
            sup.final_override = ("interrupted", "the server shut down during the run")
            with contextlib.suppress(RunStateError):
                sup.stop()
        deadline = time.monotonic() + timeout_s
        for sup in list(self.active.values()):
            sup.done.wait(max(0.1, deadline - time.monotonic()))
        self.writer.flush()
        self.writer.close()
        for slot in self.rovers.values():
            with contextlib.suppress(Exception):
                slot.close()


def close_open_interventions(s: Any, run_id: int, why: str) -> None:
    """An intervention still open when its run ends (or the server died) ends now, saying why."""
    for iv in s.exec(select(Intervention).where(Intervention.run_id == run_id, Intervention.ended_at == None)):  # noqa: E711
        iv.ended_at, iv.note = utcnow(), (iv.note + f" ({why})").strip()
        s.add(iv)


def mark_interrupted(engine: Engine, stop: Callable[[str | None], bool]) -> list[int]:
    """At start: runs that were active when the server died are ``interrupted``; their rover gets a stop."""
    ids: list[int] = []
    with session_scope(engine) as s:
        for run in s.exec(select(Run).where(Run.status.in_(ACTIVE_STATUSES))):  # type: ignore[attr-defined]
            delivered = stop(run.rover_url) if run.rover != "sim" else False
            run.status, run.reason = "interrupted", "the server stopped during the run"
            run.ended_at = run.ended_at or utcnow()
            s.add(run)
            s.add(
                RunEvent(
                    run_id=run.id,
                    t=run.elapsed_s,
                    kind="interrupted",
                    data={"stop_sent": delivered, "rover": run.rover},
                )
            )
            close_open_interventions(s, int(run.id), "closed: server restart")  # type: ignore[arg-type]
            ids.append(int(run.id))
    return ids
