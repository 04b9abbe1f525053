"""The rovers mission control can drive: the built-in simulator (always) and a real SDK (``GENIE_ROVER_URL``).

A run asks its rover to *prepare* for a mission: the simulator loads the mission's scenario (or the
default one) with the mission's checkpoints; a real rover is used as it is. Both are then driven through
the same Earth Rovers SDK HTTP API by the same navigator.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from typing import Any

import httpx

from genie.geometry.robots import RobotProfile, get_profile
from missions import Mission

log = logging.getLogger(__name__)


@dataclass
class Prepared:
    url: str
    profile: RobotProfile
    scenario: str | None
    lamp: int | None


class RoverSlot:
    id: str
    name: str
    kind: str
    active_run_id: int | None = None

    @property
    def url(self) -> str | None:  # pragma: no cover - overridden
        raise NotImplementedError

    def prepare(self, mission: Mission, clock: str) -> Prepared:  # pragma: no cover - overridden
        raise NotImplementedError

    def connected(self) -> bool:
        url = self.url
        if url is None:
            return False
        from genie.rover.stop import client_options

        try:
            with httpx.Client(**client_options(url, 1.0)) as c:
                return c.get(f"{url}/data").status_code < 500
        except httpx.HTTPError:
            return False

    def stop_now(self, timeout_s: float = 2.0) -> bool:
        """Send a stop straight away on a fresh connection (e-stop, restart); True when the rover took it."""
        from genie.rover.stop import stop_url

        return stop_url(self.url, timeout_s)

    def close(self) -> None:
        pass


class SdkRover(RoverSlot):
    """A real Earth Rovers SDK (or any server that speaks its API) at a fixed URL."""

    def __init__(self, url: str, robot: str = "earth_rover_zero") -> None:
        self.id, self.name, self.kind = "real", f"Earth Rover SDK at {url}", "sdk"
        self._url = url.rstrip("/")
        self.robot = robot

    @property
    def url(self) -> str | None:
        return self._url

    def prepare(self, mission: Mission, clock: str) -> Prepared:
        return Prepared(self._url, get_profile(self.robot), None, None)


class SimRover(RoverSlot):
    """The built-in simulator: a process of its own serving the SDK API on a loopback port, started on first
    use. It shares no interpreter with the server, so API load slows it no more than it would a real rover."""

    def __init__(self, default_scenario: str = "campus_loop") -> None:
        self.id, self.name, self.kind = "sim", "Built-in simulator", "simulator"
        self.default_scenario = default_scenario
        self._proc: Any = None
        self._lock = threading.Lock()

    @property
    def url(self) -> str | None:
        return self._proc.url if self._proc is not None else None

    def start(self) -> None:
        """Start the simulator with the default scenario (once; later runs load their own scenario)."""
        with self._lock:
            if self._proc is not None and self._proc.alive():
                return
            from genie.sim.catalog import resolve_scenario
            from genie.sim.process import SimProcess

            self._proc = SimProcess(resolve_scenario(self.default_scenario))
            log.info("built-in simulator at %s", self._proc.url)

    def prepare(self, mission: Mission, clock: str) -> Prepared:
        from genie.sim.catalog import is_dark, mission_scenario

        self.start()
        assert self._proc is not None
        if not mission.scenario:
            mission = _with_scenario(mission, self.default_scenario)
        sc = mission_scenario(mission, clock=clock)
        self._proc.load(sc, warm=True)
        return Prepared(self._proc.url, get_profile(sc.robot.profile), sc.name, 1 if is_dark(sc) else None)

    def close(self) -> None:
        with self._lock:
            if self._proc is not None:
                self._proc.stop()
                self._proc = None


def _with_scenario(mission: Mission, scenario: str) -> Mission:
    import dataclasses

    return dataclasses.replace(mission, scenario=scenario)
