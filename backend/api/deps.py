"""FastAPI dependencies: settings, the database session, the run manager, and the bearer-token checks."""

from __future__ import annotations

import secrets
from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, HTTPException, Request, WebSocket, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlmodel import Session

from backend.core.settings import Settings
from backend.services.run import RunManager

MISSING_TOKEN = "missing bearer token (Authorization: Bearer <GENIE_TOKEN>)"
WRONG_TOKEN = "wrong token"

_bearer = HTTPBearer(auto_error=False, description="GENIE_TOKEN (printed by `genie serve`)")


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_manager(request: Request) -> RunManager:
    return request.app.state.manager


def get_session(request: Request) -> Iterator[Session]:
    with Session(request.app.state.engine, expire_on_commit=False) as s:
        yield s


def token_ok(app_token: str, given: str | None) -> bool:
    return bool(given) and secrets.compare_digest(given.encode(), app_token.encode())  # type: ignore[union-attr]


def require_token(request: Request, creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> None:
    """Mutating routes: 401 without a bearer token, 403 with a wrong one."""
    if creds is None or creds.scheme.lower() != "bearer" or not creds.credentials:
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, MISSING_TOKEN, headers={"WWW-Authenticate": "Bearer"})
    if not token_ok(request.app.state.token, creds.credentials):
        raise HTTPException(status.HTTP_403_FORBIDDEN, WRONG_TOKEN)


def require_read(request: Request, creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> None:
    """Read-only routes: open when GENIE_PUBLIC_READ is on, else the same check as writes."""
    if request.app.state.settings.public_read:
        return
    require_token(request, creds)


WS_PROTOCOL = "genie"
WS_TOKEN_PREFIX = "genie.token."


def websocket_subprotocol(ws: WebSocket) -> str | None:
    """The subprotocol to accept with: ``genie`` when the client offered it (browsers insist on an echo)."""
    return WS_PROTOCOL if WS_PROTOCOL in ws.scope.get("subprotocols", []) else None


def websocket_origin_ok(ws: WebSocket) -> bool:
    """A browser page of another site must not open our sockets (its page would act with this user's token):
    the Origin, when sent, must be this server or one of GENIE_CORS_ORIGINS. Non-browser clients send none."""
    origin = ws.headers.get("origin")
    if not origin:
        return True
    host = ws.headers.get("host", "")
    if origin.split("://", 1)[-1].rstrip("/") == host:
        return True
    return origin.rstrip("/") in ws.app.state.settings.cors_origins


def websocket_allowed(ws: WebSocket, write: bool) -> bool:
    """The token as a ``genie.token.<token>`` subprotocol (the page), a bearer header or ``?token=`` (tools)."""
    if not write and ws.app.state.settings.public_read:
        return True
    given = next(
        (p[len(WS_TOKEN_PREFIX) :] for p in ws.scope.get("subprotocols", []) if p.startswith(WS_TOKEN_PREFIX)), None
    )
    if given is None:
        given = ws.query_params.get("token")
    if given is None:
        auth = ws.headers.get("authorization", "")
        given = auth[7:] if auth.lower().startswith("bearer ") else None
    return token_ok(ws.app.state.token, given)


SessionDep = Annotated[Session, Depends(get_session)]
ManagerDep = Annotated[RunManager, Depends(get_manager)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
Write = Depends(require_token)
Read = Depends(require_read)
