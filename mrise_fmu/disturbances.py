"""External disturbances d_Lambda (N) and d_Gamma (N m) of eq. (1)-(2).

Section V: d_Lambda = i [s(t), c(t), s(t)c(t)], d_Gamma = i [s(.5t), c(.5t), s(.5t)c(.5t)],
switched on at t_on = 25 s, magnitude i in 1..10. ``evaluate(t)`` returns the six
values of interface.DISTURBANCES; the equations are in ``kernels.disturbances``.
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import ParameterError
from .interface import DISTURBANCE_PARAMETERS
from .kernels import disturbances as kernel
from .scenario import check_magnitude, check_t_on

# The generator FMU's defaults (the contract's starts: Section V's sinusoid, i = 10 at 25 s).
_DEFAULT = {p.name: p.start for p in DISTURBANCE_PARAMETERS}

ZERO6 = (0.0,) * 6


@dataclass(frozen=True)
class Sinusoid:
    """The letter's disturbance (Section V)."""

    magnitude: float = _DEFAULT["magnitude"]
    t_on: float = _DEFAULT["t_on"]

    def evaluate(self, t: float) -> tuple[float, ...]:
        return kernel.sinusoid(t, self.magnitude, self.t_on)

    def kernel_arguments(self) -> tuple[int, float, float]:
        """(code, magnitude, t_on) of ``kernels.disturbances.evaluate``."""
        return kernel.SINUSOID, self.magnitude, self.t_on


@dataclass(frozen=True)
class Step:
    """A constant force i [1, 1, 1] N and torque i [1, 1, 1] N m from t_on on."""

    magnitude: float = _DEFAULT["magnitude"]
    t_on: float = _DEFAULT["t_on"]

    def evaluate(self, t: float) -> tuple[float, ...]:
        return kernel.step(t, self.magnitude, self.t_on)

    def kernel_arguments(self) -> tuple[int, float, float]:
        return kernel.STEP, self.magnitude, self.t_on


@dataclass(frozen=True)
class NoDisturbance:
    def evaluate(self, t: float) -> tuple[float, ...]:
        return ZERO6

    def kernel_arguments(self) -> tuple[int, float, float]:
        return kernel.NONE, 0.0, 0.0


KINDS = ("sinusoid", "step", "none")


def make_disturbance(kind: str = _DEFAULT["kind"], magnitude: float = _DEFAULT["magnitude"],
                     t_on: float = _DEFAULT["t_on"]):
    """Build a disturbance by name (interface.DISTURBANCE_PARAMETERS)."""
    magnitude, t_on = check_magnitude(magnitude), check_t_on(t_on)
    if kind == "sinusoid":
        return Sinusoid(magnitude, t_on)
    if kind == "step":
        return Step(magnitude, t_on)
    if kind == "none":
        return NoDisturbance()
    raise ParameterError("kind", f"must be one of {', '.join(KINDS)}, got {kind!r}")
