"""One perception cycle per new frame: traversability → wall cue → BEV → collision guard → local map →
route → plan → the path to follow.

A guard that trips stops a forward drive at once, before planning. With real time the cycle runs as a
task beside the loop (:meth:`PerceptionCycle.beside`), which keeps deciding on the newest plan; with a
stepped clock it runs in the loop, so simulated time never depends on this machine's speed.
"""

from __future__ import annotations

import asyncio
import time
from collections import deque
from typing import TYPE_CHECKING

import cv2
import numpy as np

from genie.navigation.control.commands import STOP, robot_to_odom
from genie.navigation.guard import CollisionGuard, beyond_view_cells
from genie.navigation.localization import Pose
from genie.navigation.mapping.local_map import LocalMap
from genie.navigation.path_choice import path_to_follow
from genie.navigation.types import CycleInfo
from genie.perception.base import TraversabilityModel
from genie.perception.wall_cue import WallCue
from genie.planning import Planner
from genie.rover.base import Frame

if TYPE_CHECKING:
    from genie.navigation.navigator import Navigator


class PerceptionCycle:
    def __init__(self, nav: Navigator, model: TraversabilityModel, planner: Planner) -> None:
        cfg, profile = nav.cfg, nav.profile
        self.nav, self.model, self.planner = nav, model, planner
        self.projector = cfg.bev_projector(profile)
        self.wall_cue = WallCue(self.projector.camera, profile.mount, cfg.wall_cue) if cfg.wall_cue else None
        self.guard = CollisionGuard(cfg.bev_grid, profile, cfg.guard)
        self.far_cells = beyond_view_cells(cfg.bev_grid, profile, cfg.far_view_heights)
        self.reset()

    def reset(self) -> None:
        self.guard.active = False
        self.history: deque = deque(maxlen=self.nav.cfg.pose_history)  #: (rover_t, odom, pose)
        self.cycle_ms: list[float] = []
        self.task: asyncio.Task | None = None
        self.newest: Frame | None = None
        self._hook_failed = False

    def remember_pose(self, rover_t: float, odom: np.ndarray, pose: Pose) -> None:
        self.history.append((rover_t, odom, pose))

    def _pose_at(self, rover_t: float) -> tuple[np.ndarray, Pose] | None:
        if not self.history:
            return None
        best = min(self.history, key=lambda h: abs(h[0] - rover_t))
        return best[1], best[2]

    def beside(self, frame: Frame | None) -> None:
        """Concurrent mode: the newest frame waits for the running cycle; a finished cycle's error is raised
        here, in the loop, so it ends the run as any error does."""
        if frame is not None:
            self.newest = frame
        task = self.task
        if task is not None and task.done():
            self.task = None
            task.result()
        if self.task is None and self.newest is not None:
            frame, self.newest = self.newest, None
            self.task = asyncio.create_task(self.run(frame))

    async def _traversability(self, frame: Frame) -> np.ndarray:
        apredict = getattr(self.model, "apredict", None)  # a model served elsewhere answers asynchronously
        if apredict is not None:
            return await apredict(frame)
        return await asyncio.to_thread(self.model.predict, frame.image)

    def _bev(self, frame: Frame, trav: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(traversability as the planner saw it, the BEV with unobservable cells NaN)."""
        w, h = self.nav.cfg.bev_image_size
        small = cv2.resize(trav, (w, h), interpolation=cv2.INTER_AREA)
        if self.wall_cue is not None:
            wall = self.wall_cue.walls(frame.image, small)  # it resizes the frame to the BEV image size
            if wall.any():
                small[wall] = 0.0
                full = cv2.resize(wall.astype(np.uint8), trav.shape[::-1], interpolation=cv2.INTER_NEAREST) > 0
                trav = np.where(full, 0.0, trav).astype(np.float32)  # the overlay shows what the planner saw
        bev = np.clip(self.projector.project(small).values, 0.0, 1.0)
        if self.far_cells is not None:
            bev[self.far_cells] = np.nan
        return trav, bev

    async def _check_guard(self, bev: np.ndarray) -> bool:
        nav = self.nav
        blocked = self.guard.blocked(bev)
        if blocked and not self.guard.active:
            nav.result.guard_stops += 1
            nav.stuck.on_guard(nav.now())
            nav.event("collision_guard")
            if nav.cmd.linear > 0:
                await nav.send(STOP)  # at once, before planning
        self.guard.active = blocked
        return blocked

    async def run(self, frame: Frame) -> None:
        nav = self.nav
        cfg = nav.cfg
        t_start = time.perf_counter()
        nav.recent_frames.append(frame.image)
        trav = np.asarray(await self._traversability(frame), np.float32)
        t_perceived = time.perf_counter()
        trav, bev = self._bev(frame, trav)
        t_bev = time.perf_counter()
        guard = await self._check_guard(bev)
        t_guard = time.perf_counter()
        at = self._pose_at(frame.timestamp)
        plan = goal_xy = None
        if at is not None:
            odom, pose = at
            assert nav.map is not None
            nav.map.fuse(bev, cfg.bev_grid, pose, ranged=cfg.lamp == 1)
            nav.goal.update_route(nav.map)
            goal_world = nav.goal.goal_world()
            if goal_world is not None:
                goal_xy = pose.to_robot(*goal_world)
                plan = await self._plan(nav.map, bev, pose, odom, goal_xy, frame)
        t_end = time.perf_counter()
        self.cycle_ms.append((t_end - t_start) * 1e3)
        timings = {
            "perception": (t_perceived - t_start) * 1e3,
            "bev": (t_bev - t_perceived) * 1e3,
            "guard": (t_guard - t_bev) * 1e3,
            "plan": (t_end - t_guard) * 1e3,
            "cycle": self.cycle_ms[-1],
        }
        self._report(frame, trav, bev, plan, goal_xy, guard, timings)

    async def _plan(self, local_map: LocalMap, bev: np.ndarray, pose: Pose, odom: np.ndarray, goal_xy, frame: Frame):
        nav, cfg = self.nav, self.nav.cfg
        bev_plan = local_map.apply_memory(bev, cfg.bev_grid, pose)
        plan = await asyncio.to_thread(self.planner.plan, bev_plan, goal_xy, cfg.bev_grid.resolution_m)
        nav.result.plans += 1
        follow, creeping = path_to_follow(plan, cfg.bev_grid.forward_extent_m, cfg.paths)
        if creeping:
            nav.result.fallback_plans += 1
        nav.stuck.on_plan(follow is not None)
        if not plan.ok:
            nav.result.no_path_plans += 1
        nav.plan, nav.plan_frame_t = plan, frame.timestamp
        nav.path_odom = robot_to_odom(follow, odom) if follow is not None else None
        if nav.path_odom is not None and nav.recovery is None:
            nav.sng.new_plan(nav.path_odom, frame.timestamp)
        return plan

    def _report(self, frame: Frame, trav, bev, plan, goal_xy, guard: bool, timings: dict[str, float]) -> None:
        nav = self.nav
        if nav.on_cycle is None:
            return
        route = nav.goal.route
        info = CycleInfo(
            nav.now() - nav.t0, frame, trav, bev, plan, nav.loc.pose, goal_xy, guard, nav.goal.index,
            route_xy=route.path_xy if route is not None else None, to_go_m=nav.goal.distance_to_go(),
            frame_index=nav.result.frames, timings_ms=timings, telemetry=nav.last_telemetry, enu_frame=nav.loc.frame,
        )  # fmt: skip
        try:
            nav.on_cycle(info)
        except Exception as exc:  # a viewer's bug must not end the run
            if not self._hook_failed:
                nav.event("cycle_hook_failed", error=f"{type(exc).__name__}: {exc}")
            self._hook_failed = True
