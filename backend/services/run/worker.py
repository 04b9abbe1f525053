"""The run worker: one process per active run that owns the navigator, its rover link and its recording.

Why a process: the control loop must keep its rate and the stop path must act whatever the API is doing
(uploads, many polling browsers, a slow socket, a stuck database). In the server's interpreter every one
of those competes for the same lock and event loop; here nothing but the run does. The server talks to the
worker through :mod:`backend.services.run.channel` only.

Safety: every way out ends in a stop command to the rover — the navigator's own on cancel, error or end,
one more on a fresh connection after it, on SIGTERM / SIGINT / SIGHUP, and when the server goes away (its
end of the pipe closes: crash, kill -9) the run is cancelled the same way.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
import sys
import threading
import time
from dataclasses import replace
from multiprocessing.connection import Connection
from typing import Any

from backend.services.run import channel as ch
from backend.services.run.frame_store import FrameStore, store_for_run
from backend.services.run.media import MediaThread
from backend.services.run.reports import ReportSender, plain
from backend.services.run.spec import FINAL_STATUS, WorkerSpec
from backend.services.run.telemetry import MissionFrame
from genie.evaluation.cores import leave_a_core
from genie.evaluation.options import mission_targets
from genie.navigation import CycleInfo, Navigator, RunResult, Target
from genie.navigation.control import Command
from genie.perception.factory import build_model
from genie.rover import EarthRoverClient
from genie.rover.stop import stop_url

log = logging.getLogger("genie.run_worker")


class RunWorker:
    def __init__(self, spec: WorkerSpec, cmds: Connection, reports: Connection) -> None:
        self.spec, self.cmds = spec, cmds
        self.out = ReportSender(reports)
        self.loop: asyncio.AbstractEventLoop | None = None
        self.nav: Navigator | None = None
        self.hold: ch.Hold | None = None
        self.cancelled = False
        self.teleop: tuple[float, float, float] | None = None  #: (linear, angular, monotonic arrival)
        self.iv_active, self.iv_seq = False, 0
        self.live = False
        self.flipped = False
        self.elapsed_before = 0.0
        self.segment_t0: float | None = None
        self.segment_offset = 0.0
        self._sent_points = 0  #: trajectory points of the current segment already reported
        self._last_traj = self._last_tel = self._last_live = 0.0
        self._resume = asyncio.Event()
        self._tasks: set[asyncio.Future] = set()
        self.recorder: Any = None
        self.rover: Any = None  #: the current segment's rover client
        self.frame = MissionFrame(spec.frame_origin, 0.0)
        self.media = MediaThread(self.out, self.frame)
        self.frames: FrameStore | None = None  #: the camera frames kept for labelling (own thread)

    # -- time -----------------------------------------------------------------------------------------------

    @property
    def elapsed_s(self) -> float:
        if self.segment_t0 is None:
            return self.elapsed_before
        return self.elapsed_before + (time.monotonic() - self.segment_t0)

    def _clock(self) -> None:
        self.out.send(ch.Clock(round(self.elapsed_s, 3), self.segment_t0 is not None))

    def event(self, kind: str, data: dict, t: float | None = None) -> None:
        self.out.send(ch.Event(kind, data, round(self.elapsed_s if t is None else t, 2)))

    # -- directives (the pipe reader thread hands them to the loop) -----------------------------------------

    def _read_directives(self) -> None:
        loop = self.loop
        assert loop is not None
        while True:
            try:
                msg = self.cmds.recv()
            except (EOFError, OSError):
                with contextlib.suppress(RuntimeError):
                    loop.call_soon_threadsafe(self._server_gone)
                return
            if isinstance(msg, ch.Hold) and msg.reason == "e-stop":
                # straight from this thread on a fresh connection: the loop may be busy with a frame
                threading.Thread(target=stop_url, args=(self.spec.rover_url,), daemon=True).start()
            if isinstance(msg, ch.Teleop):  # stamped on arrival: the dead man measures from here
                self.teleop = (max(-1.0, min(1.0, msg.linear)), max(-1.0, min(1.0, msg.angular)), time.monotonic())
                continue
            with contextlib.suppress(RuntimeError):  # the loop has closed: the run is over
                loop.call_soon_threadsafe(self._apply, msg)

    def _apply(self, msg: Any) -> None:
        nav = self.nav
        if isinstance(msg, ch.Hold):
            self.hold = msg
            if not msg.teleop:
                self.teleop = None
            if nav is not None:
                nav.hold(msg.reason, self._teleop_command if msg.teleop else None)
                if msg.reason == "e-stop":  # now, not at the loop's next tick
                    self._spawn(nav.stop_now())
        elif isinstance(msg, ch.Release):
            self.hold = None
            if nav is not None:
                nav.release()
        elif isinstance(msg, ch.Cancel):
            self.cancel()
        elif isinstance(msg, ch.InterventionState):
            self.iv_active, self.iv_seq = msg.active, msg.seq
            if not msg.active:
                self.teleop = None
            if msg.mirror:
                self._mirror("intervention_start" if msg.active else "intervention_end")
        elif isinstance(msg, ch.ResumeLink):
            self._resume.set()
        elif isinstance(msg, ch.Live):
            self.live = msg.on

    def cancel(self) -> None:
        self.cancelled = True
        self._resume.set()
        if self.nav is not None:
            self.nav.cancel()

    def _server_gone(self) -> None:
        if not self.cancelled:
            log.warning("run %s: the server went away; stopping the rover", self.spec.run_id)
        self.cancel()

    def _teleop_command(self) -> Command | None:
        tp, hold = self.teleop, self.hold
        if (
            hold is None
            or not hold.teleop
            or tp is None
            or time.monotonic() - tp[2] > self.spec.supervision.teleop_deadman_s
        ):
            return None  # dead man: a stop
        return Command(tp[0], tp[1], "teleop")

    def _mirror(self, what: str) -> None:
        """Tell the rover's SDK about an intervention (``/interventions/*``); a failure is an event, not an error."""
        nav = self.nav
        if nav is None:
            return

        async def go() -> None:
            try:
                await asyncio.wait_for(getattr(self.rover, what)(), timeout=5.0)
                self.event(f"rover_{what}", {})
            except Exception as exc:
                self.event("intervention_mirror_failed", {"call": what, "error": f"{type(exc).__name__}: {exc}"})

        self._spawn(go())

    def _spawn(self, coro: Any) -> None:
        task = asyncio.ensure_future(coro)
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    # -- the run --------------------------------------------------------------------------------------------

    async def main(self) -> None:
        self.loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
            self.loop.add_signal_handler(sig, self.cancel)
        threading.Thread(target=self._read_directives, daemon=True, name="genie-directives").start()
        self.media.start()
        final = ("failed", "the run worker ended unexpectedly")
        try:
            final = await self._drive()
        finally:
            # a second stop after the navigator's own: a drive command still in flight (a jittery link can
            # deliver it after the stop) or a lost stop must not leave the rover driving once the run has ended
            await asyncio.sleep(0.3)
            await asyncio.to_thread(stop_url, self.spec.rover_url)
            self.media.close()
            if self.frames is not None:
                self.frames.close()
            if self.recorder is not None:
                with contextlib.suppress(Exception):
                    self.recorder.close()
            rec = self.spec.recording_path if self.recorder is not None else None
            self.out.send(ch.Finished(final[0], final[1], self.flipped, round(self.elapsed_s, 2), rec))
            self.out.close()

    async def _drive(self) -> tuple[str, str]:
        spec, mission, opts = self.spec, self.spec.mission, self.spec.options
        try:
            model = await asyncio.to_thread(
                build_model, opts.perception, opts.samtp_checkpoint, None, spec.profile.camera, spec.profile.mount
            )
        except Exception as exc:
            self.event("start_failed", {"error": f"{type(exc).__name__}: {exc}"})
            return "failed", f"could not start: {exc}"
        leave_a_core(model)  # this process is the run's alone: the limit holds until it ends
        rules_limit = mission.time_limit_s
        cfg = opts.navigator_config(mission, rules_limit, spec.lamp)
        targets = mission_targets(mission)
        projector = cfg.bev_projector(spec.profile)
        self.frame.gps_sigma_m = cfg.localization.gps_sigma_m
        self.recorder = self.media.recorder = self._make_recorder(projector, cfg.localization.gps_sigma_m, targets)
        self.media.projector = projector
        self.frames = store_for_run(spec, self.event)
        self.event("run_start", {"rover": spec.rover_id, "url": spec.rover_url, "scenario": spec.scenario})
        reached = 0
        final: tuple[str, str] | None = None
        while final is None:
            self.rover = rover = EarthRoverClient(spec.rover_url, timeout_s=5.0)
            limit = None if rules_limit is None else max(1.0, rules_limit - self.elapsed_before)
            nav = Navigator(
                rover,
                model,
                spec.profile,
                replace(cfg, time_limit_s=limit),
                targets=targets,
                start_index=reached,
                on_event=self._on_nav_event,
                on_cycle=self._on_cycle,
                on_intervention=self._await_operator,
                on_command=self._on_command,
            )
            self.nav = nav
            if self.hold is not None:
                nav.hold(self.hold.reason, self._teleop_command if self.hold.teleop else None)
            if self.cancelled:
                nav.cancel()
            self.segment_t0 = time.monotonic()
            self.segment_offset = self.elapsed_before
            self._sent_points = 0
            self.out.send(ch.Started())
            self._clock()
            try:
                result = await nav.run()
            finally:
                self.elapsed_before += time.monotonic() - self.segment_t0
                self.segment_t0 = None
                await rover.aclose()
                self._report_trajectory(nav)
                self._clock()
            reached = nav.status().target_index
            self.flipped = self.flipped or result.flipped
            if result.status in ("lost_link", "stale_frames") and not self.cancelled:
                await self._link_lost(result)
                if self.cancelled:
                    final = ("stopped", "stopped by the operator while the link was down")
                continue
            status = FINAL_STATUS.get(result.status, "failed")
            final = ("stopped" if status == "paused" else status, result.message)
        with contextlib.suppress(Exception):
            if hasattr(model, "aclose"):
                await model.aclose()
        return final

    def _make_recorder(self, projector: Any, gps_sigma_m: float, targets: list[Target]) -> Any:
        """The run's recording in the mission's frame, streamed to the live viewer too when it runs."""
        from genie.viz.recording import make_recorder

        spec = self.spec
        if spec.recording_path is None:
            return None
        rec = make_recorder(
            spec.recording_path, projector, self.frame.frame, spec.options.recording_config(),
            gps_sigma_m=gps_sigma_m, live_url=spec.rerun_grpc_url,
        )  # fmt: skip
        rec.set_checkpoints(targets)
        return rec

    def _on_command(self, t: float, cmd: Command) -> None:
        if self.recorder is not None:
            self.recorder.command(self.elapsed_before + t, cmd)

    async def _link_lost(self, result: RunResult) -> None:
        """Keep sending stops until the rover takes one, then wait for the operator to resume."""
        self.out.send(ch.LinkLost(result.message))
        self.event("link_lost", {"message": result.message})
        self.segment_t0 = time.monotonic()  # the run's clock (ERC time) keeps going while the link is down
        self._clock()
        try:
            while not self.cancelled:
                if await asyncio.to_thread(stop_url, self.spec.rover_url):
                    break
                await asyncio.sleep(self.spec.supervision.stop_retry_s)
            if self.cancelled:
                return
            self._resume.clear()
            self.event("link_restored", {"stop_sent": True})
            self.out.send(ch.LinkBack())
            await self._resume.wait()
            if not self.cancelled:
                self.event("resumed", {"after": "link_lost"})
        finally:
            self.elapsed_before += time.monotonic() - self.segment_t0
            self.segment_t0 = None
            self._clock()

    async def _await_operator(self, info: dict) -> bool:
        """The navigator asks for help (recovery exhausted): hold and drive teleop until an intervention ends."""
        nav = self.nav
        assert nav is not None
        self.out.send(ch.Attention(True, info))
        start = self.iv_seq if self.iv_active else None
        try:
            while not self.cancelled:
                if not self.iv_active and start is not None:
                    return True
                if self.iv_active:
                    start = self.iv_seq
                cmd = (self._teleop_command() if self.iv_active else None) or Command(0.0, 0.0, "hold: asking")
                with contextlib.suppress(Exception):
                    await self.rover.control(cmd.linear, cmd.angular, nav.cfg.lamp)
                    self._on_command(nav.status().t, cmd)
                await asyncio.sleep(nav.cfg.tick_s)
            return False
        finally:
            self.out.send(ch.Attention(False))

    # -- navigator callbacks ----------------------------------------------------------------------------------

    def _on_nav_event(self, ev: dict) -> None:
        t = self.elapsed_before + float(ev.get("t", 0.0))
        if self.recorder is not None:
            with contextlib.suppress(Exception):
                self.recorder.event({**ev, "t": t})
        data = {k: v for k, v in ev.items() if k not in ("t", "event")}
        self.event(ev.get("event", "?"), plain(data), t=t)

    def _on_cycle(self, info: CycleInfo) -> None:
        """Per perception cycle: reports and the media hand-off; nothing here waits."""
        nav = self.nav
        if nav is None:
            return
        t = self.elapsed_before + info.t
        now = time.monotonic()
        st = nav.status()
        if now - self._last_traj >= 1.0:
            self._last_traj = now
            self._report_trajectory(nav)
            self._clock()
        if now - self._last_tel >= 0.2:
            self._last_tel = now
            self.out.send(ch.HubMessage(self.frame.telemetry(t, info, st, self.out.dropped)))
        frames = self.live and now - self._last_live >= 1.0 / self.spec.supervision.live_fps
        if frames:
            self._last_live = now
        self.media.offer(t, info, st, frames)
        if self.frames is not None:
            self.frames.offer(t, info.frame.image)

    def _report_trajectory(self, nav: Navigator) -> None:
        """The segment's trajectory points not reported yet, in run time and the mission's ENU frame."""
        points = nav.trajectory_since(self._sent_points)
        src = nav.status().frame
        if not points or src is None:
            return
        self._sent_points += len(points)
        self.out.send(ch.Trajectory(self.frame.trajectory(points, src, self.segment_offset)))


def raise_priority(boost: int, what: str) -> None:
    """The control loop before the API and its clients: a lower nice value where the OS allows it (root or
    CAP_SYS_NICE); elsewhere it keeps the default and says so once."""
    if boost <= 0:
        return
    try:
        os.nice(-boost)
    except OSError as exc:
        log.info("%s keeps its scheduling priority (%s); give it CAP_SYS_NICE to run ahead of API load", what, exc)


def worker_main(spec: WorkerSpec, cmds: Connection, reports: Connection) -> None:
    """Process entry point (spawned by the server's run supervisor)."""
    logging.basicConfig(level=logging.INFO, format=f"%(asctime)s %(levelname)s run-worker[{spec.run_id}]: %(message)s")
    logging.getLogger("httpx").setLevel(logging.WARNING)
    os.umask(0o077)  # recordings are the operator's, not every local user's
    sys.setswitchinterval(0.001)  # the directive thread (e-stop) gets its turn within a millisecond
    raise_priority(spec.supervision.priority_boost, f"run worker {spec.run_id}")
    try:
        asyncio.run(RunWorker(spec, cmds, reports).main())
    except BaseException as exc:  # the worker itself failed: the rover must still stop
        log.exception("run %s worker failed", spec.run_id)
        stop_url(spec.rover_url)
        with contextlib.suppress(Exception):
            reports.send(ch.Finished("failed", f"run worker error: {type(exc).__name__}: {exc}", False, 0.0, None))
