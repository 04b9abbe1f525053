"""The SDK's own endpoints: control and telemetry, camera frames, missions and interventions.

Paths, methods, status codes and bodies follow the SDK contract (``facts/earth_rovers_sdk_api.md``).
Handlers look the simulator up on every request (a test may swap one of its methods) and run the
simulator's work in the thread pool, where its lock serialises them with the server's ticker.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

from fastapi import FastAPI, Query, Request, WebSocket
from fastapi.responses import Response, StreamingResponse
from starlette.concurrency import run_in_threadpool

from genie.sim.effects import encode_jpeg
from genie.sim.mission import SdkError
from genie.sim.simulator import Simulator

CurrentSim = Callable[[], Simulator]


async def _json_or_500(request: Request) -> Any:
    """The SDK parses with ``await request.json()`` and lets a bad body become a 500 plain-text error."""
    raw = await request.body()
    try:
        return json.loads(raw) if raw else None
    except (ValueError, UnicodeDecodeError):
        raise SdkError(500, "Internal Server Error", plain=True) from None


def add_control_routes(app: FastAPI, current_sim: CurrentSim) -> None:
    """/control (and its legacy twin), /data, /speak and /status."""

    @app.post("/control")
    async def control(request: Request) -> dict:
        body = await _json_or_500(request)
        return await run_in_threadpool(current_sim().control, body)

    @app.post("/control-legacy")
    async def control_legacy(request: Request) -> dict:
        body = await _json_or_500(request)
        return await run_in_threadpool(current_sim().control, body)

    @app.get("/data")
    async def data() -> dict:
        return await run_in_threadpool(current_sim().data)

    @app.post("/speak")
    async def speak(request: Request) -> dict:
        body = await _json_or_500(request)
        return await run_in_threadpool(current_sim().speak, body)

    @app.get("/status")
    async def status() -> dict:
        return await run_in_threadpool(current_sim().status)


def add_frame_routes(app: FastAPI, current_sim: CurrentSim) -> None:
    """/v2/front, /v2/rear, /v2/screenshot, /screenshot and the MJPEG /feed."""

    @app.get("/v2/front")
    async def v2_front() -> dict:
        return await run_in_threadpool(current_sim().v2_frame, "front")

    @app.get("/v2/rear")
    async def v2_rear() -> dict:
        return await run_in_threadpool(current_sim().v2_frame, "rear")

    @app.get("/v2/screenshot")
    async def v2_screenshot() -> dict:
        return await run_in_threadpool(current_sim().v2_screenshot)

    @app.get("/screenshot")
    async def screenshot(view_types: str | None = None) -> dict:
        return await run_in_threadpool(current_sim().screenshot, view_types)

    @app.get("/feed")
    async def feed(view: str = "front", fps: int = Query(15, ge=1, le=30)) -> Response:
        sim = current_sim()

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


def add_mission_routes(app: FastAPI, current_sim: CurrentSim) -> None:
    """Missions, checkpoints and interventions, with their histories."""

    @app.get("/missions")
    async def missions() -> dict:
        return current_sim().mission.missions()

    @app.post("/start-mission")
    async def start_mission() -> dict:
        return await run_in_threadpool(current_sim().start_mission)

    @app.api_route("/checkpoints-list", methods=["GET", "POST"])
    async def checkpoints_list() -> dict:
        return await run_in_threadpool(current_sim().checkpoints_list)

    @app.post("/checkpoint-reached")
    async def checkpoint_reached() -> dict:
        return await run_in_threadpool(current_sim().checkpoint_reached)

    @app.post("/end-mission")
    async def end_mission() -> dict:
        return await run_in_threadpool(current_sim().end_mission)

    @app.get("/missions-history")
    async def missions_history() -> dict:
        return current_sim().mission.history()

    @app.post("/interventions/start")
    async def interventions_start() -> dict:
        return await run_in_threadpool(current_sim().intervention_start)

    @app.post("/interventions/end")
    async def interventions_end() -> dict:
        return await run_in_threadpool(current_sim().intervention_end)

    @app.get("/interventions/history")
    async def interventions_history() -> dict:
        return current_sim().mission.intervention_history()


def add_telemetry_stream(app: FastAPI, current_sim: CurrentSim) -> None:
    """/ws/data: a telemetry snapshot, then telemetry every 0.2 s and the status every 5 s."""

    @app.websocket("/ws/data")
    async def ws_data(ws: WebSocket) -> None:
        await ws.accept()
        sim = current_sim()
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
