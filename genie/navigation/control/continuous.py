"""Continuous control: pure pursuit on the latest path, speed limited by the free distance ahead, by the
path curvature and by the age of the frame the path came from (latency)."""

from __future__ import annotations

import numpy as np

from genie.navigation.control.commands import (
    Command,
    ControlConfig,
    bearing_of,
    lookahead_point,
    remaining_length,
    turn_command,
    twist_to_command,
)


class ContinuousController:
    """Pure pursuit on the latest path, slowed by obstacles ahead, curvature and frame latency."""

    def __init__(self, cfg: ControlConfig) -> None:
        self.cfg = cfg

    def command(self, path_robot: np.ndarray | None, free_m: float, frame_age_s: float) -> Command:
        cfg = self.cfg
        target = lookahead_point(path_robot, cfg.lookahead_m) if path_robot is not None else None
        if target is None or remaining_length(path_robot) < 0.3:
            return Command(0.0, 0.0, "end of path")
        b = bearing_of(float(target[0]), float(target[1]))
        if abs(b) > cfg.turn_in_place_rad:
            return turn_command(b, cfg, "turn toward path")
        ld2 = float(target[0] ** 2 + target[1] ** 2)
        curvature = 2.0 * (-float(target[0])) / max(ld2, 1e-6)  # + = left
        v = min(cfg.max_linear * cfg.nominal_speed_mps, cfg.cruise_speed_mps)
        v *= float(np.clip(free_m / cfg.slow_distance_m, 0.0, 1.0))
        v *= 1.0 / (1.0 + max(frame_age_s, 0.0) / cfg.latency_slowdown_s)
        v /= 1.0 + 1.5 * abs(curvature)
        v_min = cfg.min_linear * cfg.nominal_speed_mps
        if free_m < 0.4:
            return Command(0.0, 0.0, "blocked ahead")
        v = max(v, v_min)
        return twist_to_command(v, v * curvature, cfg, "pursuit")
