"""A screenshot of a recording in the Rerun web viewer, as a reviewer opens it (the blueprint applied).

    .venv/bin/python scripts/viewer_screenshot.py RUN.rrd docs/images/rerun_review.png

Serves the recording with the ``rerun`` CLI's web viewer on loopback and photographs it with Debian's
Chromium through Playwright (software WebGL: no GPU needed).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from genie.viz.rrd_contents import rerun_cli

WEB_PORT, GRPC_PORT = 9391, 9877
CHROMIUM = "/usr/bin/chromium"
#: software WebGL (SwiftShader): the viewer renders without a GPU
ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"]


def main() -> None:
    rrd, out = Path(sys.argv[1]), Path(sys.argv[2])
    viewer = subprocess.Popen(
        [rerun_cli(), "--serve-web", "--web-viewer-port", str(WEB_PORT), "--port", str(GRPC_PORT), str(rrd)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # the CLI wrapper starts the viewer as a child: end the whole group
    )
    try:
        time.sleep(5)
        from playwright.sync_api import sync_playwright

        with sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=CHROMIUM,
                args=[
                    "--no-sandbox",
                    "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader",
                    "--ignore-gpu-blocklist",
                ],
            )
            page = browser.new_page(viewport={"width": 1600, "height": 900})
            url = f"http://127.0.0.1:{WEB_PORT}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{GRPC_PORT}%2Fproxy"
            page.goto(url)
            page.wait_for_timeout(30_000)
            out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(out))
            browser.close()
    finally:
        os.killpg(viewer.pid, signal.SIGTERM)
        viewer.wait(10)
    print(out)


if __name__ == "__main__":
    main()
