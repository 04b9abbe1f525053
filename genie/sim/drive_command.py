"""The drive command: what a ``POST /control`` body must hold and the command it becomes.

The checks and their 400 messages are the SDK's; out-of-range speeds are clamped as the SDK does
unless the scenario asks for ``strict_control``, which rejects them instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from genie.sim.mission import SdkError


@dataclass
class DriveCommand:
    linear: float = 0.0
    angular: float = 0.0
    lamp: int = 0

    @property
    def moving(self) -> bool:
        return self.linear != 0.0 or self.angular != 0.0


def parse_control(body: Any, current_lamp: int, strict: bool) -> DriveCommand:
    """The command in a /control body; the lamp stays as it is when the body leaves it out."""
    cmd = body.get("command") if isinstance(body, dict) else None
    if not cmd:
        raise SdkError(400, "Command not provided")
    if not isinstance(cmd, dict):
        raise SdkError(400, "Invalid command: expected an object with linear, angular and lamp")
    values = {}
    for key in ("linear", "angular"):
        v = cmd.get(key, 0.0)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise SdkError(400, f"Invalid command: {key} must be a number in [-1, 1], got {v!r}")
        if abs(v) > 1.0:
            if strict:
                raise SdkError(400, f"Invalid command: {key} must be within [-1, 1], got {v!r}")
            v = max(-1.0, min(1.0, float(v)))
        values[key] = float(v)
    lamp = cmd.get("lamp", current_lamp)
    if isinstance(lamp, str) or lamp not in (0, 1):
        raise SdkError(400, f"Invalid command: lamp must be 0 or 1, got {lamp!r}")
    return DriveCommand(values["linear"], values["angular"], int(lamp))
