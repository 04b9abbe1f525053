"""The worker's end of the report pipe: a thread of its own sends, so a server slow to read never blocks
the control loop; droppable reports (telemetry, frames) are dropped when it falls behind."""

from __future__ import annotations

import queue
import threading
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from backend.services.run import channel as ch

#: droppable reports waiting for the pipe beyond this are dropped (the server is behind)
MAX_BACKLOG = 16


class ReportSender:
    def __init__(self, conn: Connection) -> None:
        self.conn = conn
        self.q: queue.Queue[Any] = queue.Queue()
        self.dropped = 0
        self.broken = False
        self.thread = threading.Thread(target=self._work, daemon=True, name="genie-reports")
        self.thread.start()

    def send(self, msg: Any) -> None:
        if isinstance(msg, ch.DROPPABLE) and self.q.qsize() > MAX_BACKLOG:
            self.dropped += 1
            return
        self.q.put(msg)

    def close(self, timeout_s: float = 10.0) -> None:
        self.q.put(None)
        self.thread.join(timeout_s)

    def _work(self) -> None:
        while True:
            msg = self.q.get()
            if msg is None:
                return
            if self.broken:
                continue
            try:
                self.conn.send(msg)
            except (OSError, EOFError, ValueError):
                self.broken = True  # the server is gone; the run cancels itself (see RunWorker._server_gone)


def plain(o: Any) -> Any:
    """JSON-ready data (numpy scalars and arrays become numbers and lists) before it crosses the pipe."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, dict):
        return {str(k): plain(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [plain(v) for v in o]
    if o is None or isinstance(o, str | int | float | bool):
        return o
    return str(o)
