"""Ground-truth traversability from the simulator (``/sim/groundtruth``): perfect perception in evaluation.

A real run never has this; results with it are reported apart from the real perception's. It should be the
upper bound of the navigator's score; on the bundled suite it is not yet (docs/evaluation.md).
"""

from __future__ import annotations

import base64

import cv2
import httpx
import numpy as np

from genie.rover.base import Frame


class GroundTruthModel:
    """``apredict(frame)`` → the simulator's label mask of the frame ``/v2/front`` serves now, in [0, 1]."""

    def __init__(self, base_url: str) -> None:
        self.http = httpx.AsyncClient(base_url=base_url.rstrip("/"), timeout=httpx.Timeout(30.0))

    async def apredict(self, frame: Frame) -> np.ndarray:
        r = await self.http.get("/sim/groundtruth", params={"camera": frame.camera})
        if r.status_code != 200:
            return np.zeros(frame.image.shape[:2], np.float32)
        png = base64.b64decode(r.json()["mask_png"])
        mask = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_GRAYSCALE)
        if mask.shape != frame.image.shape[:2]:
            mask = cv2.resize(mask, (frame.image.shape[1], frame.image.shape[0]), interpolation=cv2.INTER_NEAREST)
        return (mask.astype(np.float32) / 255.0).clip(0, 1)

    def predict(self, rgb: np.ndarray) -> np.ndarray:  # pragma: no cover - protocol shape only
        raise RuntimeError("GroundTruthModel needs the frame's timing: the navigator calls apredict()")

    async def aclose(self) -> None:
        await self.http.aclose()
