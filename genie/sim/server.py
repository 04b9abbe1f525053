"""The Earth Rovers SDK HTTP API over a :class:`~genie.sim.simulator.Simulator` (FastAPI).

Paths, methods, status codes and bodies follow the SDK contract (``facts/earth_rovers_sdk_api.md``);
errors are ``{"detail": ...}``, the non-JSON /control body gives the SDK's plain-text 500. Everything
simulator-only (scenario loading, reset, lock-step stepping, faults, ground truth, the true pose) is
under ``/sim/...`` so that no navigation code can come to depend on it by accident.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import json
import math
import threading
import time
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import uvicorn
from fastapi import FastAPI, Query, Request, WebSocket
from fastapi.responses import JSONResponse, PlainTextResponse, Response, StreamingResponse
from starlette.concurrency import run_in_threadpool

from genie.sim.effects import encode_jpeg, encode_png
from genie.sim.groundtruth import groundtruth_bev, traversability_mask
from genie.sim.mission import SdkError
from genie.sim.scenarios import ScenarioError, load_scenario, parse_scenario
from genie.sim.simulator import FAULT_KINDS, Simulator

TICK_S = 0.05


async def _json_or_500(request: Request) -> Any:
    """The SDK parses with ``await request.json()`` and lets a bad body become a 500 plain-text error."""
    raw = await request.body()
    try:
        return json.loads(raw) if raw else None
    except (ValueError, UnicodeDecodeError):
        raise SdkError(500, "Internal Server Error", plain=True) from None


async def _optional_json(request: Request) -> Any:
    raw = await request.body()
    if not raw:
        return {}
    try:
        return json.loads(raw)
    except (ValueError, UnicodeDecodeError):
        raise SdkError(400, "Request body must be JSON") from None


def create_app(sim: Simulator) -> FastAPI:
    """The FastAPI app serving one simulator (``app.state.sim``)."""

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        async def ticker() -> None:
            while True:
                await asyncio.sleep(TICK_S)
                with contextlib.suppress(Exception):
                    await run_in_threadpool(app.state.sim.advance)

        task = asyncio.create_task(ticker())
        try:
            yield
        finally:
            task.cancel()

    app = FastAPI(title="GeNIE simulated Earth Rovers SDK", lifespan=lifespan)
    app.state.sim = sim

    def S() -> Simulator:
        return app.state.sim

    @app.exception_handler(SdkError)
    async def _sdk_error(_request: Request, exc: SdkError) -> Response:
        if exc.plain:
            return PlainTextResponse(str(exc.detail), status_code=exc.status)
        return JSONResponse({"detail": exc.detail}, status_code=exc.status)

    @app.exception_handler(ScenarioError)
    async def _scenario_error(_request: Request, exc: ScenarioError) -> Response:
        return JSONResponse({"detail": str(exc)}, status_code=400)

    # -- control and telemetry ----------------------------------------------------------------------

    @app.post("/control")
    async def control(request: Request) -> dict:
        body = await _json_or_500(request)
        return await run_in_threadpool(S().control, body)

    @app.post("/control-legacy")
    async def control_legacy(request: Request) -> dict:
        body = await _json_or_500(request)
        return await run_in_threadpool(S().control, body)

    @app.get("/data")
    async def data() -> dict:
        return await run_in_threadpool(S().data)

    @app.post("/speak")
    async def speak(request: Request) -> dict:
        body = await _json_or_500(request)
        return await run_in_threadpool(S().speak, body)

    @app.get("/status")
    async def status() -> dict:
        return await run_in_threadpool(S().status)

    # -- frames ---------------------------------------------------------------------------------------

    @app.get("/v2/front")
    async def v2_front() -> dict:
        return await run_in_threadpool(S().v2_frame, "front")

    @app.get("/v2/rear")
    async def v2_rear() -> dict:
        return await run_in_threadpool(S().v2_frame, "rear")

    @app.get("/v2/screenshot")
    async def v2_screenshot() -> dict:
        return await run_in_threadpool(S().v2_screenshot)

    @app.get("/screenshot")
    async def screenshot(view_types: str | None = None) -> dict:
        return await run_in_threadpool(S().screenshot, view_types)

    @app.get("/feed")
    async def feed(view: str = "front", fps: int = Query(15, ge=1, le=30)) -> Response:
        sim = S()

        def check() -> None:
            with sim.lock:
                sim.advance()
                sim.mission.gate()
                if view not in ("front", "rear"):
                    raise SdkError(400, f"Invalid view: {view}. Use front or rear")
                sim._camera(view)
                try:
                    sim.fresh_frame(view)
                except SdkError:
                    raise SdkError(503, f"{view} camera is not ready, try again shortly") from None

        await run_in_threadpool(check)

        def one() -> bytes | None:
            with sim.lock:
                sim.advance()
                try:
                    snap = sim.fresh_frame(view)
                except SdkError:
                    return None
                return encode_jpeg(snap.rgb, sim.scenario.link.jpeg_quality)

        async def parts() -> AsyncIterator[bytes]:
            while True:
                jpg = await run_in_threadpool(one)
                if jpg is not None:
                    head = f"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: {len(jpg)}\r\n\r\n".encode()
                    yield head + jpg + b"\r\n"
                await asyncio.sleep(1.0 / fps)

        return StreamingResponse(parts(), media_type="multipart/x-mixed-replace; boundary=frame")

    # -- missions and interventions ---------------------------------------------------------------------

    @app.get("/missions")
    async def missions() -> dict:
        return S().mission.missions()

    @app.post("/start-mission")
    async def start_mission() -> dict:
        return await run_in_threadpool(S().start_mission)

    @app.api_route("/checkpoints-list", methods=["GET", "POST"])
    async def checkpoints_list() -> dict:
        return await run_in_threadpool(S().checkpoints_list)

    @app.post("/checkpoint-reached")
    async def checkpoint_reached() -> dict:
        return await run_in_threadpool(S().checkpoint_reached)

    @app.post("/end-mission")
    async def end_mission() -> dict:
        return await run_in_threadpool(S().end_mission)

    @app.get("/missions-history")
    async def missions_history() -> dict:
        return S().mission.history()

    @app.post("/interventions/start")
    async def interventions_start() -> dict:
        return await run_in_threadpool(S().intervention_start)

    @app.post("/interventions/end")
    async def interventions_end() -> dict:
        return await run_in_threadpool(S().intervention_end)

    @app.get("/interventions/history")
    async def interventions_history() -> dict:
        return S().mission.intervention_history()

    @app.websocket("/ws/data")
    async def ws_data(ws: WebSocket) -> None:
        await ws.accept()
        sim = S()
        try:
            await ws.send_json({"type": "snapshot", "data": await run_in_threadpool(sim.data)})
        except SdkError as exc:
            await ws.send_json({"type": "status", "data": {"error": exc.detail}})
        last_hb = time.monotonic()
        with contextlib.suppress(Exception):
            while True:
                await asyncio.sleep(max(0.1, sim.clock.real_seconds(0.2)) if sim.clock.mode != "lockstep" else 0.2)
                with contextlib.suppress(SdkError):
                    await ws.send_json({"type": "telemetry", "data": await run_in_threadpool(sim.data)})
                if time.monotonic() - last_hb > 5:
                    await ws.send_json({"type": "status", "data": await run_in_threadpool(sim.status)})
                    last_hb = time.monotonic()

    # -- simulator-only ---------------------------------------------------------------------------------

    @app.get("/sim/state")
    async def sim_state() -> dict:
        return await run_in_threadpool(S().true_state)

    @app.get("/sim/clock")
    async def sim_clock() -> dict:
        return S().clock.describe()

    @app.post("/sim/step")
    async def sim_step(request: Request) -> dict:
        body = await _optional_json(request)
        seconds = body.get("seconds", 0.1) if isinstance(body, dict) else None
        if isinstance(seconds, bool) or not isinstance(seconds, int | float) or not 0 <= seconds <= 3600:
            raise SdkError(400, f"seconds must be a number in [0, 3600], got {seconds!r}")
        await run_in_threadpool(S().step, float(seconds))
        return await run_in_threadpool(S().true_state)

    @app.get("/sim/faults")
    async def sim_faults_get() -> dict:
        return {"active": await run_in_threadpool(S().active_faults), "kinds": list(FAULT_KINDS)}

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
        f = await run_in_threadpool(S().add_fault, str(body["kind"]), float(duration), float(latency))
        return {"message": "Fault injected", "kind": f.kind, "start_s": f.start, "end_s": f.end}

    @app.post("/sim/reset")
    async def sim_reset() -> dict:
        sim = S()
        await run_in_threadpool(sim.reset)
        return {"message": "Simulation reset", "scenario": sim.scenario.name}

    @app.post("/sim/scenario")
    async def sim_scenario(request: Request) -> dict:
        body = await _optional_json(request)
        if not isinstance(body, dict) or not ("path" in body or "scenario" in body):
            raise SdkError(400, "body must be {'path': 'file.yaml'} or {'scenario': {...}}")
        sc = load_scenario(Path(body["path"])) if "path" in body else parse_scenario(body["scenario"], "request")
        sim = S()
        await run_in_threadpool(sim.load, sc, None, None)
        if body.get("warm") is True:  # render once now, so the first frame a navigator asks for is quick
            await run_in_threadpool(sim.warm)
        return {"message": "Scenario loaded", "scenario": sc.name, "profile": sim.profile.name}

    @app.get("/sim/commands")
    async def sim_commands(since: float = Query(0.0)) -> dict:
        """The last commands taken (wall time, linear, angular): for benchmarks and tests of stop paths."""
        return {"commands": [c for c in list(S().command_log) if c[0] > since]}

    @app.post("/sim/teleport")
    async def sim_teleport(request: Request) -> dict:
        body = await _optional_json(request)
        try:
            x, y = float(body["east_m"]), float(body["north_m"])
            yaw = math.radians(90.0 - float(body.get("heading_deg", 0.0)))
        except (KeyError, TypeError, ValueError):
            raise SdkError(400, "body must be {'east_m': x, 'north_m': y, 'heading_deg': h}") from None
        await run_in_threadpool(S().teleport, x, y, yaw)
        return await run_in_threadpool(S().true_state)

    @app.get("/sim/groundtruth")
    async def sim_groundtruth(camera: str = "front") -> dict:
        sim = S()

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
        img = await run_in_threadpool(S().map_view)
        return Response(encode_png(img), media_type="image/png")

    return app


class ServerThread:
    """Runs the app with uvicorn in a background thread (tests, ``genie serve``); port 0 = a free port."""

    def __init__(self, sim: Simulator, host: str = "127.0.0.1", port: int = 0) -> None:
        self.sim = sim
        # no logging config and no level changes: an embedding process (genie serve) keeps its own logs
        config = uvicorn.Config(
            create_app(sim), host=host, port=port, log_level=None, log_config=None, access_log=False, lifespan="on"
        )
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True, name="genie-sim-server")
        self.host = host

    @property
    def port(self) -> int:
        return self.server.servers[0].sockets[0].getsockname()[1]

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}"

    def start(self, timeout_s: float = 20.0, warm: bool = True) -> ServerThread:
        if warm:
            self.sim.warm()
        self.thread.start()
        deadline = time.monotonic() + timeout_s
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("the simulator server did not start")
            time.sleep(0.02)
        return self

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)

    def __enter__(self) -> ServerThread:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


def serve(sim: Simulator, host: str = "127.0.0.1", port: int = 8000) -> None:
    """Serve until interrupted (``genie sim``)."""
    sim.warm()
    uvicorn.run(create_app(sim), host=host, port=port, log_level="info")
