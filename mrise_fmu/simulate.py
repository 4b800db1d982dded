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
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from . import interface
from .controllers import Gains, make_controller
from .disturbances import make_disturbance
from .dynamics import QuadrotorDynamics
from .errors import DomainError, ParameterError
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


def bound_message(t: float, error_bound: float) -> str:
    return f"t = {t:.6g} s: position error exceeds {error_bound:g} m (diverged)"


def simulate(scenario: Scenario | None = None) -> SimulationResult:
    """Run one closed loop in-process (see the module docstring for the semantics)."""
    sc = scenario or Scenario()
    n = n_steps(sc.start_time, sc.stop_time, sc.step)
    if sc.output_every < 1:
        raise ParameterError("output_every", f"must be >= 1, got {sc.output_every!r}")
    plant = QuadrotorDynamics(sc.true_plant(), sc.substeps)
    controller = make_controller(sc.controller, sc.gains, sc.nominal)
    reference = make_reference(sc.trajectory, sc.speed)
    disturbance = make_disturbance(sc.disturbance, sc.magnitude, sc.t_on)

    h, t0, every, bound2 = sc.step, sc.start_time, sc.output_every, sc.error_bound ** 2
    rows = np.empty((n // every + 1, len(COLUMNS)))
    y, ref, d = plant.outputs(), reference.evaluate(t0), disturbance.evaluate(t0)
    rows[0] = (t0, *y, *ref, *controller.initial_output(), *d)
    n_rows, status, diverged_at, message = 1, "ok", None, ""
    start = _time.perf_counter()
    plant.time = t0
    for k in range(n):
        command = controller.update(t0 + k * h, h, y, ref)
        t = t0 + (k + 1) * h
        try:
            plant.step(h, command, d)
        except DomainError as exc:
            status, diverged_at, message = "diverged", t, str(exc)
            break
        y, ref, d = plant.outputs(), reference.evaluate(t), disturbance.evaluate(t)
        ex, ey, ez = y[0] - ref[0], y[1] - ref[1], y[2] - ref[2]
        if ex * ex + ey * ey + ez * ez > bound2:
            status, diverged_at, message = "diverged", t, bound_message(t, sc.error_bound)
            break
        if (k + 1) % every == 0:
            rows[n_rows] = (t, *y, *ref, *command, *d)
            n_rows += 1
    wall = _time.perf_counter() - start
    table = np.ascontiguousarray(rows[:n_rows]).view(TABLE_DTYPE).reshape(n_rows)
    return SimulationResult(status, diverged_at, message, table, wall)
