"""The live Rerun viewer: rerun-sdk's own gRPC server and web viewer, served from this machine, offline.

Every run's recording stream writes its ``.rrd`` file and, while the viewer is up, also streams to the
gRPC server, so the viewer shows the active run live; a finished run's ``.rrd`` opens in the same viewer
by URL (``?url=<the API's recording download>``).
"""

from __future__ import annotations

import logging
from urllib.parse import quote

log = logging.getLogger(__name__)


class RerunViewer:
    def __init__(self, web_port: int = 9090, grpc_port: int = 9876, memory_limit: str = "512MiB") -> None:
        self.web_port, self.grpc_port, self.memory_limit = web_port, grpc_port, memory_limit
        self.grpc_url: str | None = None
        self.error: str | None = None

    def start(self) -> bool:
        try:
            import rerun as rr

            rr.init("genie_mission_control")
            self.grpc_url = rr.serve_grpc(grpc_port=self.grpc_port, server_memory_limit=self.memory_limit)
            rr.serve_web_viewer(web_port=self.web_port, open_browser=False, connect_to=self.grpc_url)
            log.info("Rerun web viewer on port %d (gRPC %s)", self.web_port, self.grpc_url)
            return True
        except Exception as exc:  # a busy port or no rerun-sdk must not stop mission control
            self.error = f"{type(exc).__name__}: {exc}"
            self.grpc_url = None
            log.warning("Rerun viewer not started: %s", self.error)
            return False

    @property
    def running(self) -> bool:
        return self.grpc_url is not None

    def web_url(self, host: str) -> str | None:
        if not self.running:
            return None
        return f"http://{host}:{self.web_port}/"

    def live_url(self, host: str) -> str | None:
        if not self.running:
            return None
        grpc = self.grpc_url.replace("127.0.0.1", host).replace("localhost", host)  # type: ignore[union-attr]
        return f"http://{host}:{self.web_port}/?url={quote(grpc, safe='')}"

    def file_url(self, host: str, rrd_url: str) -> str | None:
        return self.files_url(host, [rrd_url])

    def files_url(self, host: str, rrd_urls: list[str]) -> str | None:
        """The web viewer with these recordings loaded side by side (runs of one mission share a blueprint)."""
        if not self.running or not rrd_urls:
            return None
        query = "&".join(f"url={quote(u, safe='')}" for u in rrd_urls)
        return f"http://{host}:{self.web_port}/?{query}"
