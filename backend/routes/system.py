"""Health, the page's configuration, and the token check."""

from __future__ import annotations

from fastapi import APIRouter, Request

from backend.deps import Read, SettingsDep, Write
from backend.schemas import CONTROLS, PERCEPTIONS, STRATEGIES
from missions import FORMATS

router = APIRouter(prefix="/api", tags=["system"])


@router.get("/health")
def health(request: Request) -> dict:
    st = request.app.state
    return {"status": "ok", "version": st.version, "database": st.engine.dialect.name, "rovers": len(st.manager.rovers)}


@router.get("/config", dependencies=[Read])
def config(request: Request, settings: SettingsDep) -> dict:
    """What the dashboard needs to know about this server."""
    viewer = request.app.state.manager.rerun
    host = settings.host_for_links or request.url.hostname or "127.0.0.1"
    return {
        "auth_required": True,
        "public_read": settings.public_read,
        "tile_url": settings.tile_url,
        "rerun": {"enabled": bool(viewer and viewer.running), "web_url": viewer.web_url(host) if viewer else None},
        "strategies": list(STRATEGIES),
        "controls": list(CONTROLS),
        "perceptions": ["samtp", "classical"] if settings.samtp_checkpoint else ["classical"],
        "all_perceptions": list(PERCEPTIONS),
        "formats": list(FORMATS),
        "max_upload_bytes": settings.max_upload_bytes,
        "teleop_deadman_s": settings.teleop_deadman_s,
    }


@router.get("/auth", dependencies=[Write])
def auth_check() -> dict:
    """200 with a valid token (401 / 403 otherwise): the page checks its token here."""
    return {"ok": True}
