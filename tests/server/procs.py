"""Real processes for the server tests: a standalone ``genie sim``, ``genie serve`` and a PostgreSQL server.

Each process runs in its own session (so a ``kill -9`` of the server leaves pytest and the simulator alone)
and logs to a file whose tail goes into the failure message when it does not come up.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Proc:
    """A child process with its log; ``kill9`` is the crash, ``stop`` the polite end."""

    name: str
    popen: subprocess.Popen
    log_path: Path
    url: str
    env: dict = field(default_factory=dict)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def log_tail(self, n: int = 40) -> str:
        try:
            lines = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return "(no log)"
        return "\n".join(lines[-n:])

    def kill9(self) -> None:
        if self.alive():
            os.kill(self.pid, signal.SIGKILL)
        self.popen.wait(timeout=10)

    def stop(self, timeout_s: float = 20.0) -> None:
        if self.alive():
            self.popen.send_signal(signal.SIGINT)
            try:
                self.popen.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.kill9()

    def wait_http(self, path: str, timeout_s: float = 60.0) -> None:
        """Poll ``url + path`` until it answers 200; fail with the log tail if the process dies or is slow."""
        deadline = time.monotonic() + timeout_s
        last = ""
        while time.monotonic() < deadline:
            if not self.alive():
                raise RuntimeError(f"{self.name} exited ({self.popen.returncode}):\n{self.log_tail()}")
            try:
                r = httpx.get(self.url + path, timeout=2.0)
                if r.status_code == 200:
                    return
                last = f"HTTP {r.status_code}"
            except httpx.HTTPError as exc:
                last = type(exc).__name__
            time.sleep(0.2)
        raise RuntimeError(f"{self.name} not up after {timeout_s:.0f} s ({last}):\n{self.log_tail()}")


def _spawn(name: str, args: list[str], log_path: Path, url: str, env: dict | None = None) -> Proc:
    full_env = {**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}
    log = log_path.open("ab")
    try:
        popen = subprocess.Popen(
            args, cwd=REPO, env=full_env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
    finally:
        log.close()
    return Proc(name, popen, log_path, url, env or {})


def scenario_without_watchdog(tmp: Path, name: str = "01_campus_loop") -> Path:
    """A copy of a bundled scenario with the SDK watchdog off: the rover keeps its last command until it is
    sent a stop, so a test can tell the server's stop from the watchdog's."""
    import yaml

    data = yaml.safe_load((REPO / "missions" / "scenarios" / f"{name}.yaml").read_text())
    data["watchdog_s"] = 0
    path = tmp / f"{name}_no_watchdog.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def start_sim(port: int, scenario: str | Path, log_path: Path) -> Proc:
    """``genie sim --port P --scenario S`` (a bundled name or a scenario file); waits until /sim/state answers."""
    args = [sys.executable, "-m", "genie.cli", "sim", "--port", str(port), "--scenario", str(scenario)]
    p = _spawn("genie sim", args, log_path, f"http://127.0.0.1:{port}")
    p.wait_http("/sim/state", timeout_s=90)
    return p


def sdk_server_env(rover_url: str, data_dir: Path, token: str) -> dict:
    """``genie serve`` settings for driving one SDK rover (as rover ``real``): no demo mission, no viewer."""
    return {
        "GENIE_ROVER_URL": rover_url,
        "GENIE_DATA_DIR": str(data_dir),
        "GENIE_TOKEN": token,
        "GENIE_RERUN": "false",
        "GENIE_DEMO_MISSION": "",
    }


def start_server(port: int, log_path: Path, env: dict) -> Proc:
    """``genie serve --port P`` with ``GENIE_*`` settings from ``env``; waits until /api/health answers."""
    args = [sys.executable, "-m", "genie.cli", "serve", "--port", str(port)]
    p = _spawn("genie serve", args, log_path, f"http://127.0.0.1:{port}", env)
    p.wait_http("/api/health", timeout_s=90)
    return p


def wait_for(cond, timeout_s: float, what: str, interval_s: float = 0.2):  # type: ignore[no-untyped-def]
    """Poll ``cond()`` until it returns something truthy (returned); AssertionError naming ``what`` on timeout."""
    deadline = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < deadline:
        last = cond()
        if last:
            return last
        time.sleep(interval_s)
    raise AssertionError(f"timed out after {timeout_s:.0f} s waiting for {what} (last: {last!r})")


# -- PostgreSQL -------------------------------------------------------------------------------------------


def postgres_bindir() -> Path | None:
    """The newest ``/usr/lib/postgresql/<v>/bin`` holding initdb and pg_ctl (Debian's layout), or $PATH's."""
    cands = sorted(Path("/usr/lib/postgresql").glob("*/bin"), key=lambda p: _version(p.parent.name), reverse=True)
    for d in cands:
        if (d / "initdb").is_file() and (d / "pg_ctl").is_file() and (d / "postgres").is_file():
            return d
    initdb = shutil.which("initdb")
    if initdb and shutil.which("pg_ctl"):
        return Path(initdb).resolve().parent
    return None


def _version(s: str) -> float:
    try:
        return float(s)
    except ValueError:
        return 0.0


@dataclass
class Postgres:
    bindir: Path
    root: Path
    port: int
    as_user: list[str]  #: ``runuser -u postgres --`` when we are root (initdb refuses root), else []

    @property
    def data(self) -> Path:
        return self.root / "data"

    def url(self, db: str) -> str:
        return f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/{db}"

    def _run(self, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
        return subprocess.run(
            [*self.as_user, *args], capture_output=True, text=True, timeout=timeout, cwd=self.root, check=False
        )

    def start(self) -> None:
        r = self._run(
            str(self.bindir / "initdb"), "-D", str(self.data), "-U", "postgres", "-A", "trust", "-E", "UTF8",
            "--no-sync", "--no-instructions",
        )  # fmt: skip
        if r.returncode != 0:
            raise RuntimeError(f"initdb failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
        opts = f"-c listen_addresses=127.0.0.1 -p {self.port} -k {self.root} -c fsync=off -c full_page_writes=off"
        r = self._run(
            str(self.bindir / "pg_ctl"), "-D", str(self.data), "-l", str(self.root / "server.log"), "-o", opts,
            "-w", "-t", "60", "start",
        )  # fmt: skip
        if r.returncode != 0:
            log = (self.root / "server.log").read_text(errors="replace") if (self.root / "server.log").exists() else ""
            raise RuntimeError(f"pg_ctl start failed ({r.returncode}):\n{r.stdout}\n{r.stderr}\n{log[-3000:]}")

    def stop(self) -> None:
        with contextlib.suppress(Exception):
            self._run(str(self.bindir / "pg_ctl"), "-D", str(self.data), "-m", "immediate", "-w", "stop")
        shutil.rmtree(self.root, ignore_errors=True)

    def sql(self, statement: str, db: str = "postgres") -> None:
        """One statement in autocommit (CREATE / DROP DATABASE cannot run in a transaction)."""
        import psycopg

        with psycopg.connect(f"host=127.0.0.1 port={self.port} user=postgres dbname={db}", autocommit=True) as c:
            c.execute(statement)


def postgres_unavailable() -> str | None:
    """Why a PostgreSQL server cannot be started here, or None."""
    if postgres_bindir() is None:
        return (
            "PostgreSQL server binaries not found (/usr/lib/postgresql/*/bin/initdb); "
            "install them with: apt-get install -y --no-install-recommends postgresql"
        )
    if os.geteuid() == 0:
        if shutil.which("runuser") is None:
            return "running as root and runuser is missing (initdb refuses root)"
        try:
            import pwd

            pwd.getpwnam("postgres")
        except KeyError:
            return "running as root and there is no 'postgres' user to run initdb as"
    return None


def start_postgres() -> Postgres:
    """initdb + pg_ctl start in a fresh temp dir (trust auth, 127.0.0.1 on a free port, socket in the dir)."""
    bindir = postgres_bindir()
    assert bindir is not None
    root = Path(tempfile.mkdtemp(prefix="genie-pg-"))
    as_user: list[str] = []
    if os.geteuid() == 0:
        import pwd

        pw = pwd.getpwnam("postgres")
        os.chown(root, pw.pw_uid, pw.pw_gid)
        as_user = ["runuser", "-u", "postgres", "--"]
    pg = Postgres(bindir, root, free_port(), as_user)
    try:
        pg.start()
    except BaseException:
        pg.stop()
        raise
    return pg
