"""Start mission control: the API, the dashboard, live streams and the Rerun viewer (``genie serve``).

Drives the built-in simulator by default (its SDK API on a loopback port) and, with ``GENIE_ROVER_URL``
or ``--rover-url``, a real Earth Rovers SDK as well. Settings come from ``GENIE_*`` environment variables
(see backend/README.md); the flags below override the common ones.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import re
import signal
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=8080, help="port (default 8080)")
    parser.add_argument("--data-dir", help="database, recordings and token (default ./data; GENIE_DATA_DIR)")
    parser.add_argument("--rover-url", help="a real Earth Rovers SDK base URL (GENIE_ROVER_URL)")
    parser.add_argument("--no-rerun", action="store_true", help="do not serve the live Rerun web viewer")
    parser.add_argument("--open", action="store_true", help="open the dashboard in a browser once it is up")


def run(args: argparse.Namespace) -> int:
    import threading
    import webbrowser

    import uvicorn

    from backend.core.settings import Settings
    from backend.main import create_app

    if args.data_dir:
        os.environ["GENIE_DATA_DIR"] = args.data_dir
    if args.rover_url:
        os.environ["GENIE_ROVER_URL"] = args.rover_url
    if args.no_rerun:
        os.environ["GENIE_RERUN"] = "false"
    os.umask(0o077)  # the database, its WAL, recordings and the token: the operator's files only
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logging.getLogger("httpx").setLevel(logging.WARNING)  # the control loop's 10 Hz requests
    for name in ("uvicorn.access", "uvicorn.error"):
        logging.getLogger(name).addFilter(RedactToken())
    settings = Settings()
    app = create_app(settings)
    token = app.state.token
    shown = "localhost" if args.host in ("127.0.0.1", "0.0.0.0") else args.host
    url = f"http://{shown}:{args.port}/#token={token}"
    print(f"genie serve: database {settings.db_url}", flush=True)
    print(
        f"genie serve: rover: built-in simulator{' + ' + settings.rover_url if settings.rover_url else ''}", flush=True
    )
    if sys.stdout.isatty():  # a person at a terminal gets the link to click; a log file never gets the token
        print(f"genie serve: open {url}", flush=True)
    else:
        where = "GENIE_TOKEN" if settings.token else str(settings.data_dir / "token")
        print(f"genie serve: open http://{shown}:{args.port}/#token=<the token in {where}>", flush=True)
    print(f"genie serve: API docs http://{shown}:{args.port}/api/docs", flush=True)
    if args.open:
        threading.Timer(2.0, lambda: webbrowser.open(url)).start()
    from backend.core.http_protocol import server_config

    _raise_fd_limit()
    # SIGHUP (the terminal closed) ends the server as SIGTERM does: every run stops its rover first
    signal.signal(signal.SIGHUP, lambda *_: os.kill(os.getpid(), signal.SIGTERM))
    config = server_config(
        app, settings, args.host, args.port, log_level="info", ws_ping_interval=20, ws_ping_timeout=20
    )
    uvicorn.Server(config).run()
    return 0


def _raise_fd_limit() -> None:
    """Open files up to the hard limit: a low soft limit turns a burst of sockets into refused e-stops."""
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    target = hard if hard != resource.RLIM_INFINITY else max(soft, 65536)
    if soft < target:
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))


class RedactToken(logging.Filter):
    """``token=…`` in a logged URL (a tool's WebSocket ``?token=``) becomes ``token=***``."""

    pattern = re.compile(r"(token=)[^&\s\"']+")

    def filter(self, record: logging.LogRecord) -> bool:
        if record.args:
            record.args = tuple(self.pattern.sub(r"\1***", a) if isinstance(a, str) else a for a in record.args)
        if isinstance(record.msg, str):
            record.msg = self.pattern.sub(r"\1***", record.msg)
        return True
