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
from pathlib import Path

from fastapi import FastAPI, HTTPException, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from sqlalchemy.exc import DataError, OperationalError
from sqlmodel import Session, select
from starlette.exceptions import HTTPException as StarletteHTTPException

from backend.db import check_not_replaced, make_engine, note_database, upgrade
from backend.middleware import RequestGuard
from backend.models import Mission
from backend.routes import interventions, live, missions, rovers, runs, system
from backend.services import parse_sandbox
from backend.services.missions import UploadError, parse_upload, to_row
from backend.services.rovers import RoverSlot, SdkRover, SimRover
from backend.services.run import RunManager, mark_interrupted
from backend.settings import REPO_ROOT, Settings
from genie.rover.stop import stop_url

log = logging.getLogger("genie.server")
FRONTEND = REPO_ROOT / "frontend"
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


def _swagger_ui_files() -> Path | None:
    try:
        import swagger_ui
    except ImportError:
        return None
    d = Path(swagger_ui.__file__).resolve().parent / "static"
    return d if (d / "swagger-ui-bundle.js").is_file() else None


def _share_the_interpreter(api_threads: int) -> None:
    """Keep the event loop (the e-stop, the sockets) responsive while request handlers use the CPU.

    Handlers that are plain functions run in worker threads and hold the interpreter lock while they build
    responses; the loop thread gets it back only at a switch. Fewer such threads at once and a shorter switch
    interval mean the loop waits a few milliseconds, not a few hundred, for its turn under load."""
    import sys

    import anyio.to_thread

    anyio.to_thread.current_default_thread_limiter().total_tokens = api_threads
    sys.setswitchinterval(0.001)


def create_app(settings: Settings | None = None, *, start_simulator: bool = True) -> FastAPI:
    settings = settings or Settings()
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    check_not_replaced(settings.db_url, settings.data_dir)
    engine = make_engine(settings.db_url)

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
            engine.dispose()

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

    @app.exception_handler(RequestValidationError)
    async def _invalid(_request: Request, exc: RequestValidationError) -> JSONResponse:
        parts = []
        for e in exc.errors():
            loc = ".".join(str(p) for p in e.get("loc", ()) if p not in ("body",))
            parts.append(f"{loc}: {e.get('msg')}" if loc else str(e.get("msg")))
        return JSONResponse({"detail": "; ".join(parts) or "invalid request"}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(_request: Request, exc: StarletteHTTPException) -> JSONResponse:
        detail = exc.detail
        if exc.status_code == 413 and detail == "Content Too Large":  # a chunked body counted past the limit
            detail = f"request body too large: more than {body_limit} bytes"
        return JSONResponse({"detail": detail}, status_code=exc.status_code, headers=getattr(exc, "headers", None))

    @app.exception_handler(OperationalError)
    async def _db_down(_request: Request, exc: OperationalError) -> JSONResponse:
        reason = str(getattr(exc, "orig", exc)).splitlines()[0][:200]
        return JSONResponse({"detail": f"database unavailable: {reason}"}, status_code=503)

    @app.exception_handler(OverflowError)
    @app.exception_handler(DataError)
    async def _out_of_range(_request: Request, _exc: Exception) -> JSONResponse:
        # an id / number beyond the database's 64-bit integers (SQLite: OverflowError, Postgres: DataError)
        return JSONResponse({"detail": "a number in the request is out of range"}, status_code=422)

    for r in (system, missions, runs, interventions, rovers, live):
        app.include_router(r.router)

    docs_assets = _swagger_ui_files()
    if docs_assets is not None:
        app.mount("/api/docs-assets", StaticFiles(directory=docs_assets), name="docs-assets")

    @app.get("/api/docs", include_in_schema=False)
    def api_docs() -> HTMLResponse:
        """Swagger UI from this machine's files: the page works offline and loads nothing from a CDN on the
        origin where the dashboard keeps its token."""
        if docs_assets is None:
            raise HTTPException(404, "API docs need the swagger-ui-py package; the schema is at /api/openapi.json")
        return get_swagger_ui_html(
            openapi_url="/api/openapi.json",
            title="GeNIE Mission Control API",
            swagger_js_url="/api/docs-assets/swagger-ui-bundle.js",
            swagger_css_url="/api/docs-assets/swagger-ui.css",
            swagger_favicon_url="/api/docs-assets/favicon-32x32.png",
        )

    if (FRONTEND / "index.html").is_file():
        app.mount("/static", StaticFiles(directory=FRONTEND), name="static")

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        page = FRONTEND / "index.html"
        if not page.is_file():
            raise HTTPException(404, "the dashboard is not installed (frontend/index.html)")
        return FileResponse(page, headers={"Cache-Control": "no-cache"})

    return app
