"""The command-response model: loop delay and turn rate measured from commands and gyro readings, and
the heading loop closed over a laggy link with and without the predicted pending turn."""

from __future__ import annotations

import math
from dataclasses import replace

from genie.geometry.geo import wrap_pi
from genie.navigation.control.commands import ControlConfig, turn_command
from genie.navigation.turn_response import CommandResponse, ResponseConfig


class DelayedTurner:
    """A robot's yaw behind a link: a command acts one latency after it is sent (with a finite yaw
    acceleration), and telemetry shows the yaw and turn rate one latency after they happened."""

    def __init__(self, latency_s: float, rate_per_unit: float, yaw_accel: float = 7.0) -> None:
        self.latency, self.rate, self.accel = latency_s, rate_per_unit, yaw_accel
        self.arrivals: list[tuple[float, float]] = [(-math.inf, 0.0)]  #: (acts from, angular)
        self.history: list[tuple[float, float, float]] = [(0.0, 0.0, 0.0)]  #: (t, yaw, rate)
        self.yaw = self.w = 0.0

    def send(self, t: float, angular: float) -> None:
        self.arrivals.append((t + self.latency, angular))

    def step(self, t: float, dt: float) -> None:
        angular = [a for ts, a in self.arrivals if ts <= t][-1]
        target = angular * self.rate
        self.w += max(-self.accel * dt, min(self.accel * dt, target - self.w))
        self.yaw += self.w * dt
        self.history.append((t + dt, self.yaw, self.w))

    def seen(self, t: float) -> tuple[float, float]:
        """(yaw, rate) as a telemetry message arriving at ``t`` shows them."""
        old = [h for h in self.history if h[0] <= t - self.latency]
        _, yaw, w = old[-1] if old else self.history[0]
        return yaw, w


SETTLED_RAD = math.radians(4.0)  #: the turner stops commanding within this of the target


def _turn_sequence(
    targets_deg: list[float], latency_s: float, rate: float, enabled: bool
) -> tuple[CommandResponse, list[list[float]]]:
    """Turn to each target in turn (6 s each) with the navigator's turn command at 10 Hz, telemetry
    polled every 0.2 s; returns the response model and, per target, the true yaw error over time."""
    plant = DelayedTurner(latency_s, rate)
    resp = CommandResponse(1.4, ResponseConfig(enabled=enabled))
    cfg = ControlConfig()
    dt, t = 0.02, 0.0
    seen_yaw, seen_w = 0.0, 0.0
    errors: list[list[float]] = []
    for target_deg in targets_deg:
        target = math.radians(target_deg)
        errs: list[float] = []
        for k in range(300):  # 6 s
            if k % 10 == 0:  # telemetry poll
                seen_yaw, seen_w = plant.seen(t)
                resp.observe(t, seen_w)
            if k % 5 == 0:  # a command
                b = float(wrap_pi(target - (seen_yaw + resp.pending_yaw(t))))
                ctl = replace(cfg, nominal_yaw_rate_rps=resp.yaw_rate_per_unit)
                angular = turn_command(b, ctl).angular if abs(b) > SETTLED_RAD else 0.0
                resp.sent(t, angular)
                plant.send(t, angular)
            plant.step(t, dt)
            t += dt
            errs.append(math.degrees(float(wrap_pi(plant.yaw - target))))
        errors.append(errs)
    return resp, errors


def test_delay_and_turn_rate_are_measured_from_the_commands_and_the_gyro():
    # a Mini behind a 0.35 s link each way: 0.7 s loop, 2.0 rad/s per unit where 1.4 is assumed
    resp, _ = _turn_sequence([90.0, 0.0, 90.0, 0.0, 90.0], 0.35, 2.0, enabled=True)
    assert 0.6 <= resp.delay_s <= 0.9, resp.delay_s
    assert abs(resp.yaw_rate_per_unit - 2.0) < 0.2, resp.yaw_rate_per_unit


def test_the_predicted_pending_turn_stops_the_swing_over_a_laggy_link():
    targets = [90.0, 0.0, 90.0, 0.0, 90.0]
    _, with_pred = _turn_sequence(targets, 0.35, 2.0, enabled=True)
    _, without = _turn_sequence(targets, 0.35, 2.0, enabled=False)

    def overshoot(errs: list[float], sign: float) -> float:  # past the target, in the turn's direction
        return max(0.0, max(sign * e for e in errs))

    last_pred, last_plain = with_pred[-1], without[-1]  # 0° → 90°: the error starts at -90°
    assert overshoot(last_pred, 1.0) < 12.0, overshoot(last_pred, 1.0)
    assert abs(last_pred[-1]) < 8.0  # settled within the alignment tolerance
    # closed on the old heading alone, the same loop swings far past the target and is still off at 6 s
    assert overshoot(last_plain, 1.0) > 30.0, overshoot(last_plain, 1.0)
    assert max(abs(e) for e in last_plain[-50:]) > 8.0


def test_a_blocked_turn_does_not_teach_a_zero_turn_rate():
    resp = CommandResponse(1.4)
    t = 0.0
    resp.sent(t, 0.8)
    for _ in range(30):  # the gyro reads nothing: the robot is wedged
        t += 0.1
        resp.sent(t, 0.8)
        resp.observe(t, 0.0)
    assert resp.yaw_rate_per_unit == 1.4
    assert resp.delay_s == ResponseConfig().default_delay_s  # the step was never answered


def test_pending_turn_integrates_the_commands_of_the_last_loop_delay():
    resp = CommandResponse(1.4, ResponseConfig(default_delay_s=0.5))
    resp.sent(0.0, 0.0)
    resp.sent(1.0, 0.5)  # half turn rate from t = 1.0
    resp.sent(1.2, -0.5)
    # at t = 1.3 the window [0.8, 1.3] holds 0.2 s of +0.5, 0.1 s of -0.5 (and 0.2 s of nothing)
    assert math.isclose(resp.pending_yaw(1.3), 1.4 * (0.5 * 0.2 - 0.5 * 0.1), abs_tol=1e-9)
    assert resp.pending_yaw(5.0) == -0.5 * 1.4 * 0.5  # a command held all through the window
    assert CommandResponse(1.4, ResponseConfig(enabled=False)).pending_yaw(1.0) == 0.0
