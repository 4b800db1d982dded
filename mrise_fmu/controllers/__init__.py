"""Controllers: the MRISE law (eq. 16, 31), the RISE baseline, and their shared cascade."""

from __future__ import annotations

from ..errors import ParameterError
from ..params import QuadrotorParams
from .cascade import CascadeController
from .gains import PRESETS, Gains
from .mrise import MriseLaw
from .rise import RiseLaw
from .se3 import SE3_FROM_CASCADE, SE3Controller, SE3Gains

LAWS = {"mrise": MriseLaw, "rise": RiseLaw}
KINDS = (*LAWS, "se3")


def make_controller(kind: str, gains: Gains | SE3Gains | None = None,
                    nominal: QuadrotorParams | None = None) -> CascadeController | SE3Controller:
    """A controller by name: ``mrise``, ``rise`` or ``se3``; gains default to the tuned
    preset (for ``se3``, cascade gains are mapped by SE3Gains.from_cascade), nominal
    parameters to Table I."""
    if kind == "se3":
        if gains is None or isinstance(gains, Gains):
            gains = SE3Gains.from_cascade(gains or PRESETS["tuned"])
        return SE3Controller(gains, nominal or QuadrotorParams())
    try:
        law = LAWS[kind]
    except KeyError:
        raise ParameterError("controller", f"must be one of {', '.join(KINDS)}, "
                             f"got {kind!r}") from None
    return CascadeController(law, gains or PRESETS["tuned"], nominal or QuadrotorParams())


__all__ = ["CascadeController", "Gains", "PRESETS", "LAWS", "KINDS", "MriseLaw", "RiseLaw",
           "SE3_FROM_CASCADE", "SE3Controller", "SE3Gains", "make_controller"]
