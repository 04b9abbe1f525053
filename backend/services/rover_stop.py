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
