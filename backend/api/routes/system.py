"""Health, the page's configuration, and the token check."""

from __future__ import annotations

from fastapi import APIRouter, Request

from backend.api.deps import Read, SettingsDep, Write
from backend.schemas import CONTROLS, PERCEPTIONS, STRATEGIES
from backend.services.alerts import current_alerts, database_problems
from missions import FORMATS

router = APIRouter(prefix="/api", tags=["system"])


@router.get("/health")
def health(request: Request) -> dict:
    """``status`` is ``ok`` or ``degraded``; ``problems`` says why (e.g. ``database: ...``): the page's top bar
    shows them. Runs go on while the database is degraded; their writes wait and are retried."""
    st = request.app.state
    manager = st.manager
    problems = database_problems(st.settings, manager)
    return {
        "status": "degraded" if problems else "ok",
        "problems": problems,
        "version": st.version,
        "database": st.engine.dialect.name,
        "rovers": len(manager.rovers),
        "active_runs": sorted(manager.active),
    }


@router.get("/alerts", dependencies=[Read])
def alerts(request: Request, settings: SettingsDep) -> dict:
    """What the operator must not miss now (``backend.services.alerts``): the page polls this on every page
    and shows each alert as a banner with its one action. In-memory state only, so polling it is cheap."""
    return {
        "alerts": current_alerts(settings, request.app.state.manager),
        "stale_camera_s": settings.alert_stale_camera_s,
    }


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
        "perceptions": ["samtp", "classical", "ground"] if settings.samtp_checkpoint else ["classical", "ground"],
        "all_perceptions": list(PERCEPTIONS),
        "formats": list(FORMATS),
        "max_upload_bytes": settings.max_upload_bytes,
        "teleop_deadman_s": settings.teleop_deadman_s,
    }


@router.get("/auth", dependencies=[Write])
def auth_check() -> dict:
    """200 with a valid token (401 / 403 otherwise): the page checks its token here."""
    return {"ok": True}
