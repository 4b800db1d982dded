"""The parameter values of a system's component FMUs, checked by the core before any FMU loads.

Each component's core object is built from its parameters (the component's
defaults of mrise_fmu.interface, updated by the system's values) by
mrise_fmu.components, the functions its FMU calls at initialisation, so a value the FMU would
refuse (m <= 0, unc outside [0, 1), substeps 0, speed <= 0, a negative
magnitude...) is refused here, with the core's reason, before anything is
built, loaded or written. Controllers and FMUs given by path are left to the
FMUs' own checks.
"""

from __future__ import annotations

from harness.cosim.inputs import load_signals
from harness.cosim.system import System, SystemDescriptionError
from mrise_fmu.components import BUILDERS, parameter_values
from mrise_fmu.errors import ParameterError


def parameter_problems(system: System, where: str = "system") -> list[str]:
    """One line per component FMU whose parameters its core refuses (empty if none)."""
    problems = []
    for fmu in system.fmus:
        build = BUILDERS.get(fmu.source)
        if build is None:
            continue
        try:
            build(parameter_values(fmu.source, fmu.parameters))
        except ParameterError as exc:
            problems.append(f"{where}: {fmu.name}.{exc.name}: {exc.reason}")
        except (TypeError, ValueError, KeyError) as exc:
            problems.append(f"{where}: {fmu.name}: a parameter is not a value of its type "
                            f"({exc})")
    return problems


def input_problems(system: System) -> list[str]:
    """One line per external input (a CSV) that cannot feed its FMU (empty if none)."""
    problems = []
    for spec in system.inputs:
        try:
            load_signals(spec)
        except ValueError as exc:
            problems.append(str(exc))
    return problems


def check_values(system: System, where: str = "system") -> None:
    """Raise SystemDescriptionError listing every refused parameter and input file."""
    problems = parameter_problems(system, where) + input_problems(system)
    if problems:
        raise SystemDescriptionError(problems)
