"""Beside the control loop: each cycle's Rerun logging and the JPEG camera / BEV frames for live viewers.

The loop hands a cycle over without waiting (a full queue drops it); encoding and logging happen in this
thread, so a slow disk or a busy viewer costs recorded frames, never control-loop time.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
from dataclasses import replace
from typing import Any

from backend.live_messages import PlanMsg
from backend.services.overlays import FRAME_BEV, FRAME_CAMERA, bev_jpeg, camera_jpeg, plan_message
from backend.services.run import channel as ch
from backend.services.run.reports import ReportSender
from backend.services.run.telemetry import MissionFrame
from genie.geometry.bev import BevProjector
from genie.navigation import CycleInfo, NavigatorStatus

log = logging.getLogger("genie.run_worker")


class MediaThread:
    def __init__(self, out: ReportSender, frame: MissionFrame) -> None:
        self.out, self.frame = out, frame
        self.recorder: Any = None
        self.projector: BevProjector | None = None
        self.q: queue.Queue = queue.Queue(maxsize=3)
        self.thread = threading.Thread(target=self._main, daemon=True, name="genie-media")

    def start(self) -> None:
        self.thread.start()

    def offer(self, t: float, info: CycleInfo, status: NavigatorStatus, frames: bool) -> None:
        """One cycle to record (and to encode for viewers when ``frames``); dropped when the thread is behind."""
        with contextlib.suppress(queue.Full):
            self.q.put_nowait((t, info, status, frames))

    def close(self, timeout_s: float = 10.0) -> None:
        self.q.put(None)
        self.thread.join(timeout=timeout_s)

    def _main(self) -> None:
        while True:
            item = self.q.get()
            if item is None:
                return
            t, info, status, frames = item
            if self.recorder is not None:
                try:
                    self.recorder.cycle(replace(info, t=t))
                except Exception:
                    log.exception("recording failed")
            if frames and self.projector is not None:
                self._frames(t, info, status, self.projector)

    def _frames(self, t: float, info: CycleInfo, status: NavigatorStatus, projector: BevProjector) -> None:
        route = self.frame.route(info, status)
        plan = PlanMsg.model_validate(plan_message(t, info.plan, info.goal_xy_m, route_enu=route))
        self.out.send(ch.HubMessage(plan.dump()))
        try:
            cam = camera_jpeg(info.frame.image, info.traversability, projector, info.plan)
            self.out.send(ch.Frame(FRAME_CAMERA, cam))
            self.out.send(ch.Frame(FRAME_BEV, bev_jpeg(info.bev, projector, info.plan)))
        except Exception:
            log.exception("live frame encoding failed")
