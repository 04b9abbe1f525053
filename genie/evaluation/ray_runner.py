"""The mission suite on a Ray cluster: one Ray task per run, entries streamed back as runs finish.

Only this process (the driver) writes the results file; a task returns its entry, so the nodes need no
shared folder. Each node needs the project installed at the same code (``scripts/setup.sh``): a task
imports :mod:`genie` there and loads the scenario by name. A task takes ``cpus`` of Ray's CPUs and pins
its torch/BLAS/OpenCV threads to as many, so the runs on one node do not oversubscribe its cores.
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from genie.evaluation.results_log import error_entry
from genie.evaluation.sweep import Backend, Run, execute

DEFAULT_PORT = 6379  #: ``ray start --head``'s port


class RayUnavailable(RuntimeError):
    """Ray is not installed, or the cluster's head cannot be reached."""


def ray_backend(address: str | None, num_cpus: int, cpus: int = 1) -> Backend:
    """Runs on the Ray cluster at ``address`` (HOST[:PORT] or ``auto``), or on a local
    Ray of ``num_cpus`` CPUs started for the sweep when ``address`` is None or empty; ``cpus`` per task."""

    def backend(runs: Sequence[Run], done: Callable[[dict[str, Any]], None]) -> None:
        with ray_cluster(address, num_cpus):
            run_on_ray(runs, done, cpus)

    return backend


def normalize_address(address: str) -> str:
    """``HOST`` -> ``HOST:6379``; ``HOST:PORT``, ``ray://HOST:PORT`` and ``auto`` stay as they are."""
    if address == "auto" or address.startswith("ray://"):
        return address
    host, sep, port = address.rpartition(":")
    if not sep:
        return f"{address}:{DEFAULT_PORT}"
    if not host or not port.isdigit():
        raise RayUnavailable(f"Ray address {address!r}: give HOST:PORT, e.g. head-node:{DEFAULT_PORT}")
    return address


def check_reachable(address: str, timeout_s: float = 5.0) -> None:
    """Fail in seconds when nothing listens at the head's address: ``ray.init`` would retry for minutes."""
    if address == "auto":
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except (OSError, ValueError) as exc:
        raise RayUnavailable(
            f"cannot reach the Ray head at {address} ({exc}); start one there with `ray start --head`, "
            "or give --ray without an address for a Ray on this machine"
        ) from exc


def preflight(address: str | None) -> None:
    """Fail now, not after the suite is planned, when Ray is missing or ``address`` cannot be reached."""
    _import_ray()
    if address:
        check_reachable(normalize_address(address))


def _import_ray() -> Any:
    try:
        import ray
    except ImportError as exc:
        raise RayUnavailable(
            "--ray needs the ray package: pip install 'genie-mission-control[ray]' (scripts/setup.sh installs it)"
        ) from exc
    return ray


@contextmanager
def ray_cluster(address: str | None, num_cpus: int) -> Iterator[None]:
    """Connect to the cluster at ``address``, or start a local Ray of ``num_cpus`` CPUs; disconnect (and
    stop the local one) afterwards. A Ray this process already initialised is used as it is and left up."""
    ray = _import_ray()
    if ray.is_initialized():
        yield
        return
    if address:
        address = normalize_address(address)
        check_reachable(address)
        try:
            ray.init(address=address, log_to_driver=False)
        except ConnectionError as exc:
            raise RayUnavailable(f"cannot connect to the Ray cluster at {address}: {exc}") from exc
    else:
        # "local": a Ray of its own, even where another one runs on this machine
        ray.init(address="local", num_cpus=max(1, num_cpus), include_dashboard=False, log_to_driver=False)
    try:
        yield
    finally:
        ray.shutdown()


def run_on_ray(runs: Sequence[Run], done: Callable[[dict[str, Any]], None], cpus: int = 1) -> None:
    """One task per run on the connected cluster; ``done`` gets each entry as its task finishes, in the
    order they finish. A task whose worker died (node lost, killed) is recorded as that run's error after
    Ray's own retries. Interrupted, the tasks still queued or running are cancelled."""
    ray = _import_ray()
    task = ray.remote(num_cpus=cpus)(execute)
    pending = {task.remote(run, cpus): run for run in runs}
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                run = pending.pop(ref)
                try:
                    entry = ray.get(ref)
                except Exception as exc:
                    entry = error_entry(run.key, run.config, exc)
                done(entry)
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
