"""uvicorn's HTTP/1.1 protocol with the two limits it lacks: a header timeout and a per-client connection cap.

Why: uvicorn closes idle keep-alive connections, but a connection that sends half a request line and then
nothing is held for ever, and one client may open as many as the process has file descriptors. Hundreds of
such sockets are how one misbehaving or hostile client starves everyone else, the e-stop included.
"""

from __future__ import annotations

import asyncio
import logging
from collections import Counter
from typing import Any, ClassVar

import h11
import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol

log = logging.getLogger("genie.server")


class GuardedH11Protocol(H11Protocol):
    """A request's headers must arrive within ``header_timeout_s``; at most ``max_per_client`` connections
    per client address are open at once (the next one is closed at once)."""

    header_timeout_s = 10.0
    max_per_client = 64
    open_per_client: ClassVar[Counter[str]] = Counter()

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._client_key = self.client[0] if self.client else "?"
        self._header_timer: asyncio.TimerHandle | None = None
        self.open_per_client[self._client_key] += 1
        if self.open_per_client[self._client_key] > self.max_per_client:
            transport.close()
            return
        self._arm_header_timer()

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_header_timer()
        self._release_client()
        super().connection_lost(exc)

    def handle_websocket_upgrade(self, event: h11.Request) -> None:
        # the socket now belongs to the WebSocket protocol, whose close this protocol never sees
        self._cancel_header_timer()
        self._release_client()
        super().handle_websocket_upgrade(event)

    def _release_client(self) -> None:
        key = getattr(self, "_client_key", None)
        if key is not None:
            self.open_per_client[key] -= 1
            if self.open_per_client[key] <= 0:
                del self.open_per_client[key]
            self._client_key = None

    def on_response_complete(self) -> None:
        super().on_response_complete()
        self._arm_header_timer()  # the next request on this keep-alive connection gets the same limit

    def _arm_header_timer(self) -> None:
        self._cancel_header_timer()
        self._header_timer = self.loop.call_later(self.header_timeout_s, self._header_timeout)

    def _cancel_header_timer(self) -> None:
        timer = getattr(self, "_header_timer", None)
        if timer is not None:
            timer.cancel()
            self._header_timer = None

    def _header_timeout(self) -> None:
        self._header_timer = None
        # IDLE: the peer has not finished a request line and headers since the connection (or the last
        # response); a request that arrived in time is in another state and keeps its connection
        if self.conn.their_state is h11.IDLE and not self.transport.is_closing():
            self.transport.close()


def server_config(app: Any, settings: Any, host: str, port: int, **kw: Any) -> uvicorn.Config:
    """The uvicorn configuration mission control runs under (the CLI and the tests use the same one)."""

    class Protocol(GuardedH11Protocol):
        header_timeout_s = settings.header_timeout_s
        max_per_client = settings.max_connections_per_client
        open_per_client: ClassVar[Counter[str]] = Counter()  #: one counter per server, shared by its connections

    return uvicorn.Config(
        app,
        host=host,
        port=port,
        http=Protocol,  # type: ignore[arg-type]
        timeout_keep_alive=5,
        limit_concurrency=settings.max_connections,
        h11_max_incomplete_event_size=16 * 1024,  # request line + headers
        ws_max_size=1 << 20,
        **kw,
    )
