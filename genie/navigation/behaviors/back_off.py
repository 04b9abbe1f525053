"""Back-off: reverse straight out of a stall, until far enough or out of time. It runs ahead of any
recovery (a stall can happen in the middle of one, which goes on afterwards)."""

from __future__ import annotations

import numpy as np

from genie.navigation.behaviors.base import Done, Outcome
from genie.navigation.config import StallConfig
from genie.navigation.control.commands import Command


class BackOff:
    name = "back_off"

    def __init__(self, cfg: StallConfig, now: float, odom_xy: np.ndarray) -> None:
        self.cfg = cfg
        self.until = now + cfg.backoff_s
        self.start_xy = odom_xy.copy()

    def tick(self, now: float, odom_xy: np.ndarray) -> Outcome:
        if now < self.until and float(np.hypot(*(odom_xy - self.start_xy))) < self.cfg.backoff_m:
            return Command(self.cfg.backoff_linear, 0.0, "stalled: back off")
        return Done(True)
