"""VLM-assisted recovery (the paper's): ask a vision-language model which way leads back to a route.

Talks to any OpenAI-compatible chat-completions API (base URL, model and key from settings; **off by
default**: nothing leaves the machine unless ``GENIE_VLM_BASE_URL`` is set). The answer is constrained:
the prompt asks for one JSON object with an action from a fixed list, and :func:`parse_advice` accepts
nothing else (free text falls back to keyword matching, anything unclear is ``unknown``), so a chatty or
wrong model can at worst waste one recovery attempt, never command the robot directly.
"""

from __future__ import annotations

import base64
import json
import os
import re
from dataclasses import dataclass
from typing import Protocol

import cv2
import httpx
import numpy as np

ACTIONS = ("turn_left", "turn_right", "forward", "go_back", "branch", "unknown")

SYSTEM_PROMPT = (
    "You help a small sidewalk delivery robot that is stuck. You see its most recent front-camera frames "
    "(oldest first). Decide how it can get back onto a drivable path toward its goal. Answer with ONE JSON "
    'object and nothing else: {"action": one of "turn_left", "turn_right", "forward", "go_back", "branch", '
    '"branch": index of the candidate branch or null, "reason": short text}.'
)


@dataclass(frozen=True)
class VlmSettings:
    base_url: str | None = None  #: e.g. http://localhost:8001/v1 ; None = VLM recovery off
    model: str = "gpt-4o-mini"
    api_key: str | None = None
    timeout_s: float = 20.0
    max_frames: int = 3
    image_width: int = 512

    @property
    def enabled(self) -> bool:
        return bool(self.base_url)

    @classmethod
    def from_env(cls) -> VlmSettings:
        return cls(
            base_url=os.environ.get("GENIE_VLM_BASE_URL") or None,
            model=os.environ.get("GENIE_VLM_MODEL", "gpt-4o-mini"),
            api_key=os.environ.get("GENIE_VLM_API_KEY") or None,
        )


@dataclass(frozen=True)
class VlmAdvice:
    action: str
    branch: int | None = None
    reason: str = ""
    raw: str = ""

    @property
    def usable(self) -> bool:
        return self.action != "unknown"


class VlmAdvisor(Protocol):
    """What the branch behaviour asks when it is stuck (:class:`VlmClient`, or a test's fake)."""

    async def advise(
        self, frames: list[np.ndarray], situation: str, branches: list[str] | None = None
    ) -> VlmAdvice: ...


def parse_advice(text: str, n_branches: int = 0) -> VlmAdvice:
    """The model's reply → a constrained advice; anything outside the contract becomes ``unknown``."""
    raw = text or ""
    m = re.search(r"\{.*\}", raw, re.S)
    if m:
        try:
            obj = json.loads(m.group(0))
        except ValueError:
            obj = None
        if isinstance(obj, dict):
            action = str(obj.get("action", "")).strip().lower()
            branch = obj.get("branch")
            if not isinstance(branch, int) or isinstance(branch, bool) or not 0 <= branch < n_branches:
                branch = None
            if action == "branch" and branch is None:
                action = "unknown"
            if action in ACTIONS:
                return VlmAdvice(action, branch, str(obj.get("reason", ""))[:200], raw)
            return VlmAdvice("unknown", None, f"action {action!r} is not allowed", raw)
    low = raw.lower()
    hits = [a for a, words in _KEYWORDS.items() if any(w in low for w in words)]
    if len(hits) == 1:
        return VlmAdvice(hits[0], None, "keyword match", raw)
    return VlmAdvice("unknown", None, "no usable answer", raw)


_KEYWORDS = {
    "turn_left": ("turn left", "turn_left"),
    "turn_right": ("turn right", "turn_right"),
    "go_back": ("go back", "go_back", "reverse", "turn around"),
}


def _jpeg_data_url(rgb: np.ndarray, width: int) -> str:
    h, w = rgb.shape[:2]
    if w > width:
        rgb = cv2.resize(rgb, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 80])
    if not ok:
        raise ValueError("could not encode a frame as JPEG")
    return "data:image/jpeg;base64," + base64.b64encode(buf.tobytes()).decode("ascii")


class VlmClient:
    """Async client for the recovery question; errors come back as ``unknown`` advice (never raise)."""

    def __init__(self, settings: VlmSettings, client: httpx.AsyncClient | None = None) -> None:
        if not settings.enabled:
            raise ValueError("VLM recovery is off: set GENIE_VLM_BASE_URL (an OpenAI-compatible /v1 URL)")
        self.settings = settings
        self._own = client is None
        self.http = client or httpx.AsyncClient(timeout=httpx.Timeout(settings.timeout_s))
        self.calls = 0

    async def aclose(self) -> None:
        if self._own:
            await self.http.aclose()

    async def advise(self, frames: list[np.ndarray], situation: str, branches: list[str] | None = None) -> VlmAdvice:
        s = self.settings
        branches = branches or []
        text = situation
        if branches:
            text += "\nCandidate branches: " + "; ".join(f"{i}: {b}" for i, b in enumerate(branches))
        content: list[dict] = [{"type": "text", "text": text}]
        for f in frames[-s.max_frames :]:
            content.append({"type": "image_url", "image_url": {"url": _jpeg_data_url(f, s.image_width)}})
        body = {
            "model": s.model,
            "messages": [{"role": "system", "content": SYSTEM_PROMPT}, {"role": "user", "content": content}],
            "temperature": 0,
            "max_tokens": 120,
        }
        headers = {"Authorization": f"Bearer {s.api_key}"} if s.api_key else {}
        url = s.base_url.rstrip("/") + "/chat/completions"
        self.calls += 1
        try:
            r = await self.http.post(url, json=body, headers=headers)
            r.raise_for_status()
            reply = r.json()["choices"][0]["message"]["content"]
        except (httpx.HTTPError, KeyError, IndexError, TypeError, ValueError) as exc:
            return VlmAdvice("unknown", None, f"VLM request failed: {type(exc).__name__}: {exc}"[:200])
        if isinstance(reply, list):  # some servers return content parts
            reply = " ".join(str(p.get("text", "")) for p in reply if isinstance(p, dict))
        return parse_advice(str(reply), len(branches))
