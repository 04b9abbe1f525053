"""Database writes off the request and report paths: one writer thread, retries for faults that pass.

A database that is locked, read-only or gone for a while delays writes and marks the server degraded
(``/api/health``); it never stalls a run, whose in-memory state is the truth while the writes wait.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from typing import Any

from sqlalchemy.engine import Engine
from sqlalchemy.exc import DBAPIError, OperationalError

from backend.core.db import session_scope

log = logging.getLogger(__name__)

#: waits between retries of a database write that failed for a reason that may pass (read-only, locked, gone)
RETRY_BACKOFF_S = (0.2, 0.5, 1.0, 2.0, 5.0)


class DbWriter:
    """A single thread that applies database writes in order; ``submit`` never blocks the caller.

    A write that fails with an operational error (the file read-only, the disk full, the server gone) is
    retried with backoff until it succeeds, so nothing is lost and the order holds; meanwhile ``degraded``
    names the problem (the health endpoint and the page show it). Any other error is a bug in that write:
    it is logged and dropped so it cannot block the ones behind it.
    """

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self.q: queue.Queue[Callable[[Any], None] | None] = queue.Queue()
        self.degraded: str | None = None
        self.failures = 0
        self._closing = False
        self.thread = threading.Thread(target=self._work, daemon=True, name="genie-db-writer")
        self.thread.start()

    def submit(self, fn: Callable[[Any], None]) -> None:
        self.q.put(fn)

    @property
    def backlog(self) -> int:
        return self.q.qsize()

    def flush(self, timeout_s: float = 10.0) -> bool:
        done = threading.Event()
        self.q.put(lambda _s: done.set())
        return done.wait(timeout_s)

    def close(self) -> None:
        self._closing = True
        self.q.put(None)
        self.thread.join(timeout=10)

    def _work(self) -> None:
        while True:
            fn = self.q.get()
            if fn is None:
                return
            attempt = 0
            while True:
                try:
                    with session_scope(self.engine) as s:
                        fn(s)
                    if self.degraded is not None:
                        log.warning("database writable again after %d failed attempts", attempt)
                    self.degraded = None
                    break
                except (OperationalError, DBAPIError) as exc:
                    if not _transient(exc) or (self._closing and attempt >= 3):
                        log.exception("database write failed")
                        break
                    self.failures += 1
                    reason = str(getattr(exc, "orig", exc)).splitlines()[0][:200]
                    if self.degraded is None:
                        log.warning("database write failed (%s); retrying", reason)
                    self.degraded = reason
                    time.sleep(RETRY_BACKOFF_S[min(attempt, len(RETRY_BACKOFF_S) - 1)])
                    attempt += 1
                except Exception:
                    log.exception("database write failed")
                    break


#: SQLite's words for a fault of the file or the disk, not of the statement ("no such table" is a bug)
_SQLITE_TRANSIENT = ("readonly", "read-only", "locked", "disk i/o", "unable to open", "missing", "disk is full", "busy")


def _transient(exc: Exception) -> bool:
    """An operational error that may pass (a read-only or missing file, a full disk, a lost server)."""
    if getattr(exc, "connection_invalidated", False):
        return True
    if not isinstance(exc, OperationalError):
        return False
    text = str(getattr(exc, "orig", exc)).lower()
    if "sqlite" in type(getattr(exc, "orig", exc)).__module__ or "no such" in text or "syntax" in text:
        return any(w in text for w in _SQLITE_TRANSIENT)
    return True
