"""Live fan-out of a run to many browsers, with per-client backpressure.

The control loop publishes from its own thread and never waits: each client has a bounded queue of JSON
messages (the oldest telemetry / plan messages are dropped first when it is full) and one slot per binary
frame kind that keeps only the newest frame. A slow client therefore sees fewer frames, never older ones,
and cannot slow the robot or the other viewers.
"""

from __future__ import annotations

import asyncio
import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

#: JSON message types a full queue may drop (superseded by the next one); events and state are kept
DROPPABLE = frozenset({"telemetry", "plan"})


@dataclass(eq=False)  # identity: each browser is its own client
class Client:
    max_messages: int = 256
    messages: deque = field(default_factory=deque)
    frames: dict[int, bytes] = field(default_factory=dict)
    wake: asyncio.Event = field(default_factory=asyncio.Event)
    dropped: int = 0
    closed: bool = False

    def put(self, msg: dict[str, Any]) -> None:
        if len(self.messages) >= self.max_messages:
            victim = next((m for m in self.messages if m.get("type") in DROPPABLE), None)
            if victim is not None:
                self.messages.remove(victim)
            else:
                self.messages.popleft()
            self.dropped += 1
        self.messages.append(msg)
        self.wake.set()

    def put_frame(self, kind: int, data: bytes) -> None:
        if kind in self.frames:
            self.dropped += 1
        self.frames[kind] = data
        self.wake.set()

    async def next_batch(self) -> tuple[list[dict[str, Any]], list[tuple[int, bytes]]]:
        """Wait for something to send; returns all queued messages and the newest frame of each kind."""
        while not self.messages and not self.frames and not self.closed:
            self.wake.clear()
            await self.wake.wait()
        msgs = list(self.messages)
        self.messages.clear()
        frames = sorted(self.frames.items())
        self.frames.clear()
        return msgs, frames


class LiveHub:
    """Topics per run id; ``publish*`` may be called from any thread."""

    def __init__(self) -> None:
        self.loop: asyncio.AbstractEventLoop | None = None
        self._clients: dict[int, set[Client]] = {}
        self._lock = threading.Lock()

    def bind(self, loop: asyncio.AbstractEventLoop) -> None:
        self.loop = loop

    def subscribe(self, run_id: int) -> Client:
        c = Client()
        with self._lock:
            self._clients.setdefault(run_id, set()).add(c)
        return c

    def unsubscribe(self, run_id: int, c: Client) -> None:
        c.closed = True
        with self._lock:
            self._clients.get(run_id, set()).discard(c)

    def watchers(self, run_id: int) -> int:
        with self._lock:
            return len(self._clients.get(run_id, ()))

    def _each(self, run_id: int, fn: str, *args: Any) -> None:
        with self._lock:
            clients = list(self._clients.get(run_id, ()))
        for c in clients:
            getattr(c, fn)(*args)

    def _post(self, run_id: int, fn: str, *args: Any) -> None:
        loop = self.loop
        if loop is None or loop.is_closed() or not self.watchers(run_id):
            return
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if running is loop:
            self._each(run_id, fn, *args)
        else:
            loop.call_soon_threadsafe(self._each, run_id, fn, *args)

    def publish(self, run_id: int, msg: dict[str, Any]) -> None:
        self._post(run_id, "put", msg)

    def publish_frame(self, run_id: int, kind: int, data: bytes) -> None:
        self._post(run_id, "put_frame", kind, data)
