"""Signals end ``genie mission run`` in a stop: a real ``genie`` process drives an SDK-compatible rover over
HTTP, gets SIGTERM / SIGINT / SIGHUP, and must leave the rover with a stop as its last command.

The rover is the built-in simulator served in this process, with its ``/control`` wrapped to keep every
command it was sent: the simulator's state only shows the command in force, not the order they came in.
Its watchdog is off, so a run that died without a stop would leave the last drive command in force.
"""

from __future__ import annotations

import asyncio
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from genie.evaluation.signal_stop import SignalStop, confirm_stop
from genie.navigation import RunResult
from genie.sim.mission import SdkError
from genie.sim.server import ServerThread
from tests.sim_helpers import exact_sim, flat_world

REPO = Path(__file__).resolve().parents[2]
START_TIMEOUT_S = 60.0  #: process start (torch, opencv imports) + first drive command, on a busy 2-core machine
EXIT_TIMEOUT_S = 40.0  #: signal → exit; the navigator's stop retries and the final check are bounded well below


class RecordingRover:
    """The simulator over the SDK HTTP API, keeping every ``/control`` command (accepted or refused) in order."""

    def __init__(self) -> None:
        self.sim = exact_sim(
            flat_world(80, [(0.0, 25.0), (5.0, 30.0)]),
            mission={"radius_m": 3},
            clock={"mode": "realtime"},
            watchdog_s=0,  # a lost stop must show, not be covered by the SDK's own
        )
        self.commands: list[tuple[float, dict, int]] = []  #: (monotonic time, command, HTTP status)
        self.refuse = threading.Event()  #: answer every /control with a 500 (a rover link that broke)
        self._lock = threading.Lock()
        original = self.sim.control

        def control(body: Any) -> dict:
            cmd = dict(body.get("command") or {}) if isinstance(body, dict) else {}
            if self.refuse.is_set():
                self._keep(cmd, 500)
                raise SdkError(500, "Failed to send control command: rover link is down")
            out = original(body)
            self._keep(cmd, 200)
            return out

        self.sim.control = control  # the app looks the method up on the instance for every request
        self.server = ServerThread(self.sim)

    def _keep(self, cmd: dict, status: int) -> None:
        with self._lock:
            self.commands.append((time.monotonic(), cmd, status))

    def accepted_since(self, t: float) -> list[dict]:
        with self._lock:
            return [c for ts, c, st in self.commands if ts >= t and st == 200]

    def driving(self) -> bool:
        return any(_moving(c) for c in self.accepted_since(0.0))

    def mission_file(self, folder: Path) -> Path:
        """The same checkpoints as the simulator's mission (the navigator follows the SDK's list anyway)."""
        lines = ["name: signal test", "radius_m: 3", "time_limit_s: 300", "checkpoints:"]
        for x, y in self.sim.world.checkpoints_xy:
            lat, lon = self.sim.world.frame.to_latlon(x, y)
            lines.append(f"  - {{lat: {float(lat):.9f}, lon: {float(lon):.9f}}}")
        p = folder / "mission.yaml"
        p.write_text("\n".join(lines) + "\n")
        return p


def _progress_speed(text: str) -> float:
    """The speed on the last progress line (``... v 0.42 m/s ...``); 0 before there is one."""
    found = re.findall(r" v +([0-9.]+) m/s", text)
    return float(found[-1]) if found else 0.0


def _moving(cmd: dict) -> bool:
    return abs(float(cmd.get("linear", 0.0))) > 1e-9 or abs(float(cmd.get("angular", 0.0))) > 1e-9


class GenieProcess:
    """``genie mission run`` as a child process in its own session; its output is read on a thread so the
    pipe never fills, and it is killed on the way out whatever happened."""

    def __init__(self, args: list[str], cwd: Path) -> None:
        env = {k: v for k, v in os.environ.items() if not k.startswith(("GENIE_VLM_", "GENIE_ROVER_URL"))}
        env.pop("GENIE_SAMTP_CHECKPOINT", None)  # classical perception: no weights, same everywhere
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)  # this checkout's code
        env["PYTHONUNBUFFERED"] = "1"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "genie.cli", "mission", "run", *args],
            cwd=cwd,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # our signals only: a terminal's Ctrl-C on pytest does not reach it
        )
        self._chunks: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for chunk in iter(lambda: self.proc.stdout.read1(4096), b""):
            self._chunks.append(chunk.decode("utf-8", "replace"))

    @property
    def output(self) -> str:
        return "".join(self._chunks)

    def wait_until(self, what: str, cond, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not cond():
            if self.proc.poll() is not None:
                pytest.fail(f"genie exited ({self.proc.returncode}) before {what}:\n{self.output}")
            if time.monotonic() > deadline:
                pytest.fail(f"not {what} after {timeout_s:.0f} s:\n{self.output}")
            time.sleep(0.05)

    def wait_exit(self, timeout_s: float) -> int:
        try:
            rc = self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            pytest.fail(f"genie still running {timeout_s:.0f} s after the signal:\n{self.output}")
        self._reader.join(timeout=5)
        return rc

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=10)


@pytest.fixture
def rover():
    r = RecordingRover()
    r.server.start()
    try:
        yield r
    finally:
        r.server.stop()


def _run_on(rover: RecordingRover, tmp_path: Path) -> tuple[GenieProcess, Path]:
    out = tmp_path / "run"
    args = ["--mission", str(rover.mission_file(tmp_path)), "--rover-url", rover.server.url]
    return GenieProcess([*args, "--perception", "classical", "--no-rrd", "--quiet", "--out", str(out)], tmp_path), out


@pytest.mark.slow
@pytest.mark.parametrize(
    ("sig", "times"),
    [(signal.SIGTERM, 1), (signal.SIGINT, 3), (signal.SIGHUP, 1)],
    ids=["SIGTERM", "SIGINT-burst", "SIGHUP"],
)
def test_a_signal_while_driving_ends_in_an_acknowledged_stop(rover: RecordingRover, tmp_path: Path, sig, times):
    genie, out = _run_on(rover, tmp_path)
    try:
        genie.wait_until("driving", rover.driving, START_TIMEOUT_S)
        time.sleep(0.5)  # well under way: a few commands streamed
        t_signal = time.monotonic()
        for _ in range(times):  # an impatient operator presses Ctrl-C again and again
            genie.proc.send_signal(sig)
            time.sleep(0.05)
        rc = genie.wait_exit(EXIT_TIMEOUT_S)
        took = time.monotonic() - t_signal
    finally:
        genie.kill()
    text = genie.output
    name = signal.Signals(sig).name
    assert rc == 128 + sig, text  # 130 for SIGINT, 143 for SIGTERM, 129 for SIGHUP
    assert f"genie mission run: stopped by {name}; stop command acknowledged by the rover" in text, text
    assert took < 15.0, text
    after = rover.accepted_since(t_signal)
    assert after and not _moving(after[-1]), after  # the last command the rover got is a stop
    stops = [i for i, c in enumerate(after) if not _moving(c)]
    assert len(stops) >= 2, after  # the navigator's stop and the CLI's own on a fresh connection
    assert not any(_moving(c) for c in after[stops[0] :]), after  # nothing drove it again after the first stop
    state = rover.sim.true_state()
    assert state["command"]["linear"] == 0.0 and state["command"]["angular"] == 0.0
    record = json.loads((out / "run.json").read_text())
    assert record["result"]["status"] == "cancelled" and record["result"]["message"] == f"stopped by {name}"
    assert record["result"]["stop_sent"] is True
    assert record["signal"]["name"] == name and record["signal"]["stop_acknowledged"] is True


@pytest.mark.slow
def test_a_stop_the_rover_refuses_is_reported_as_not_acknowledged(rover: RecordingRover, tmp_path: Path):
    genie, out = _run_on(rover, tmp_path)
    try:
        genie.wait_until("driving", rover.driving, START_TIMEOUT_S)
        rover.refuse.set()  # the link to the rover breaks just as the operator stops the run
        genie.proc.send_signal(signal.SIGTERM)
        rc = genie.wait_exit(EXIT_TIMEOUT_S)
    finally:
        genie.kill()
    text = genie.output
    assert rc == 128 + signal.SIGTERM, text
    assert "genie mission run: stopped by SIGTERM; stop command NOT acknowledged: HTTP 500" in text, text
    assert "acknowledged by the rover" not in text
    record = json.loads((out / "run.json").read_text())
    assert record["signal"]["stop_acknowledged"] is False and record["result"]["status"] == "cancelled"


@pytest.mark.slow
def test_sigterm_on_the_built_in_simulator_ends_stopped(tmp_path: Path):
    """No --rover-url: the simulator lives inside the genie process; its true state goes into the record."""
    mission = tmp_path / "short.yaml"
    mission.write_text(
        "name: short campus\nscenario: 01_campus_loop\npoints: 2\nradius_m: 6\ntime_limit_s: 120\ncheckpoints:\n"
        "  - {name: A, lat: 51.49845875, lon: -0.17527917}\n"
    )
    out = tmp_path / "run"
    genie = GenieProcess(
        ["--mission", str(mission), "--perception", "classical", "--no-rrd", "--out", str(out)], tmp_path
    )
    try:
        genie.wait_until("moving", lambda: _progress_speed(genie.output) > 0.05, START_TIMEOUT_S)
        genie.proc.send_signal(signal.SIGTERM)
        rc = genie.wait_exit(EXIT_TIMEOUT_S)
    finally:
        genie.kill()
    text = genie.output
    assert rc == 128 + signal.SIGTERM, text
    assert "stopped by SIGTERM; stop command acknowledged by the rover" in text, text
    record = json.loads((out / "run.json").read_text())
    assert record["result"]["status"] == "cancelled" and record["result"]["stop_sent"] is True
    assert record["sim_truth"]["final_command"]["linear"] == 0.0
    assert record["sim_truth"]["final_command"]["angular"] == 0.0


# -- SignalStop in this process, with a stand-in navigator (fast, no subprocess) ---------------------------


class StandInNavigator:
    """The part of :class:`~genie.navigation.Navigator` that SignalStop uses: ``cancel``, ``run``, ``result``."""

    def __init__(self, deaf: bool = False, stop_s: float = 0.0) -> None:
        self.deaf = deaf  #: stuck in one long step: only a task cancel gets it out
        self.stop_s = stop_s  #: how long its stop takes (a slow link)
        self.result = RunResult()
        self.started = False
        self.stops = 0
        self._cancel: asyncio.Event | None = None

    def cancel(self) -> None:
        assert self._cancel is not None
        self._cancel.set()

    async def run(self) -> RunResult:
        self.started = True
        self._cancel = asyncio.Event()
        try:
            if self.deaf:
                await asyncio.sleep(30)
            await asyncio.wait_for(self._cancel.wait(), 10)
            self.result.status, self.result.message = "cancelled", "cancelled by the operator"
        except asyncio.CancelledError:
            self.result.status, self.result.message = "cancelled", "task cancelled"
            raise
        finally:
            await asyncio.sleep(self.stop_s)  # the navigator's one way out: its stop, which must not be cut
            self.stops += 1
        return self.result


def _drive_with_signals(nav: StandInNavigator, at_s: list[float], before: bool = False) -> tuple[RunResult, list[str]]:
    """``SignalStop.drive(nav)`` with SIGUSR1 sent to this process at the given times (or before driving)."""
    lines: list[str] = []

    async def go() -> RunResult:
        loop = asyncio.get_running_loop()
        with SignalStop([signal.SIGUSR1], lines.append) as stopper:
            if before:
                os.kill(os.getpid(), signal.SIGUSR1)
            for t in at_s:
                loop.call_later(t, os.kill, os.getpid(), signal.SIGUSR1)
            return await asyncio.wait_for(stopper.drive(nav), 20)

    previous = signal.getsignal(signal.SIGUSR1)
    try:
        return asyncio.run(go()), lines
    finally:
        signal.signal(signal.SIGUSR1, previous)  # SignalStop leaves it ignored once it stopped a run


def test_a_signal_cancels_the_navigator_and_names_itself():
    nav = StandInNavigator()
    result, lines = _drive_with_signals(nav, [0.05])
    assert nav.stops == 1 and result.status == "cancelled" and result.message == "stopped by SIGUSR1"
    assert lines == ["SIGUSR1 received: stopping the rover (send it again to cut the wait short)"]


def test_a_second_signal_cuts_a_long_step_short_but_not_the_stop():
    nav = StandInNavigator(deaf=True, stop_s=0.3)
    t0 = time.monotonic()
    result, lines = _drive_with_signals(nav, [0.05, 0.1, 0.2])  # the third comes while it is stopping
    assert time.monotonic() - t0 < 5  # not the 30 s step
    assert nav.stops == 1 and result.status == "cancelled" and result.message == "stopped by SIGUSR1"
    assert len(lines) == 3 and "cutting" in lines[1] and "still stopping" in lines[2]


def test_a_signal_before_the_run_begins_sends_nothing():
    nav = StandInNavigator()
    result, _ = _drive_with_signals(nav, [], before=True)
    assert not nav.started and result.status == "cancelled" and "before the run began" in result.message


def test_confirm_stop_reports_a_rover_that_is_not_there():
    ok, detail = asyncio.run(confirm_stop("http://127.0.0.1:9", timeout_s=1.0, tries=2))  # discard port: refused
    assert not ok and "ConnectError" in detail
