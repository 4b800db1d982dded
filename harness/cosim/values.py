"""The parameter values of a system's component FMUs, checked by the core before any FMU loads.

Each component's core object is built from its parameters (the component's
defaults of mrise_fmu.interface, updated by the system's values) with the same
mrise_fmu constructors its FMU calls at initialisation, so a value the FMU would
refuse (m <= 0, unc outside [0, 1), substeps 0, speed <= 0, a negative
magnitude...) is refused here, with the core's reason, before anything is
built, loaded or written. Controllers and FMUs given by path are left to the
FMUs' own checks.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from harness.cosim.inputs import load_signals
from harness.cosim.system import System, SystemDescriptionError
from mrise_fmu import actuation, disturbances, dynamics, interface, params, references, sensors
from mrise_fmu.errors import ParameterError


def _plant(p: Mapping[str, Any]) -> object:
    nominal = params.QuadrotorParams.from_mapping(
        {k: p[k] for k in params.QuadrotorParams.FLAT_NAMES})
    true = nominal.with_uncertainty(p["unc"])
    rotors = actuation.make_actuation(p["mixer"], p["T_max"], p["tau_motor"], true.m * true.g)
    return dynamics.QuadrotorDynamics(true, substeps=p["substeps"],
                                      initial=(p["x_0"], p["y_0"], p["z_0"], p["psi_0"]),
                                      actuation=rotors)


def _reference(p: Mapping[str, Any]) -> object:
    return references.make_reference(p["trajectory"], speed=p["speed"], radius=p["radius"],
                                     climb_rate=p["climb_rate"],
                                     target=(p["x_target"], p["y_target"], p["z_target"]))


def _disturbance(p: Mapping[str, Any]) -> object:
    return disturbances.make_disturbance(p["kind"], magnitude=p["magnitude"], t_on=p["t_on"])


def _imu(p: Mapping[str, Any]) -> object:
    return sensors.ImuParams.from_mapping(p)


# The core constructor of each component's FMU (fmu_src/*: build_core).
BUILDERS: dict[str, Callable[[Mapping[str, Any]], object]] = {
    interface.QUADROTOR_PLANT.name: _plant,
    interface.TRAJECTORY_GENERATOR.name: _reference,
    interface.DISTURBANCE_GENERATOR.name: _disturbance,
    interface.IMU_SENSOR.name: _imu,
}


def parameter_problems(system: System, where: str = "system") -> list[str]:
    """One line per component FMU whose parameters its core refuses (empty if none)."""
    problems = []
    for fmu in system.fmus:
        build = BUILDERS.get(fmu.source)
        if build is None:
            continue
        component = interface.COMPONENTS[fmu.source]
        values = {port.name: port.start for port in component.parameters}
        values.update(fmu.parameters)
        try:
            build(values)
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
