"""External disturbances d_Lambda (N) and d_Gamma (N m) of eq. (1)-(2): the signals of role
"disturbance" (``mrise_fmu.signals``).

Section V: d_Lambda = i [s(t), c(t), s(t)c(t)], d_Gamma = i [s(.5t), c(.5t), s(.5t)c(.5t)],
switched on at t_on = 25 s, magnitude i in 1..10 (``sinusoid``); ``step`` is a constant
force i [1, 1, 1] N and torque i [1, 1, 1] N m from t_on on; ``none`` is no disturbance.
``evaluate(t)`` returns the six values of interface.DISTURBANCES; the equations are in
``kernels.disturbances``.
"""

from __future__ import annotations

from .kernels import disturbances as kernel
from .ranges import NONNEGATIVE
from .signals import DISTURBANCES, Signal, SignalParameter, Source, make_signal, register_signal

# Section V's values: the defaults of every experiment (mrise_fmu.experiment reads them).
MAGNITUDE = SignalParameter("magnitude", 10.0, "1",
                            "Disturbance magnitude i (Section V), N and N.m", NONNEGATIVE)
T_ON = SignalParameter("t_on", 25.0, "s",
                       "Time the disturbance is switched on (Section V: 25 s)", NONNEGATIVE)

register_signal(Signal("sinusoid", "disturbance", kernel.sinusoid, (MAGNITUDE, T_ON),
                       "the letter's force and torque, Section V"))
register_signal(Signal("step", "disturbance", kernel.step, (MAGNITUDE, T_ON),
                       "a constant force and torque i [1, 1, 1] from t_on on"))
register_signal(Signal("none", "disturbance", kernel.none, (), "no disturbance"))

KINDS = DISTURBANCES  # the names, as the CLI offers them (the registry itself: live)


def make_disturbance(kind: str = "sinusoid", magnitude: float = MAGNITUDE.default,
                     t_on: float = T_ON.default, **values: float) -> Source:
    """The disturbance `kind` of the registry with `magnitude`, `t_on` and any other of the
    disturbances' parameters by name, each checked."""
    return make_signal("disturbance", kind, {"magnitude": magnitude, "t_on": t_on, **values})
