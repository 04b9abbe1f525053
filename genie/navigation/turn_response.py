"""How the rover answers turn commands, measured while driving: the loop delay and the turn rate per unit
of ``angular``, and from them the turn still to come from commands already sent.

Why: over a 4G link a command reaches the robot one latency after it is sent and the telemetry that
shows its effect comes back one latency after that, so the heading the navigator sees is 0.3–1 s old.
A heading loop closed on that old heading overshoots by the turn made in the meantime (a Mini turning
at 90°/s behind a 0.8 s loop swings ±60° round the goal and never drives). The cure is the Smith
predictor's: add to the measured heading the turn that the commands sent within the last loop delay
will still make. Neither the delay nor the turn rate is published (the SDK gives neither; the robots'
rates differ), so both are measured: the delay as the time from a step in the command to the gyro's
answer, the rate as the gyro's reading per unit of a steady turn command.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class ResponseConfig:
    enabled: bool = True
    default_delay_s: float = 0.3  #: until a command step has been answered
    max_delay_s: float = 1.5  #: an answer later than this is no answer (the command was lost)
    step_angular: float = 0.3  #: a change of ``angular`` at least this large measures the delay
    delay_samples: int = 9  #: the delay is the median of this many recent measurements
    steady_s: float = 0.4  #: a turn command held this long (at the robot) measures the turn rate
    min_angular: float = 0.2
    rate_smoothing: float = 0.2  #: weight of a new turn-rate measurement
    #: measured rates outside this share of the nominal one are not believed (a blocked turn reads 0)
    rate_bounds: tuple[float, float] = (0.4, 2.5)


class CommandResponse:
    """Feed it every command sent (:meth:`sent`) and every new measured turn rate (:meth:`observe`), both
    stamped with the navigator's clock; read :attr:`delay_s`, :attr:`yaw_rate_per_unit` and
    :meth:`pending_yaw`."""

    def __init__(self, nominal_yaw_rate_rps: float, config: ResponseConfig | None = None) -> None:
        self.cfg = config or ResponseConfig()
        self.nominal = float(nominal_yaw_rate_rps)
        self.yaw_rate_per_unit = self.nominal
        self._commands: deque[tuple[float, float]] = deque(maxlen=400)  #: (sent at, angular)
        self._delays: deque[float] = deque(maxlen=self.cfg.delay_samples)
        self._probe: tuple[float, float, float] | None = None  #: (sent at, angular before, angular after)
        self._last_seen = -math.inf

    @property
    def delay_s(self) -> float:
        """Command sent → its effect seen in telemetry (median of recent measurements)."""
        if not self._delays:
            return self.cfg.default_delay_s
        return float(sorted(self._delays)[len(self._delays) // 2])

    def sent(self, t: float, angular: float) -> None:
        before = self._commands[-1][1] if self._commands else 0.0
        if abs(angular - before) >= self.cfg.step_angular:
            self._probe = (t, before, float(angular))
        if not self._commands or self._commands[-1][1] != angular:
            self._commands.append((t, float(angular)))

    def angular_at(self, t: float) -> float:
        """The command the navigator had sent last at time ``t``."""
        a = 0.0
        for ts, ang in self._commands:
            if ts > t:
                break
            a = ang
        return a

    def observe(self, t: float, yaw_rate: float) -> None:
        """A new measured turn rate (rad/s, + = left), arrived at ``t``."""
        c = self.cfg
        if self._probe is not None:
            t0, a0, a1 = self._probe
            if t - t0 > c.max_delay_s:
                self._probe = None
            else:
                w0, w1 = a0 * self.yaw_rate_per_unit, a1 * self.yaw_rate_per_unit
                if (yaw_rate - w0) * math.copysign(1.0, w1 - w0) >= 0.5 * abs(w1 - w0):
                    # the answer arrived between the last look and this one: take the middle (polling
                    # every 0.2 s would otherwise add 0.1 s on average to every measurement)
                    self._delays.append(0.5 * (max(self._last_seen, t0) + t) - t0)
                    self._probe = None
        self._last_seen = t
        # the command acting at the robot when this was measured, held a while (every entry is a change)
        at = t - self.delay_s
        a = self.angular_at(at)
        if abs(a) < c.min_angular or any(at - c.steady_s < ts <= at for ts, _ in self._commands):
            return
        ratio = yaw_rate / a
        lo, hi = c.rate_bounds
        if lo * self.nominal <= ratio <= hi * self.nominal:
            self.yaw_rate_per_unit += c.rate_smoothing * (ratio - self.yaw_rate_per_unit)

    def pending_yaw(self, t: float) -> float:
        """The turn (rad) the commands sent in the last loop delay will still make after what telemetry
        shows now: the ∫ of the commanded rate over ``[t - delay, t]``."""
        if not self.cfg.enabled or not self._commands:
            return 0.0
        start = t - self.delay_s
        total, a, since = 0.0, self.angular_at(start), start
        for ts, ang in self._commands:
            if ts <= start:
                continue
            if ts > t:
                break
            total += a * (ts - since)
            a, since = ang, ts
        total += a * (t - since)
        return total * self.yaw_rate_per_unit
