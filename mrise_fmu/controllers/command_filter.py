"""A critically damped second-order command filter giving a signal's first two derivatives.

    x_ddot = omega^2 (u - x) - 2 omega x_dot

The inner loop needs phi_d, theta_d and their derivatives (eq. 22-23), which
eq. (19)-(20) only give as values. The filter is discretised exactly for an
input held over the step, so it is stable for any step and omega.
"""

from __future__ import annotations

import math


class CommandFilter:
    """One filtered channel: ``value``, ``rate``, ``accel`` at the current time."""

    def __init__(self, omega: float) -> None:
        self.omega = omega
        self._h = -1.0
        self.reset()

    def reset(self) -> None:
        self.value = 0.0
        self.rate = 0.0
        self.started = False

    def accel(self, command: float) -> float:
        w = self.omega
        return w * w * (command - self.value) - 2.0 * w * self.rate

    def advance(self, command: float, h: float) -> None:
        """Move the filter state from t to t + h with ``command`` held."""
        if h != self._h:
            self._h = h
            self._decay = math.exp(-self.omega * h)
        w, E = self.omega, self._decay
        ex, v = self.value - command, self.rate
        k = (v + w * ex) * h
        self.value = command + (ex + k) * E
        self.rate = (v - w * k) * E

    def get_state(self) -> list[float]:
        return [self.value, self.rate, float(self.started)]

    def set_state(self, values: list[float]) -> None:
        self.value, self.rate, self.started = float(values[0]), float(values[1]), bool(values[2])
