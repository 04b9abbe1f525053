"""Simulator-only endpoints under ``/sim/...``: the true state, stepping, faults, scenarios and ground truth.

None of these exist on a real rover; keeping them under one prefix means no navigation code can come
to depend on one by accident. A bad body gets a 400 that says what was expected.
"""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from fastapi import FastAPI, Query, Request
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from genie.sim.effects import encode_png
from genie.sim.faults import FAULT_KINDS
from genie.sim.groundtruth import groundtruth_bev, traversability_mask
from genie.sim.mission import SdkError
from genie.sim.routes_sdk import CurrentSim
from genie.sim.scenarios import load_scenario, parse_scenario


async def _optional_json(request: Request) -> Any:
    """An empty body is ``{}``; one that is not JSON is the caller's 400, not the SDK's plain-text 500."""
    raw = await request.body()
    if not raw:
        return {}
    try:
        return json.loads(raw)
    except (ValueError, UnicodeDecodeError):
        raise SdkError(400, "Request body must be JSON") from None


def add_sim_routes(app: FastAPI, current_sim: CurrentSim) -> None:
    """/sim/state, /sim/clock, /sim/step, /sim/faults, /sim/reset, /sim/scenario, /sim/commands, /sim/teleport."""

    @app.get("/sim/state")
    async def sim_state() -> dict:
        return await run_in_threadpool(current_sim().true_state)

    @app.get("/sim/clock")
    async def sim_clock() -> dict:
        return current_sim().clock.describe()

    @app.post("/sim/step")
    async def sim_step(request: Request) -> dict:
        body = await _optional_json(request)
        seconds = body.get("seconds", 0.1) if isinstance(body, dict) else None
        if isinstance(seconds, bool) or not isinstance(seconds, int | float) or not 0 <= seconds <= 3600:
            raise SdkError(400, f"seconds must be a number in [0, 3600], got {seconds!r}")
        await run_in_threadpool(current_sim().step, float(seconds))
        return await run_in_threadpool(current_sim().true_state)

    @app.get("/sim/faults")
    async def sim_faults_get() -> dict:
        return {"active": await run_in_threadpool(current_sim().active_faults), "kinds": list(FAULT_KINDS)}

    @app.post("/sim/faults")
    async def sim_faults(request: Request) -> dict:
        body = await _optional_json(request)
        if not isinstance(body, dict) or "kind" not in body:
            raise SdkError(400, f"body must be {{'kind': one of {list(FAULT_KINDS)}, 'duration_s': N}}")
        duration = body.get("duration_s", 5.0)
        latency = body.get("latency_ms", 2000.0)
        for name, value in (("duration_s", duration), ("latency_ms", latency)):
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise SdkError(400, f"{name} must be a number, got {value!r}")
        f = await run_in_threadpool(current_sim().add_fault, str(body["kind"]), float(duration), float(latency))
        return {"message": "Fault injected", "kind": f.kind, "start_s": f.start, "end_s": f.end}

    @app.post("/sim/reset")
    async def sim_reset() -> dict:
        sim = current_sim()
        await run_in_threadpool(sim.reset)
        return {"message": "Simulation reset", "scenario": sim.scenario.name}

    @app.post("/sim/scenario")
    async def sim_scenario(request: Request) -> dict:
        body = await _optional_json(request)
        if not isinstance(body, dict) or not ("path" in body or "scenario" in body):
            raise SdkError(400, "body must be {'path': 'file.yaml'} or {'scenario': {...}}")
        sc = load_scenario(Path(body["path"])) if "path" in body else parse_scenario(body["scenario"], "request")
        sim = current_sim()
        await run_in_threadpool(sim.load, sc, None, None)
        if body.get("warm") is True:  # render once now, so the first frame a navigator asks for is quick
            await run_in_threadpool(sim.warm)
        return {"message": "Scenario loaded", "scenario": sc.name, "profile": sim.profile.name}

    @app.get("/sim/commands")
    async def sim_commands(since: float = Query(0.0)) -> dict:
        """The last commands taken (wall time, linear, angular): for benchmarks and tests of stop paths."""
        return {"commands": [c for c in list(current_sim().command_log) if c[0] > since]}

    @app.post("/sim/teleport")
    async def sim_teleport(request: Request) -> dict:
        body = await _optional_json(request)
        try:
            x, y = float(body["east_m"]), float(body["north_m"])
            yaw = math.radians(90.0 - float(body.get("heading_deg", 0.0)))
        except (KeyError, TypeError, ValueError):
            raise SdkError(400, "body must be {'east_m': x, 'north_m': y, 'heading_deg': h}") from None
        await run_in_threadpool(current_sim().teleport, x, y, yaw)
        return await run_in_threadpool(current_sim().true_state)


def add_groundtruth_routes(app: FastAPI, current_sim: CurrentSim) -> None:
    """/sim/groundtruth (the traversability mask and BEV of the newest frame) and /sim/map."""

    @app.get("/sim/groundtruth")
    async def sim_groundtruth(camera: str = "front") -> dict:
        sim = current_sim()

        def compute() -> dict:
            with sim.lock:
                sim.advance()
                if camera not in ("front", "rear"):
                    raise SdkError(400, f"Invalid camera: {camera}. Use front or rear")
                snap = sim.fresh_frame(camera)
                r = sim.renderer(camera)
                mask = traversability_mask(sim.world, snap.render)
                x, y, yaw = snap.pose
                bev = groundtruth_bev(sim.world, x, y, yaw, snap.capture_t, camera=r.camera, mount=r.mount)
                bev_png = np.where(np.isnan(bev), 128, bev * 255).astype(np.uint8)
                return {
                    "timestamp": sim.epoch(snap.capture_t),
                    "pose": {"east_m": x, "north_m": y, "yaw_rad": yaw},
                    "mask_png": base64.b64encode(cv2.imencode(".png", mask)[1].tobytes()).decode(),
                    "bev": {
                        "png": base64.b64encode(cv2.imencode(".png", bev_png)[1].tobytes()).decode(),
                        "encoding": "uint8: 255 traversable, 0 not, 128 unobserved",
                        "rows": int(bev.shape[0]),
                        "cols": int(bev.shape[1]),
                        "resolution_m": 8.0 / 240,
                    },
                }

        return await run_in_threadpool(compute)

    @app.get("/sim/map")
    async def sim_map() -> Response:
        img = await run_in_threadpool(current_sim().map_view)
        return Response(encode_png(img), media_type="image/png")
