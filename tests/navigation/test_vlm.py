"""VLM-assisted recovery against a fake OpenAI-compatible server on 127.0.0.1 (no network)."""

from __future__ import annotations

import asyncio
import json
import math
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
import pytest

from genie.navigation.vlm import VlmClient, VlmSettings, parse_advice


class FakeChat:
    """Serves POST /v1/chat/completions with a scripted reply; keeps the requests it got."""

    def __init__(self, reply: str, status: int = 200) -> None:
        self.reply, self.status, self.requests = reply, status, []
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                outer.requests.append({"path": self.path, "auth": self.headers.get("Authorization"), "body": body})
                data = json.dumps({"choices": [{"message": {"role": "assistant", "content": outer.reply}}]}).encode()
                self.send_response(outer.status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def log_message(self, *a) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}/v1"

    def __enter__(self) -> FakeChat:
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.server.shutdown()
        self.server.server_close()


def ask(server: FakeChat, branches=("heading +40° (left +)", "heading -35° (left +)")):
    async def go():
        client = VlmClient(VlmSettings(base_url=server.url, model="fake-vlm", api_key="k"))
        frames = [np.full((288, 512, 3), 90, np.uint8)] * 4
        try:
            return await client.advise(frames, "stuck at a dead end", list(branches))
        finally:
            await client.aclose()

    return asyncio.run(go())


def test_request_shape_and_constrained_answer():
    with FakeChat('{"action": "branch", "branch": 1, "reason": "the right path is open"}') as srv:
        advice = ask(srv)
    assert advice.action == "branch" and advice.branch == 1 and advice.usable
    req = srv.requests[0]
    assert req["path"] == "/v1/chat/completions" and req["auth"] == "Bearer k"
    body = req["body"]
    assert body["model"] == "fake-vlm" and body["temperature"] == 0
    parts = body["messages"][1]["content"]
    images = [p for p in parts if p["type"] == "image_url"]
    assert len(images) == 3 and images[0]["image_url"]["url"].startswith("data:image/jpeg;base64,")
    assert "Candidate branches: 0: heading +40" in parts[0]["text"]


def test_bad_answers_become_unknown_and_errors_never_raise():
    with FakeChat('{"action": "drive_into_the_lake"}') as srv:
        assert ask(srv).action == "unknown"
    with FakeChat('{"action": "branch", "branch": 7}') as srv:  # no such branch
        assert ask(srv).action == "unknown"
    with FakeChat("I would turn left here.") as srv:  # free text: one clear keyword
        assert ask(srv).action == "turn_left"
    with FakeChat("oops", status=500) as srv:
        advice = ask(srv)
        assert advice.action == "unknown" and "failed" in advice.reason
    assert parse_advice('```json\n{"action": "go_back", "reason": "dead end"}\n```').action == "go_back"
    assert parse_advice("left or right, hard to say: turn left? turn right?").action == "unknown"


def test_off_by_default(monkeypatch):
    monkeypatch.delenv("GENIE_VLM_BASE_URL", raising=False)
    s = VlmSettings.from_env()
    assert not s.enabled
    with pytest.raises(ValueError, match="off"):
        VlmClient(s)


def test_navigator_acts_on_vlm_advice():
    """A stuck navigator with a VLM configured asks it at the branch step and turns where it says."""
    from tests.navigation.fakes import Wall, make

    async def go(url: str):
        client = VlmClient(VlmSettings(base_url=url))
        nav, _rover, _ = make(model=Wall(), time_limit_s=60.0)
        nav.vlm = client
        try:
            return await nav.run()
        finally:
            await client.aclose()

    with FakeChat('{"action": "turn_right", "reason": "open to the right"}') as srv:
        r = asyncio.run(go(srv.url))
    advice = [e for e in r.events if e["event"] == "vlm_advice"]
    assert advice and advice[0]["action"] == "turn_right" and srv.requests
    chosen = [e for e in r.events if e["event"] == "branch_chosen"]
    # the branch it takes is a right turn from where it faced when it asked (yaw from its own trajectory)
    assert chosen
    t_ask = chosen[0]["t"]
    _t, _e, _n, yaw = min(r.trajectory, key=lambda p: abs(p[0] - t_ask))
    turn = (chosen[0]["heading_deg"] - math.degrees(yaw) + 180.0) % 360.0 - 180.0
    assert abs(turn + 90.0) < 15.0, (chosen[0], math.degrees(yaw))
