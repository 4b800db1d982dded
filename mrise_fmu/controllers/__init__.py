"""Controllers: the MRISE law (eq. 16, 31), the RISE baseline, their shared cascade, and the
registry of control laws.

``CONTROLLERS`` is the one place a control law is declared: its name, its law
class, its FMU, its gains class and presets, its label and colour in figures.
The FMU build, the master's systems, the CLI choices, the sweeps, the plots and
the tests read it. Adding a controller is one law module and one
``register_controller`` call (docs/ADD-A-CONTROLLER.md).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field

from ..errors import ParameterError
from ..params import QuadrotorParams
from .cascade import CascadeController, Law, LawFactory
from .gains import PRESETS, Gains
from .mrise import MriseLaw
from .rise import RiseLaw


@dataclass(frozen=True)
class Controller:
    """A control law as the rest of the project sees it."""

    name: str  # lower-case command-line name, e.g. "mrise"
    law: LawFactory  # the position and attitude law class (MriseLaw's constructor)
    fmu: str  # the FMU's model name, e.g. "MriseController"
    label: str  # in figures and tables, e.g. "MRISE"
    colour: str  # matplotlib colour in every figure
    description: str  # the FMU's description
    gains: type[Gains] = Gains
    presets: Mapping[str, Gains] = field(default_factory=lambda: PRESETS)


CONTROLLERS: dict[str, Controller] = {}


def register_controller(entry: Controller) -> Controller:
    """Add a control law to the registry; its name and FMU name must be new."""
    if not re.fullmatch(r"[a-z][a-z0-9_]*", entry.name):
        raise ParameterError("controller", f"name must be lower-case letters, digits and _, "
                             f"got {entry.name!r}")
    if not re.fullmatch(r"[A-Z][A-Za-z0-9]*", entry.fmu):
        raise ParameterError("controller", f"FMU name must be a CamelCase identifier, "
                             f"got {entry.fmu!r}")
    taken = [c for c in CONTROLLERS.values() if entry.name == c.name or entry.fmu == c.fmu]
    if taken:
        raise ParameterError("controller", f"{entry.name!r} / {entry.fmu!r} is already "
                             f"registered as {taken[0].name!r} / {taken[0].fmu!r}")
    CONTROLLERS[entry.name] = entry
    return entry


def unregister_controller(name: str) -> None:
    """Remove a law (tests that register a toy law clean up with this)."""
    CONTROLLERS.pop(name, None)


register_controller(Controller(
    "mrise", MriseLaw, "MriseController", "MRISE", "tab:red",
    "Modified RISE position and attitude controller, eq. (16) and (31)"))
register_controller(Controller(
    "rise", RiseLaw, "RiseController", "RISE", "tab:blue",
    "Traditional RISE baseline (Xian et al. 2004) with the same gains as MRISE"))


def controller(name: str) -> Controller:
    """The registry entry of `name`, or a ParameterError naming the choices."""
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise ParameterError("controller", f"must be one of {', '.join(CONTROLLERS)}, "
                             f"got {name!r}") from None


def make_controller(kind: str, gains: Gains | None = None,
                    nominal: QuadrotorParams | None = None) -> CascadeController:
    """A controller by registry name (``mrise``, ``rise``, ...); gains default to its tuned
    preset, nominal parameters to Table I."""
    entry = controller(kind)
    return CascadeController(entry.law, gains or entry.presets["tuned"],
                             nominal or QuadrotorParams())


__all__ = ["CONTROLLERS", "CascadeController", "Controller", "Gains", "Law", "MriseLaw",
           "PRESETS", "RiseLaw", "controller", "make_controller", "register_controller",
           "unregister_controller"]
