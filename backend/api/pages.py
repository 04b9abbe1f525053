"""The pages the server serves besides the API: the dashboard (``frontend/``) and Swagger UI from local files."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI, HTTPException
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles

from backend.core.settings import REPO_ROOT

FRONTEND = REPO_ROOT / "frontend"


def _swagger_ui_files() -> Path | None:
    try:
        import swagger_ui
    except ImportError:
        return None
    d = Path(swagger_ui.__file__).resolve().parent / "static"
    return d if (d / "swagger-ui-bundle.js").is_file() else None


def install_pages(app: FastAPI) -> None:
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
