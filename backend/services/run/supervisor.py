"""One run as the API sees it: the operator's state, the worker process that drives the rover, and what
the worker reports, written to the database and fanned out to live viewers.

The supervisor's in-memory state is the truth about whether a run is active: a database that fails for a
while delays writes, never the run. If the worker dies, the supervisor stops the rover on a fresh
connection and ends the run ``failed``.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from backend.live_messages import AttentionMsg, ScoreMsg
from backend.models import utcnow
from backend.services.rovers import Prepared, RoverSlot
from backend.services.run import channel as ch
from backend.services.run.records import RunRecord
from backend.services.run.spec import Supervision, WorkerSpec
from backend.services.run.state import OperatorState, Step
from backend.services.run.worker import worker_main
from backend.services.scoring import run_score
from genie.evaluation.options import RunOptions
from missions import Mission

if TYPE_CHECKING:
    from backend.services.run.manager import RunManager

log = logging.getLogger(__name__)

#: while a run is active its elapsed time and trajectory are saved this often (a crash loses at most this)
PERSIST_EVERY_S = 10.0


class RunSupervisor:
    def __init__(
        self,
        manager: RunManager,
        run_id: int,
        mission: Mission,
        frame_origin: tuple[float, float],
        rover: RoverSlot,
        opts: RunOptions,
        supervision: Supervision,
    ) -> None:
        self.m, self.run_id, self.mission, self.rover = manager, run_id, mission, rover
        self.opts, self.supervision = opts, supervision
        self.frame_origin = frame_origin
        self.state = OperatorState(run_id)
        self.record = RunRecord(run_id, manager.writer, manager.hub)
        self.started_at = None
        self.reached_times: list[float] = []
        self.flipped = False
        self.trajectory: list[list[float]] = []
        self.recording_path: Path | None = None
        self.robot_request_pending = False  #: the navigator is waiting for an operator intervention
        self.robot_request_info: dict = {}  #: where it asked from (AttentionMsg's fields)
        #: the newest telemetry's frame age and when it arrived (monotonic): the stale-camera alert's inputs
        self.last_frame_age: tuple[float, float] | None = None
        self.final_override: tuple[str, str] | None = None  #: (status, reason) to end with instead (shutdown)
        self.worker_pid: int | None = None
        self._clock = (0.0, time.monotonic(), False)  #: (elapsed reported, when, running)
        self._live = False
        self._last_persist = time.monotonic()
        self._lock = threading.Lock()  #: directives go out one at a time, in order
        self._cmds: Any = None
        self.thread = threading.Thread(target=self._thread_main, daemon=True, name=f"genie-run-{run_id}")
        self.done = threading.Event()

    # -- what the API reads ---------------------------------------------------------------------------------

    @property
    def status(self) -> str:
        return self.state.status

    @property
    def reason(self) -> str:
        return self.state.reason

    @property
    def pause_reason(self) -> str | None:
        return self.state.pause_reason

    @property
    def intervention_id(self) -> int | None:
        return self.state.intervention_id

    @property
    def interventions(self) -> int:
        return self.state.interventions

    @property
    def elapsed_s(self) -> float:
        elapsed, at, running = self._clock
        return elapsed + (time.monotonic() - at if running else 0.0)

    def score(self) -> dict:
        mission = self.mission
        return run_score(
            rules_name=mission.rules,
            points=mission.points,
            checkpoints_total=len(mission.checkpoints),
            reached_times_s=self.reached_times,
            interventions=self.state.interventions,
            flipped=self.flipped,
            elapsed_s=self.elapsed_s,
            time_limit_s=mission.time_limit_s,
        )

    # -- controls (called from the API; none of them waits on the worker) -----------------------------------

    def start(self) -> None:
        self.thread.start()

    def pause(self, reason: str = "operator") -> None:
        self._do(self.state.pause(reason))

    def resume(self) -> None:
        self._do(self.state.resume())

    def stop(self) -> None:
        self._do(self.state.stop())

    def check_intervention_possible(self) -> None:
        self.state.check_intervention_possible()

    def start_intervention(self, intervention_id: int) -> None:
        self._do(self.state.start_intervention(intervention_id))

    def end_intervention(self) -> None:
        self._do(self.state.end_intervention())

    def set_teleop(self, linear: float, angular: float) -> None:
        self._do(self.state.teleop(linear, angular))

    def event(self, kind: str, data: dict, t: float | None = None) -> None:
        self.record.event(kind, data, round(self.elapsed_s if t is None else t, 2))

    # -- applying a step: directives out, status and score recorded ------------------------------------------

    def _do(self, step: Step) -> None:
        for msg in step.directives:
            self._send(msg)
        if step.status is not None:
            self._set_status(*step.status)
        if step.score_changed:
            self._publish_score()

    def _send(self, msg: Any) -> None:
        """A directive to the worker; before it exists (or after it died) there is nobody to tell."""
        with self._lock:
            conn = self._cmds
            if conn is None:
                return
            try:
                conn.send(msg)
            except (OSError, ValueError):
                self._cmds = None

    def _set_status(self, status: str, reason: str) -> None:
        if status == "running" and self.state.status != "running":
            # the camera's age counts from here: a camera that never sends after a start or a resume still
            # raises the stale-camera alert, and one frame late after a long pause does not
            self.last_frame_age = (0.0, time.monotonic())
        self.state.status, self.state.reason = status, reason
        if status == "running" and self.started_at is None:
            self.started_at = utcnow()
        self.record.status(status, reason, self.started_at)
        self.event("status", {"status": status, "reason": reason})
        self.record.state(status, reason, self.state.intervention_id is not None)

    def _publish_score(self) -> None:
        self.record.score(self.score(), len(self.reached_times), round(self.elapsed_s, 2))

    # -- the supervisor thread: prepare the rover, start the worker, apply its reports ------------------------

    def _thread_main(self) -> None:
        try:
            self._supervise()
        except BaseException:  # the supervisor itself failed: make sure the rover stops
            log.exception("run %s supervisor failed", self.run_id)
            self.rover.stop_now()
            self._finish("failed", "supervisor error (see the server log)", None)
        finally:
            self.m._finished(self)  # free the rover before anyone waiting on done is told the run ended
            self.done.set()

    def _supervise(self) -> None:
        try:
            prep = self.rover.prepare(self.mission, self.opts.clock)
        except Exception as exc:
            self.event("start_failed", {"error": f"{type(exc).__name__}: {exc}"})
            self._finish("failed", f"could not start: {exc}", None)
            return
        self.recording_path = self.m.data_dir / "runs" / str(self.run_id) / "run.rrd"
        ctx = mp.get_context("spawn")  # a fresh interpreter: no threads or locks inherited from the server
        cmd_r, cmd_w = ctx.Pipe(duplex=False)
        rep_r, rep_w = ctx.Pipe(duplex=False)
        proc = ctx.Process(
            target=worker_main, args=(self._spec(prep), cmd_r, rep_w), daemon=True,
            name=f"genie-run-worker-{self.run_id}",
        )  # fmt: skip
        proc.start()
        cmd_r.close()
        rep_w.close()
        self.worker_pid = proc.pid
        with self._lock:
            self._cmds = cmd_w
        for msg in self.state.catch_up():
            self._send(msg)
        finished: ch.Finished | None = None
        try:
            while finished is None:
                try:
                    msg = rep_r.recv()
                except (EOFError, OSError):
                    break
                finished = self._apply(msg)
        finally:
            with self._lock:
                self._cmds = None
            with contextlib.suppress(Exception):
                cmd_w.close()
            proc.join(timeout=10)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5)
        self._ended(finished, proc.exitcode)

    def _ended(self, finished: ch.Finished | None, exit_code: int | None) -> None:
        if finished is None:  # the worker died without its last report: stop the rover from here
            delivered = self.rover.stop_now()
            self.event("worker_died", {"exit_code": exit_code, "stop_delivered": delivered})
            self._finish("failed", f"the run worker died (exit code {exit_code})", self._recording_if_any())
            return
        self.flipped = self.flipped or finished.flipped
        self._clock = (finished.elapsed_s, time.monotonic(), False)
        status, reason = finished.status, finished.reason
        if self.state.stop_requested and status == "failed" and reason.startswith("could not start"):
            status = "stopped"
        self._finish(status, reason, finished.recording)

    def _recording_if_any(self) -> str | None:
        p = self.recording_path
        return str(p) if p is not None and p.is_file() else None

    def _spec(self, prep: Prepared) -> WorkerSpec:
        viewer = self.m.rerun
        return WorkerSpec(
            run_id=self.run_id,
            mission=self.mission,
            frame_origin=self.frame_origin,
            rover_url=prep.url,
            profile=prep.profile,
            scenario=prep.scenario,
            lamp=prep.lamp,
            options=self.opts,
            supervision=self.supervision,
            recording_path=str(self.recording_path),
            rerun_grpc_url=viewer.grpc_url if viewer is not None and getattr(viewer, "running", False) else None,
            rover_id=self.rover.id,
            frames_dir=str(self.recording_path.parent / "frames") if self.recording_path is not None else None,
        )

    def _apply(self, msg: Any) -> ch.Finished | None:
        """One report from the worker (supervisor thread)."""
        hub = self.m.hub
        if isinstance(msg, ch.Finished):
            return msg
        if isinstance(msg, ch.HubMessage):
            hub.publish(self.run_id, msg.msg)
            if msg.msg.get("type") == "telemetry":
                self.last_frame_age = (float(msg.msg.get("frame_age_s") or 0.0), time.monotonic())
            live = hub.watchers(self.run_id) > 0
            if live != self._live:
                self._live = live
                self._send(ch.Live(live))
        elif isinstance(msg, ch.Frame):
            hub.publish_frame(self.run_id, msg.kind, msg.data)
        elif isinstance(msg, ch.Event):
            self.event(msg.kind, msg.data, t=msg.t)
            if msg.kind == "checkpoint_reached":
                self._checkpoint(msg)
        elif isinstance(msg, ch.Clock):
            self._clock = (msg.elapsed_s, time.monotonic(), msg.running)
            now = time.monotonic()
            if now - self._last_persist >= PERSIST_EVERY_S:
                self._last_persist = now
                self.record.progress(round(self.elapsed_s, 2), self.trajectory)
        elif isinstance(msg, ch.Trajectory):
            self.trajectory.extend(msg.points)
        elif isinstance(msg, ch.Started):
            self._do(self.state.worker_started())
        elif isinstance(msg, ch.Attention):
            self.robot_request_pending = msg.pending
            self.robot_request_info = dict(msg.info) if msg.pending else {}
            if msg.pending:
                hub.publish(self.run_id, AttentionMsg(message="the robot asks for an intervention", **msg.info).dump())
        elif isinstance(msg, ch.LinkLost):
            self._do(self.state.link_lost())
        elif isinstance(msg, ch.LinkBack):
            self.state.link_back = True
            self.record.state("paused", "link_lost", self.state.intervention_id is not None, link_back=True)
        return None

    def _checkpoint(self, msg: ch.Event) -> None:
        self.reached_times.append(round(msg.t, 2))
        seq = int(msg.data.get("sequence", len(self.reached_times)))
        self.record.checkpoint(seq, round(msg.t, 2))
        self._publish_score()

    def _finish(self, status: str, reason: str, recording: str | None) -> None:
        if self.final_override is not None:
            status, reason = self.final_override
        self.state.status, self.state.reason = status, reason
        score = self.score()
        self.record.finish(
            status, reason, score, len(self.reached_times), round(self.elapsed_s, 2), self.flipped,
            self.trajectory, recording,
        )  # fmt: skip
        self.event("run_finished", {"status": status, "reason": reason, "score": score["score"]})
        self.m.writer.flush()
        self.record.state(status, reason, False)
        self.m.hub.publish(self.run_id, ScoreMsg(**score).dump())
