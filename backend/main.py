"""``create_app(settings)``: the mission-control FastAPI app.

At start: migrate the database, mark runs that a dead server left active as ``interrupted`` (their rover
gets a stop), load the demo mission into an empty database, start the built-in simulator and the Rerun
viewer. At shutdown: stop every run (each ends with a stop command) and flush the database.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from sqlalchemy.engine import Engine
from sqlmodel import Session, select

from backend.api.errors import install_error_handlers
from backend.api.middleware import RequestGuard
from backend.api.pages import install_pages
from backend.api.routes import interventions, labels, live, missions, rovers, runs, system
from backend.core.db import check_not_replaced, make_engine, note_database, upgrade
from backend.core.settings import Settings
from backend.models import Mission
from backend.services import parse_sandbox
from backend.services.missions import UploadError, parse_upload, to_row
from backend.services.rovers import RoverSlot, SdkRover, SimRover
from backend.services.run import RunManager, mark_interrupted
from genie.rover.stop import stop_url

log = logging.getLogger("genie.server")
VERSION = "0.1.0"


def _load_demo(engine, settings: Settings) -> None:  # type: ignore[no-untyped-def]
    path = settings.demo_mission_path()
    if path is None or not path.is_file():
        return
    with Session(engine) as s:
        if s.exec(select(Mission.id)).first() is not None:
            return
        raw = path.read_bytes()
        try:
            m, name, fmt = parse_upload(path.name, raw, max(settings.max_upload_bytes, len(raw)))
        except UploadError as exc:
            log.warning("demo mission %s not loaded: %s", path, exc)
            return
        s.add(to_row(m, name, fmt, raw))
        s.commit()


def _share_the_interpreter(api_threads: int) -> None:
    """Keep the event loop (the e-stop, the sockets) responsive while request handlers use the CPU.

    Handlers that are plain functions run in worker threads and hold the interpreter lock while they build
    responses; the loop thread gets it back only at a switch. Fewer such threads at once and a shorter switch
    interval mean the loop waits a few milliseconds, not a few hundred, for its turn under load."""
    import sys

    import anyio.to_thread

    anyio.to_thread.current_default_thread_limiter().total_tokens = api_threads
    sys.setswitchinterval(0.001)


def _lifespan(settings: Settings, engine: Engine, start_simulator: bool):  # type: ignore[no-untyped-def]
    """Start: migrate, mark runs a dead server left active, load the demo mission, start the rovers, the
    viewer and the run manager. Stop: every run ends with a stop command, then the database is flushed."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        _share_the_interpreter(settings.api_threads)
        await asyncio.to_thread(upgrade, engine)
        note_database(settings.db_url, settings.data_dir)
        interrupted = await asyncio.to_thread(mark_interrupted, engine, stop_url, settings.data_dir)
        if interrupted:
            log.warning("runs %s were active when the server stopped: marked interrupted", interrupted)
        await asyncio.to_thread(_load_demo, engine, settings)
        slots: dict[str, RoverSlot] = {"sim": SimRover(settings.sim_scenario)}
        if settings.rover_url:
            slots["real"] = SdkRover(settings.rover_url)
        viewer = None
        if settings.rerun:
            from backend.services.rerun_viewer import RerunViewer

            viewer = RerunViewer(settings.rerun_web_port, settings.rerun_grpc_port)
            await asyncio.to_thread(viewer.start)
        manager = RunManager(engine, slots, settings.data_dir, viewer)
        manager.hub.bind(asyncio.get_running_loop())
        app.state.manager = manager
        await asyncio.to_thread(parse_sandbox.warm)
        if start_simulator:
            asyncio.get_running_loop().run_in_executor(None, slots["sim"].start)  # type: ignore[attr-defined]
        try:
            yield
        finally:
            await asyncio.to_thread(manager.shutdown)
            if getattr(app.state, "finetune", None) is not None:
                await asyncio.to_thread(app.state.finetune.shutdown)
            engine.dispose()

    return lifespan


def create_app(settings: Settings | None = None, *, start_simulator: bool = True) -> FastAPI:
    settings = settings or Settings()
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    check_not_replaced(settings.db_url, settings.data_dir)
    engine = make_engine(settings.db_url)

    lifespan = _lifespan(settings, engine, start_simulator)

    body_limit = settings.max_upload_bytes + 64 * 1024  # the largest upload plus its multipart framing
    app = FastAPI(
        title="GeNIE Mission Control",
        version=VERSION,
        description="Missions, runs, interventions and ERC scores for GeNIE rovers; live streams and Rerun recordings.",
        lifespan=lifespan,
        docs_url=None,  # served below from local files
        redoc_url=None,
        openapi_url="/api/openapi.json",
        max_body_size=body_limit,
    )
    app.state.settings = settings
    app.state.engine = engine
    app.state.token = settings.resolved_token()
    app.state.version = VERSION
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["*"],
            allow_headers=["Authorization", "Content-Type"],
        )

    # a declared size or a missing token is refused before the body is read; a chunked body is counted as
    # it arrives (max_body_size above) and refused once past the limit
    app.add_middleware(
        RequestGuard,
        token=app.state.token,
        max_body_bytes=body_limit,
        read_rate_per_s=settings.read_rate_per_s,
        read_burst=settings.read_burst,
    )

    install_error_handlers(app, body_limit)

    for r in (system, missions, runs, interventions, rovers, live, labels):
        app.include_router(r.router)

    install_pages(app)
    return app
