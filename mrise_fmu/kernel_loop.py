"""A ``simulate.Scenario`` as the arguments of ``kernels.loop.run``, and its result back.

``kernels.loop.run`` is the closed loop over the kernels' tuples, the form numba compiles
(``mrise_fmu.compiled``); ``mrise_fmu.simulate`` runs the same schedule over the objects the
FMUs use. ``run_kernel_loop`` runs the kernel loop as plain Python (no numba): the check that
the two schedules agree does not depend on the compiler.
"""

from __future__ import annotations

import time

import numpy as np

from .controllers import controller as controller_entry
from .controllers import make_controller
from .controllers.cascade import nominal_constants
from .disturbances import make_disturbance
from .dynamics import QuadrotorDynamics, domain_message, plant_coefficients
from .errors import DomainError, ParameterError
from .kernels import loop
from .references import make_reference
from .simulate import COLUMNS, TABLE_DTYPE, Scenario, SimulationResult, bound_message, n_steps


def unsupported(controller: str, sensor: object = None,
                rotors: object = None) -> tuple[str, str] | None:
    """(name, reason) of what the kernel loop cannot run, or None: it is the letter's loop,
    a cascade law with ideal actuation and true outputs."""
    if rotors is not None or sensor is not None:
        return ("rotors" if rotors is not None else "sensor",
                "the compiled engine runs the letter's ideal actuation and sensing only; "
                "use the core or FMU engine")
    if controller_entry(controller).law is None:
        return ("controller", f"{controller!r} is not a cascade law; the compiled engine "
                "runs MRISE, RISE and other cascade laws only; use the core or FMU engine")
    return None


def loop_arguments(sc: Scenario) -> tuple:
    """The arguments of ``kernels.loop.run`` for ``sc`` (all but the sink), validated as
    ``simulate`` validates them."""
    n = n_steps(sc.start_time, sc.stop_time, sc.step)
    problem = unsupported(sc.controller, sc.sensor, sc.rotors)
    if problem is not None:
        raise ParameterError(*problem)
    if int(sc.output_every) != sc.output_every or sc.output_every < 1:
        raise ParameterError("output_every", f"must be an integer >= 1, got {sc.output_every!r}")
    bound = float(sc.error_bound)
    if not bound > 0.0:
        raise ParameterError("error_bound", f"must be a number > 0, got {sc.error_bound!r}")
    true = sc.true_plant()
    plant = QuadrotorDynamics(true, sc.substeps)  # checks substeps; the initial state
    damping, gains = plant_coefficients(true)
    controller = make_controller(sc.controller, sc.gains, sc.nominal)
    ref_code, ref_p = make_reference(sc.trajectory, sc.speed).kernel_arguments()
    dist_code, magnitude, t_on = make_disturbance(sc.disturbance, sc.magnitude,
                                                  sc.t_on).kernel_arguments()
    return (n, int(sc.output_every), float(sc.step), float(sc.start_time), bound * bound,
            plant.state, damping, gains, plant.substeps,
            controller.outer.constants, controller.inner.constants,
            nominal_constants(sc.nominal), float(sc.gains.omega_f),
            ref_code, ref_p, dist_code, magnitude, t_on)


def table_rows(sc: Scenario) -> np.ndarray:
    """The table of ``sc`` to fill, one row per output interval, as a 2-D float array."""
    return np.zeros((n_steps(sc.start_time, sc.stop_time, sc.step) // sc.output_every + 1,
                     len(COLUMNS)))


def outcome_of(sc: Scenario, status: int, t: float,
               state: tuple[float, ...]) -> tuple[str, float | None, str]:
    """(status, diverged_at, message), as ``simulate`` reports them, of a run that ended
    with the kernel status ``status`` at t in the plant state ``state``."""
    if status == loop.OK:
        return "ok", None, ""
    if status == loop.POSITION_BOUND:
        return "diverged", t, bound_message(t, sc.error_bound)
    return "diverged", t, str(DomainError(domain_message(status, state), t))


def result_of(sc: Scenario, rows: np.ndarray, n_rows: int, status: int, t: float,
              state: tuple[float, ...], wall: float) -> SimulationResult:
    """The SimulationResult of a ``kernels.loop.run`` that returned (n_rows, status, t, state)."""
    table = np.ascontiguousarray(rows[:n_rows]).view(TABLE_DTYPE).reshape(n_rows)
    return SimulationResult(*outcome_of(sc, status, t, state), table, wall)


def run_kernel_loop(scenario: Scenario | None = None) -> SimulationResult:
    """``kernels.loop.run`` for ``scenario`` in plain Python."""
    sc = scenario or Scenario()
    args, rows = loop_arguments(sc), table_rows(sc)
    start = time.perf_counter()
    n_rows, status, t, state = loop.run(*args, rows)
    return result_of(sc, rows, n_rows, status, t, state, time.perf_counter() - start)

