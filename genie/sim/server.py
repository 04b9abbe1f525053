"""The Earth Rovers SDK HTTP API over a :class:`~genie.sim.simulator.Simulator` (FastAPI).

Paths, methods, status codes and bodies follow the SDK contract (``facts/earth_rovers_sdk_api.md``);
errors are ``{"detail": ...}``, the non-JSON /control body gives the SDK's plain-text 500. Everything
simulator-only (scenario loading, reset, lock-step stepping, faults, ground truth, the true pose) is
under ``/sim/...`` so that no navigation code can come to depend on it by accident.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time
from collections.abc import AsyncIterator

import uvicorn
from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, PlainTextResponse, Response
from starlette.concurrency import run_in_threadpool

from genie.sim.mission import SdkError
from genie.sim.routes_sdk import add_control_routes, add_frame_routes, add_mission_routes, add_telemetry_stream
from genie.sim.routes_sim import add_groundtruth_routes, add_sim_routes
from genie.sim.scenarios import ScenarioError
from genie.sim.simulator import Simulator

TICK_S = 0.05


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

    def current_sim() -> Simulator:
        return app.state.sim

    @app.exception_handler(SdkError)
    async def _sdk_error(_request: Request, exc: SdkError) -> Response:
        if exc.plain:
            return PlainTextResponse(str(exc.detail), status_code=exc.status)
        return JSONResponse({"detail": exc.detail}, status_code=exc.status)

    @app.exception_handler(ScenarioError)
    async def _scenario_error(_request: Request, exc: ScenarioError) -> Response:
        return JSONResponse({"detail": str(exc)}, status_code=400)

    add_control_routes(app, current_sim)
    add_frame_routes(app, current_sim)
    add_mission_routes(app, current_sim)
    add_telemetry_stream(app, current_sim)
    add_sim_routes(app, current_sim)
    add_groundtruth_routes(app, current_sim)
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
