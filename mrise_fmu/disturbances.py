"""External disturbances d_Lambda (N) and d_Gamma (N m) of eq. (1)-(2).

Section V: d_Lambda = i [s(t), c(t), s(t)c(t)], d_Gamma = i [s(.5t), c(.5t), s(.5t)c(.5t)],
switched on at t_on = 25 s, magnitude i in 1..10. ``evaluate(t)`` returns the six
values of interface.DISTURBANCES.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ParameterError
from .scenario import LETTER, check_magnitude, check_t_on

ZERO6 = (0.0,) * 6


@dataclass(frozen=True)
class Sinusoid:
    """The letter's disturbance (Section V)."""

    magnitude: float = LETTER.magnitude
    t_on: float = LETTER.t_on

    def evaluate(self, t: float) -> tuple[float, ...]:
        if t < self.t_on:
            return ZERO6
        i = self.magnitude
        s, c = math.sin(t), math.cos(t)
        sh, ch = math.sin(0.5 * t), math.cos(0.5 * t)
        return (i * s, i * c, i * s * c, i * sh, i * ch, i * sh * ch)


@dataclass(frozen=True)
class Step:
    """A constant force i [1, 1, 1] N and torque i [1, 1, 1] N m from t_on on."""

    magnitude: float = LETTER.magnitude
    t_on: float = LETTER.t_on

    def evaluate(self, t: float) -> tuple[float, ...]:
        return ZERO6 if t < self.t_on else (self.magnitude,) * 6


@dataclass(frozen=True)
class NoDisturbance:
    def evaluate(self, t: float) -> tuple[float, ...]:
        return ZERO6


KINDS = ("sinusoid", "step", "none")


def make_disturbance(kind: str = LETTER.disturbance, magnitude: float = LETTER.magnitude,
                     t_on: float = LETTER.t_on):
    """Build a disturbance by name (interface.DISTURBANCE_PARAMETERS)."""
    magnitude, t_on = check_magnitude(magnitude), check_t_on(t_on)
    if kind == "sinusoid":
        return Sinusoid(magnitude, t_on)
    if kind == "step":
        return Step(magnitude, t_on)
    if kind == "none":
        return NoDisturbance()
    raise ParameterError("kind", f"must be one of {', '.join(KINDS)}, got {kind!r}")
