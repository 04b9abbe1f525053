"""An HTTP client on the simulator's SDK app in this process: its routes, status codes and JSON bodies as a
server sends them, without sockets, a server thread or the general-purpose client machinery.

Lock-step evaluation drives every mission through the SDK API. On the lock-step clock nothing waits for the wall
clock, so the transport cannot change a run, only its cost: here a request is one call into the ASGI app. The
same app served on a loopback port (:class:`~genie.sim.server.ServerThread`, ``genie sim``) keeps the full HTTP
stack exercised, and ``tests/evaluation/test_in_process_sdk.py`` checks that both give the same run.
"""

from __future__ import annotations

import json as jsonlib
from typing import Any
from urllib.parse import urlencode

import httpx
from fastapi import FastAPI

BASE_URL = "http://genie-sim.in-process"


class InProcessClient(httpx.AsyncClient):
    """``request`` (and with it ``get``/``post``) calls the app directly; what the clients of the SDK use of
    httpx (status, headers, ``json()``, ``text``, ``raise_for_status``) is a real :class:`httpx.Response`."""

    def __init__(self, app: FastAPI) -> None:
        super().__init__(base_url=BASE_URL)
        self.app = app

    async def request(  # type: ignore[override]
        self,
        method: str,
        url: httpx.URL | str,
        *,
        json: Any = None,
        params: dict[str, Any] | None = None,
        **_transport_options: Any,  # timeouts and the like: nothing here can wait on a network
    ) -> httpx.Response:
        path = str(url)
        query = urlencode(params or {}).encode()
        body = b"" if json is None else jsonlib.dumps(json, separators=(",", ":"), allow_nan=False).encode()
        headers = [(b"host", b"genie-sim.in-process"), (b"content-length", str(len(body)).encode())]
        if json is not None:
            headers.append((b"content-type", b"application/json"))
        scope = {
            "type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": method.upper(),
            "scheme": "http", "path": path, "raw_path": path.encode(), "query_string": query, "root_path": "",
            "headers": headers, "client": ("127.0.0.1", 0), "server": ("genie-sim.in-process", 80),
        }  # fmt: skip
        received = False

        async def receive() -> dict[str, Any]:
            nonlocal received
            if received:
                return {"type": "http.disconnect"}
            received = True
            return {"type": "http.request", "body": body, "more_body": False}

        status, out_headers, chunks = 500, [], []

        async def send(message: dict[str, Any]) -> None:
            nonlocal status, out_headers
            if message["type"] == "http.response.start":
                status, out_headers = message["status"], message.get("headers", [])
            elif message["type"] == "http.response.body":
                chunks.append(message.get("body", b""))

        try:
            await self.app(scope, receive, send)
        except Exception:  # the server's 500 (its error middleware has answered, or nothing has)
            if not chunks:
                status, out_headers, chunks = 500, [(b"content-type", b"text/plain")], [b"Internal Server Error"]
        request = httpx.Request(method, f"{BASE_URL}{path}" + (f"?{query.decode()}" if query else ""))
        return httpx.Response(status, headers=out_headers, content=b"".join(chunks), request=request)
