"""A critically damped second-order command filter giving a signal's first two derivatives.

    x_ddot = omega^2 (u - x) - 2 omega x_dot

The inner loop needs phi_d, theta_d and their derivatives (eq. 22-23), which
eq. (19)-(20) only give as values. The filter is discretised exactly for an
input held over the step, so it is stable for any step and omega.

Sampled-data semantics: the command given to ``advance`` at t is held over
[t, t+h]. ``value`` and ``rate`` at t are continuous; the acceleration jumps
where the held command changes, and ``accel`` returns its value just before
t (with the command held over the step that ends at t), the same instant at
which a plant's acceleration output is read.
"""

from __future__ import annotations

import math


class CommandFilter:
    """One filtered channel: ``value``, ``rate`` and ``accel()`` at the current time."""

    def __init__(self, omega: float) -> None:
        self.omega = omega
        self._h = -1.0
        self.reset()

    def reset(self) -> None:
        self.value = 0.0
        self.rate = 0.0
        self.command = 0.0  # the command held over the step that ended now
        self.started = False

    def start(self, value: float) -> None:
        """Rest at ``value`` (no start-up transient from 0)."""
        self.value, self.rate, self.command, self.started = value, 0.0, value, True

    def accel(self, command: float | None = None) -> float:
        """The acceleration at t just before it (default), or just after it with ``command``
        held from t on (a feedforward for the coming step)."""
        w = self.omega
        held = self.command if command is None else command
        return w * w * (held - self.value) - 2.0 * w * self.rate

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
        self.command = command

    def get_state(self) -> list[float]:
        return [self.value, self.rate, self.command, float(self.started)]

    def set_state(self, values: list[float]) -> None:
        self.value, self.rate, self.command = (float(v) for v in values[:3])
        self.started = bool(values[3])
