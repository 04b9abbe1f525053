"""Error bodies: every error the API answers is ``{"detail": "<what is wrong>"}`` with a fitting status."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DataError, OperationalError
from starlette.exceptions import HTTPException as StarletteHTTPException

from backend.services.labels import LabelError


def install_error_handlers(app: FastAPI, body_limit: int) -> None:
    """Validation errors as one readable line, 413 with the limit, database faults as 503, numbers beyond
    64 bits as 422, a labelling request the frame store refuses with the status it names."""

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

    @app.exception_handler(LabelError)
    async def _label(_request: Request, exc: LabelError) -> JSONResponse:
        return JSONResponse({"detail": str(exc)}, status_code=exc.status)
