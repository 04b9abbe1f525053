"""A stop command to an SDK URL on a fresh connection (e-stop, restart clean-up, a signal's last stop; no
navigator involved).

Each call opens its own connection, so a wedged pooled one can never hold a stop back. The client is made
without TLS set-up for plain ``http://`` rovers: building the default TLS context costs ~100 ms of CPU, which
on the e-stop path is most of the budget.
"""

from __future__ import annotations

from typing import Any

import httpx

STOP = {"command": {"linear": 0.0, "angular": 0.0}}  #: the lamp left out: the SDK keeps it as it is


def client_options(url: str, timeout_s: float) -> dict[str, Any]:
    """httpx client options for one request to ``url`` (no TLS context where the URL has no TLS)."""
    opts: dict[str, Any] = {"timeout": timeout_s}
    if url.startswith("http://"):
        opts["verify"] = False  # nothing to verify: and it skips loading the CA store
    return opts


def stop_url(url: str | None, timeout_s: float = 2.0) -> bool:
    if not url:
        return False
    try:
        with httpx.Client(**client_options(url, timeout_s)) as c:
            r = c.post(f"{url.rstrip('/')}/control", json=STOP)
        return r.status_code < 400
    except httpx.HTTPError:
        return False


async def stop_url_async(url: str | None, timeout_s: float = 2.0) -> bool:
    """The same stop from an event loop, without a worker thread (the e-stop path)."""
    if not url:
        return False
    try:
        async with httpx.AsyncClient(**client_options(url, timeout_s)) as c:
            r = await c.post(f"{url.rstrip('/')}/control", json=STOP)
        return r.status_code < 400
    except httpx.HTTPError:
        return False
