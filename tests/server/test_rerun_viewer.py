"""The Rerun web viewer's links: live, one recording, several recordings side by side."""

from __future__ import annotations

from backend.services.rerun_viewer import RerunViewer


def test_two_recordings_open_together_in_the_web_viewer():
    viewer = RerunViewer(web_port=9090)
    assert viewer.files_url("host", ["http://host/a.rrd"]) is None  # not started: no link
    viewer.grpc_url = "rerun+http://127.0.0.1:9876/proxy"  # as after start(): the link, not the process, is tested
    url = viewer.files_url("host", ["http://host/api/runs/1/recording", "http://host/api/runs/2/recording"])
    assert url is not None and url.startswith("http://host:9090/?") and url.count("url=") == 2
    assert "runs%2F2%2Frecording" in url
    assert viewer.file_url("host", "http://host/x.rrd") == "http://host:9090/?url=http%3A%2F%2Fhost%2Fx.rrd"
