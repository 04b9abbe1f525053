"""The request guard: what the server refuses before it reads a body or runs a route.

A pure ASGI middleware (no body buffering), in front of every route:

* a declared ``Content-Length`` over the limit is a 413 at once (a chunked body is counted as it arrives by
  the app's ``max_body_size``);
* a mutating request under ``/api`` without a valid bearer token is a 401 / 403 before the route runs. A
  small declared body (at most ``DRAIN_MAX_BYTES``) is read and dropped first: closing a socket with unread
  bytes in it makes the kernel send a reset, which can destroy the refusal before the client reads it. A
  larger or chunked body is never read (the connection is closed), so an anonymous client cannot make the
  server buffer anything;
* public reads are rate-limited per client address (a token bucket); requests with the token are not.
"""

from __future__ import annotations

import asyncio
import json
import time
from dataclasses import dataclass, field

from starlette.types import ASGIApp, Receive, Scope, Send

from backend.api.deps import MISSING_TOKEN, WRONG_TOKEN, token_ok

MUTATING = frozenset({"POST", "PUT", "PATCH", "DELETE"})
#: a refused request's declared body up to this size is read (and dropped) so its answer is not reset away
DRAIN_MAX_BYTES = 64 * 1024
#: how long a refusal waits for that small body; a client that does not send it is answered and closed
DRAIN_TIMEOUT_S = 2.0


@dataclass
class TokenBucket:
    rate_per_s: float
    burst: float
    tokens: float = 0.0
    at: float = field(default_factory=time.monotonic)

    def take(self) -> bool:
        now = time.monotonic()
        self.tokens = min(self.burst, self.tokens + (now - self.at) * self.rate_per_s)
        self.at = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


class RequestGuard:
    def __init__(
        self, app: ASGIApp, *, token: str, max_body_bytes: int, read_rate_per_s: float, read_burst: int
    ) -> None:
        self.app, self.token, self.max_body_bytes = app, token, max_body_bytes
        self.read_rate_per_s, self.read_burst = read_rate_per_s, read_burst
        self.buckets: dict[str, TokenBucket] = {}

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        refusal = self._refusal(scope, headers)
        if refusal is None:
            await self.app(scope, receive, send)
            return
        status, detail, extra = refusal
        body = json.dumps({"detail": detail}).encode()
        hdrs = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
        hdrs += [(k.encode(), v.encode()) for k, v in extra.items()]
        drained = await self._drain_small_body(headers, receive) if status != 413 else False
        if status in (401, 403, 413) and not drained:  # the body was not read: the connection cannot be reused
            hdrs.append((b"connection", b"close"))
        await send({"type": "http.response.start", "status": status, "headers": hdrs})
        await send({"type": "http.response.body", "body": body})

    @staticmethod
    async def _drain_small_body(headers: dict[str, str], receive: Receive) -> bool:
        """Read and drop a declared body of at most ``DRAIN_MAX_BYTES``; True when all of it arrived in time.

        Chunked or larger bodies are left unread (False): the refusal must not make the server buffer them.
        """
        length = headers.get("content-length")
        if length is None or not length.isdigit() or int(length) > DRAIN_MAX_BYTES:
            return False
        if int(length) == 0:
            return True
        try:
            async with asyncio.timeout(DRAIN_TIMEOUT_S):
                while True:
                    message = await receive()
                    if message["type"] != "http.request":  # the client went away
                        return False
                    if not message.get("more_body", False):
                        return True
        except TimeoutError:
            return False

    def _refusal(self, scope: Scope, headers: dict[str, str]) -> tuple[int, str, dict[str, str]] | None:
        length = headers.get("content-length")
        if length is not None:
            if not length.isdigit():
                return 413, "request body too large: Content-Length is not a number", {}
            if int(length) > self.max_body_bytes:
                return 413, f"request body too large: {int(length)} bytes (at most {self.max_body_bytes})", {}
        path: str = scope.get("path", "")
        if not path.startswith("/api/"):
            return None
        auth = headers.get("authorization", "")
        given = auth[7:].strip() if auth.lower().startswith("bearer ") else None
        if scope.get("method") in MUTATING:
            if not given:
                return 401, MISSING_TOKEN, {"www-authenticate": "Bearer"}
            if not token_ok(self.token, given):
                return 403, WRONG_TOKEN, {}
            return None
        if given and token_ok(self.token, given):
            return None
        client = scope.get("client")
        key = client[0] if client else "?"
        bucket = self.buckets.get(key)
        if bucket is None:
            if len(self.buckets) > 10_000:  # many addresses: forget the idle ones
                self.buckets.clear()
            bucket = self.buckets[key] = TokenBucket(self.read_rate_per_s, self.read_burst, float(self.read_burst))
        if not bucket.take():
            return (
                429,
                f"too many requests from {key}: at most {self.read_rate_per_s:g} per second",
                {"retry-after": "1"},
            )
        return None
