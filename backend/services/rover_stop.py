"""A stop command to an SDK URL on a fresh connection (restart clean-up; no run loop involved)."""

from __future__ import annotations

import httpx


def stop_url(url: str | None, timeout_s: float = 2.0) -> bool:
    if not url:
        return False
    try:
        r = httpx.post(f"{url.rstrip('/')}/control", json={"command": {"linear": 0, "angular": 0}}, timeout=timeout_s)
        return r.status_code < 400
    except httpx.HTTPError:
        return False


async def stop_url_async(url: str | None, timeout_s: float = 2.0) -> bool:
    """The same stop from an event loop, without a worker thread (the e-stop path)."""
    if not url:
        return False
    try:
        async with httpx.AsyncClient(timeout=timeout_s) as c:
            r = await c.post(f"{url.rstrip('/')}/control", json={"command": {"linear": 0, "angular": 0}})
        return r.status_code < 400
    except httpx.HTTPError:
        return False
