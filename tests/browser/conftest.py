"""Browser tests: a real ``genie serve`` subprocess and Debian's Chromium driven by Playwright.

Chromium is Debian's package (``apt-get install chromium``), never a Playwright download; the tests skip
with the reason when it (or the playwright package) is missing.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = Path(os.environ.get("GENIE_CHROMIUM", "/usr/bin/chromium"))
TOKEN = "testtoken"
SCREENSHOTS = REPO / "out" / "screenshots"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
]
#: generous: the 2-core machine runs the simulator, the navigator and the browser at once
SERVER_START_S = 180.0
UI_TIMEOUT_MS = 60_000


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Server:
    base_url: str
    token: str
    data_dir: Path
    log_path: Path
    proc: subprocess.Popen | None

    def client(self, token: str | None = TOKEN) -> httpx.Client:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        return httpx.Client(base_url=self.base_url, headers=headers, timeout=30.0)

    def log_tail(self, n: int = 60) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return "(no server log)"

    def stop_active_runs(self) -> None:
        """Leave the rover free for the next test (each test starts its own run)."""
        with contextlib.suppress(httpx.HTTPError), self.client() as c:
            for run in c.get("/api/runs").json():
                if run.get("active"):
                    c.post(f"/api/runs/{run['id']}/stop")
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline and any(r.get("active") for r in c.get("/api/runs").json()):
                time.sleep(0.5)


def _genie_command() -> list[str]:
    exe = Path(sys.executable).parent / "genie"
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "genie.cli"]


@pytest.fixture(scope="session")
def chromium_path() -> Path:
    if not CHROMIUM.exists():
        pytest.skip(f"Chromium not found at {CHROMIUM}: install Debian's package (apt-get install -y chromium)")
    pytest.importorskip("playwright.sync_api", reason="the playwright Python package is not installed")
    return CHROMIUM


@pytest.fixture(scope="module")
def server(chromium_path: Path, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    tmp = tmp_path_factory.mktemp("genie-serve")
    existing = os.environ.get("GENIE_BROWSER_TEST_URL")
    if existing:  # debugging: a server you started yourself (with GENIE_TOKEN=testtoken)
        yield Server(existing.rstrip("/"), TOKEN, tmp, tmp / "server.log", None)
        return
    port = _free_port()
    env = {
        **os.environ,
        "GENIE_DATA_DIR": str(tmp),
        "GENIE_DATABASE_URL": f"sqlite:///{tmp}/genie.db",
        "GENIE_TOKEN": TOKEN,
        "GENIE_DEMO_MISSION": "",
        "GENIE_RERUN": "false",
        "PYTHONUNBUFFERED": "1",
    }
    log_path = tmp / "server.log"
    log = log_path.open("wb")
    proc = subprocess.Popen(
        [*_genie_command(), "serve", "--host", "127.0.0.1", "--port", str(port)],
        cwd=REPO,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    srv = Server(f"http://127.0.0.1:{port}", TOKEN, tmp, log_path, proc)
    deadline = time.monotonic() + SERVER_START_S
    try:
        while True:
            if proc.poll() is not None:
                pytest.fail(f"genie serve exited with {proc.returncode}:\n{srv.log_tail()}")
            try:
                if httpx.get(f"{srv.base_url}/api/health", timeout=2.0).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline:
                pytest.fail(f"genie serve did not answer /api/health in {SERVER_START_S:.0f} s:\n{srv.log_tail()}")
            time.sleep(0.5)
        yield srv
    finally:
        if proc.poll() is None:
            srv.stop_active_runs()
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)
        log.close()


@pytest.fixture(scope="module")
def playwright_instance(chromium_path: Path):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        yield p


@pytest.fixture
def browser(playwright_instance, chromium_path: Path, tmp_path: Path):
    """A fresh Chromium profile per test (its own localStorage), 1366×768 like the operators' laptops."""
    profile = tmp_path / "chromium-profile"
    ctx = playwright_instance.chromium.launch_persistent_context(
        str(profile),
        executable_path=str(chromium_path),
        headless=True,
        args=CHROMIUM_ARGS,
        viewport={"width": 1366, "height": 768},
        accept_downloads=True,
    )
    ctx.set_default_timeout(UI_TIMEOUT_MS)
    try:
        yield ctx
    finally:
        ctx.close()
        shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture
def page(browser, server: Server):
    """A page whose console errors and uncaught exceptions are collected (``page.js_errors``)."""
    pg = browser.pages[0] if browser.pages else browser.new_page()
    errors: list[str] = []
    pg.on("pageerror", lambda exc: errors.append(f"pageerror: {exc}"))
    pg.js_errors = errors
    yield pg
    server.stop_active_runs()


def screenshot(page, name: str) -> Path:
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOTS / f"{name}.png"
    page.screenshot(path=str(path))
    return path
