"""The in-process closed loop: plant + controller + reference + disturbance.

It has exactly the sampled-data semantics of the co-simulation (and is the
reference the FMU co-simulation is checked against):

    for n = 0, 1, ...:  t_n = t0 + n h
        command_n = controller.update(t_n, h, plant outputs at t_n, reference at t_n)
        plant.step(h, command_n, disturbance at t_n)          # inputs held over the step

A table row at t_n holds the plant outputs, reference and disturbance at t_n
and the controller outputs visible at t_n, i.e. the command held over
[t_(n-1), t_n] (the hover command in the first row), which is what a
co-simulation master sees at that communication point.

The loop itself is ``kernels.loop.run`` over the kernels' equations, the same function
``mrise_fmu.compiled`` compiles; this module builds its arguments and its result.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from . import interface
from .controllers import Gains, make_controller
from .controllers.cascade import nominal_constants
from .disturbances import make_disturbance
from .dynamics import QuadrotorDynamics, domain_message, plant_coefficients
from .errors import DomainError, ParameterError
from .kernels import loop
from .params import QuadrotorParams
from .references import make_reference
from .uncertainty import true_plant

COLUMNS: tuple[str, ...] = (
    ("time",)
    + tuple(n for n, _, _ in interface.PLANT_STATE)
    + tuple(n for n, _, _ in interface.REFERENCE)
    + tuple(n for n, _, _ in interface.COMMANDS)
    + tuple(n for n, _, _ in interface.CONTROLLER_DIAGNOSTICS)
    + tuple(n for n, _, _ in interface.DISTURBANCES)
)
TABLE_DTYPE = np.dtype([(name, "f8") for name in COLUMNS])


@dataclass(frozen=True)
class Scenario:
    """One closed-loop experiment; the defaults are the letter's Fig. 1-3 case."""

    controller: str = "mrise"
    gains: Gains = field(default_factory=lambda: Gains.preset("tuned"))
    unc: float = 0.2
    uncertainty: str = "letter"  # how unc perturbs the plant: mrise_fmu.uncertainty.MODELS
    seed: int = 0  # the draw of the "independent" model
    nominal: QuadrotorParams = field(default_factory=QuadrotorParams)
    plant: QuadrotorParams | None = None  # true parameters; default from unc and uncertainty
    trajectory: str = "helix"
    speed: float = 1.0
    disturbance: str = "sinusoid"
    magnitude: float = 10.0
    t_on: float = 25.0
    start_time: float = 0.0
    stop_time: float = 50.0
    step: float = 1e-3
    substeps: int = 1
    output_every: int = 1  # record every n-th communication point
    error_bound: float = 100.0  # position error [m] beyond which the run counts as diverged

    def true_plant(self) -> QuadrotorParams:
        if self.plant is not None:
            return self.plant
        return true_plant(self.nominal, self.unc, self.uncertainty, self.seed)


@dataclass
class SimulationResult:
    status: str  # "ok" | "diverged"
    diverged_at: float | None
    message: str
    table: np.ndarray  # TABLE_DTYPE rows, up to and including the last valid point
    wall_time_s: float


def n_steps(start_time: float, stop_time: float, step: float) -> int:
    """Number of communication steps; the step must divide the horizon."""
    if not (math.isfinite(step) and step > 0.0):
        raise ParameterError("step", f"must be a finite number > 0, got {step!r}")
    span = stop_time - start_time
    if not (math.isfinite(span) and span > 0.0):
        raise ParameterError("stop_time", f"must be after start_time, got {stop_time!r}")
    n = round(span / step)
    if abs(n * step - span) > 1e-9 * max(1.0, abs(span)):
        raise ParameterError("step", f"{step!r} s does not divide the horizon {span!r} s")
    return n


def loop_arguments(sc: Scenario) -> tuple:
    """The arguments of ``kernels.loop.run`` for ``sc`` (all but the sink), validated."""
    n = n_steps(sc.start_time, sc.stop_time, sc.step)
    if int(sc.output_every) != sc.output_every or sc.output_every < 1:
        raise ParameterError("output_every", f"must be an integer >= 1, got {sc.output_every!r}")
    true = sc.true_plant()
    plant = QuadrotorDynamics(true, sc.substeps)  # checks substeps; the initial state
    damping, gains = plant_coefficients(true)
    controller = make_controller(sc.controller, sc.gains, sc.nominal)
    ref_code, ref_p = make_reference(sc.trajectory, sc.speed).kernel_arguments()
    dist_code, magnitude, t_on = make_disturbance(sc.disturbance, sc.magnitude,
                                                  sc.t_on).kernel_arguments()
    bound = float(sc.error_bound)
    if not bound > 0.0:
        raise ParameterError("error_bound", f"must be a number > 0, got {sc.error_bound!r}")
    return (n, int(sc.output_every), float(sc.step), float(sc.start_time), bound * bound,
            plant.state, damping, gains, plant.substeps,
            controller.outer.constants, controller.inner.constants,
            nominal_constants(sc.nominal), float(sc.gains.omega_f),
            ref_code, ref_p, dist_code, magnitude, t_on)


def table_rows(sc: Scenario) -> np.ndarray:
    """The (empty) table of ``sc``, one row per output interval, as a 2-D float array."""
    return np.empty((n_steps(sc.start_time, sc.stop_time, sc.step) // sc.output_every + 1,
                     len(COLUMNS)))


def outcome_of(sc: Scenario, status: int, t: float,
               state: tuple[float, ...]) -> tuple[str, float | None, str]:
    """(status, diverged_at, message) of a ``kernels.loop.run`` that returned ``status`` at t
    with the plant state ``state``."""
    if status == loop.OK:
        return "ok", None, ""
    if status == loop.POSITION_BOUND:
        return "diverged", t, (f"t = {t:.6g} s: position error exceeds {sc.error_bound:g} m"
                               " (diverged)")
    return "diverged", t, str(DomainError(domain_message(status, state), t))


def result_of(sc: Scenario, rows: np.ndarray, n_rows: int, status: int, t: float,
              state: tuple[float, ...], wall: float) -> SimulationResult:
    """The SimulationResult of a ``kernels.loop.run`` that returned (n_rows, status, t, state)."""
    table = np.ascontiguousarray(rows[:n_rows]).view(TABLE_DTYPE).reshape(n_rows)
    return SimulationResult(*outcome_of(sc, status, t, state), table, wall)


def simulate(scenario: Scenario | None = None) -> SimulationResult:
    """Run one closed loop in-process (see the module docstring for the semantics)."""
    sc = scenario or Scenario()
    args = loop_arguments(sc)
    rows = table_rows(sc)
    start = _time.perf_counter()
    n_rows, status, t, state = loop.run(*args, rows)
    return result_of(sc, rows, n_rows, status, t, state, _time.perf_counter() - start)
