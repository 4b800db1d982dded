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

from ..kernels import cascade as kernel


class CommandFilter:
    """One filtered channel: ``value``, ``rate`` and ``accel()`` at the current time."""

    def __init__(self, omega: float) -> None:
        self.omega = omega
        self._h = -1.0
        self.reset()

    def reset(self) -> None:
        self.state: tuple[float, ...] = kernel.FILTER_STATE

    value = property(lambda self: self.state[0])
    rate = property(lambda self: self.state[1])
    command = property(lambda self: self.state[2], doc="held over the step that ended now")
    started = property(lambda self: self.state[3] != 0.0)

    def start(self, value: float) -> None:
        """Rest at ``value`` (no start-up transient from 0)."""
        self.state = kernel.filter_start(value)

    def accel(self, command: float | None = None) -> float:
        """The acceleration at t just before it (default), or just after it with ``command``
        held from t on (a feedforward for the coming step)."""
        if command is None:
            return kernel.filter_accel(self.state, self.omega)
        return kernel.filter_accel_at(self.state, command, self.omega)

    def decay(self, h: float) -> float:
        """exp(-omega h), kept for the last h (the step rarely changes)."""
        if h != self._h:
            self._h, self._decay = h, kernel.filter_decay(self.omega, h)
        return self._decay

    def advance(self, command: float, h: float) -> None:
        """Move the filter state from t to t + h with ``command`` held."""
        self.state = kernel.filter_advance(self.state, command, h, self.omega, self.decay(h))

    def get_state(self) -> list[float]:
        return list(self.state)

    def set_state(self, values: list[float]) -> None:
        v = [float(x) for x in values[:4]]
        self.state = (v[0], v[1], v[2], 1.0 if v[3] else 0.0)
