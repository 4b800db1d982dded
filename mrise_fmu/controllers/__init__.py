"""Controllers: the MRISE law (eq. 16, 31), the RISE baseline, and their shared cascade."""

from __future__ import annotations

from ..errors import ParameterError
from ..params import QuadrotorParams
from .cascade import CascadeController
from .gains import PRESETS, Gains
from .mrise import MriseLaw
from .rise import RiseLaw

LAWS = {"mrise": MriseLaw, "rise": RiseLaw}


def make_controller(kind: str, gains: Gains | None = None,
                    nominal: QuadrotorParams | None = None) -> CascadeController:
    """A controller by name: ``mrise`` or ``rise``; gains default to the tuned preset,
    nominal parameters to Table I."""
    try:
        law = LAWS[kind]
    except KeyError:
        raise ParameterError("controller", f"must be one of {', '.join(LAWS)}, "
                             f"got {kind!r}") from None
    return CascadeController(law, gains or PRESETS["tuned"], nominal or QuadrotorParams())


__all__ = ["CascadeController", "Gains", "PRESETS", "LAWS", "MriseLaw", "RiseLaw",
           "make_controller"]
