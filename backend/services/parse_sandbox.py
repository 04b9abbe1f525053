"""Mission uploads are read in a short-lived child process with a time and a memory limit.

Why: a mission file is input from the network. Reading one is CPU work on text (YAML, XML, JSON) whose cost
depends on the file, and a hostile or merely huge file must never hold the server's event loop, its lock or
its memory: the e-stop and the control loop share the machine with it. The child is forked from a small
fork server that has only the readers imported, so a parse starts in milliseconds; a parse that runs past
its time is killed, one that needs more memory than its limit fails there, and the server answers 422.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import resource
import threading
from multiprocessing.connection import Connection
from typing import Any

from backend.services.missions import UploadError, parse_upload
from missions import Mission

#: at most this many uploads are read at once; more get a 429 (each costs a process and a core)
MAX_CONCURRENT = 2

_ctx = mp.get_context("forkserver")
_ctx.set_forkserver_preload(["backend.services.missions"])
_slots = threading.BoundedSemaphore(MAX_CONCURRENT)


def _child(conn: Connection, filename: str | None, raw: bytes, max_bytes: int, memory_bytes: int) -> None:
    """Child process: limit the address space, read, send back ``("ok", result)`` or ``("error", status, text)``."""
    with contextlib.suppress(OSError):
        os.nice(10)  # a parse yields the CPU to the control loop and the API
    try:
        _soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        limit = memory_bytes if hard == resource.RLIM_INFINITY else min(memory_bytes, hard)
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    except (ValueError, OSError):
        pass  # a platform without RLIMIT_AS still has the time limit
    try:
        conn.send(("ok", parse_upload(filename, raw, max_bytes)))
    except UploadError as exc:
        conn.send(("error", exc.status, str(exc)))
    except MemoryError:
        conn.send(("error", 422, f"{filename}: reading it needs more than {memory_bytes // 2**20} MiB: refused"))
    except Exception as exc:  # a reader's surprise is still the file's fault, and still a clear answer
        conn.send(("error", 422, f"{filename}: could not be read: {type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def parse_isolated(
    filename: str | None,
    raw: bytes,
    max_bytes: int,
    *,
    timeout_s: float = 5.0,
    memory_mib: int = 768,
) -> tuple[Mission, str, str]:
    """:func:`parse_upload` in a child process (blocking: call it from a worker thread, not the event loop)."""
    if len(raw) > max_bytes:  # no process for what the size alone refuses
        return parse_upload(filename, raw, max_bytes)
    if not _slots.acquire(blocking=False):
        raise UploadError(429, "too many mission uploads are being read at once; try again in a few seconds")
    try:
        return _run(filename, raw, max_bytes, timeout_s, memory_mib)
    finally:
        _slots.release()


def _run(filename: str | None, raw: bytes, max_bytes: int, timeout_s: float, memory_mib: int) -> Any:
    recv, send = _ctx.Pipe(duplex=False)
    # the limit is on the child's whole address space: the interpreter and the readers take ~200 MiB
    proc = _ctx.Process(target=_child, args=(send, filename, raw, max_bytes, memory_mib * 2**20), daemon=True)
    proc.start()
    send.close()
    try:
        if not recv.poll(timeout_s):
            proc.kill()
            raise UploadError(422, f"{filename}: reading it took longer than {timeout_s:g} s: refused")
        try:
            answer = recv.recv()
        except EOFError:
            proc.join(1.0)
            raise UploadError(
                422, f"{filename}: the reader stopped without an answer (exit code {proc.exitcode}): refused"
            ) from None
    finally:
        recv.close()
        proc.join(1.0)
        if proc.is_alive():
            proc.kill()
            proc.join(1.0)
    if answer[0] == "ok":
        return answer[1]
    raise UploadError(answer[1], answer[2])


def _noop() -> None:
    pass


def warm() -> None:
    """Start the fork server and wait until its readers are imported, so the first upload does not wait."""
    p = _ctx.Process(target=_noop, daemon=True)
    p.start()
    p.join(30)
