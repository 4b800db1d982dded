"""``mrise run --engine core|compiled``: the letter's case in-process instead of on the FMUs.

The case is the one ``mrise run`` would co-simulate (the options given, the letter's
otherwise), run by the sweeps' runners (:mod:`harness.studies.sweep_runners`,
:mod:`harness.studies.compiled_runner`); the result has the FMU run's form (the table with
the tracking errors, the metrics of ``compute_metrics``, accumulated as the rows stream out
when they do), so the files and figures are the same. The in-process loops are
Gauss-Seidel's schedule and take the disturbance from the generator: ``--algorithm
jacobi``, ``--connections-start zero``, ``--disturbance-csv`` and ``--system`` need the
FMUs; ``--start``, ``--attitude-derivative`` and ``--omega-f`` need an in-process engine.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict

from harness.cli import hardware_options
from harness.cosim.experiment import LetterCase, RunResult
from harness.cosim.measured import MeasuredRows
from harness.cosim.system import SystemDescriptionError
from harness.studies.sweep import IN_PROCESS_DEFAULTS, Case, Scenario, draw_plant
from harness.studies.sweep_runners import core_scenario
from mrise_fmu.compiled_arguments import unsupported
from mrise_fmu.controllers import CONTROLLERS
from mrise_fmu.metrics import with_errors
from mrise_fmu.rows import Sink
from mrise_fmu.scenario import LETTER


def letter_case(args: argparse.Namespace, controller: str | None) -> Case:
    """The sweep case of ``mrise run``'s options (the letter's for those not given)."""
    engine = args.engine
    needs_fmus = [flag for flag, given in (
        ("--system", args.system is not None),
        ("--algorithm jacobi", args.algorithm == "jacobi"),
        ("--connections-start zero", args.connections_start == "zero"),
        ("--disturbance-csv", args.disturbance_csv is not None)) if given]
    if needs_fmus:
        raise SystemDescriptionError([f"{', '.join(needs_fmus)} needs --engine fmu "
                                      f"(the {engine} engine runs the letter's system)"])
    name = controller or args.controller or LETTER.controller
    if engine == "compiled":
        from mrise_fmu.compile_cache import cache_dir

        cache_dir()  # a numba cache folder that may not be trusted: refused before any work
        problem = unsupported(name, hardware_options.sensor_from_args(args, None) or None,
                              hardware_options.rotors_from_args(args, None) or None)
        if problem is not None:
            raise SystemDescriptionError([f"--engine compiled: {problem[0]}: {problem[1]}"])
    values = {**asdict(LetterCase()), "stop_time": LETTER.horizon, "step": LETTER.step,
              "output_interval": LETTER.output_interval}
    values.update({k: v for k, v in vars(args).items() if k in values and v is not None})
    if controller is not None:
        values["controller"] = controller
    plant = (draw_plant(values["seed"], 0, values["unc"])
             if values["uncertainty"] == "independent" else ())
    sensor = hardware_options.sensor_from_args(args, None) or None
    rotors = hardware_options.rotors_from_args(args, None) or None
    setup = {k: getattr(args, k) for k in IN_PROCESS_DEFAULTS
             if getattr(args, k, None) is not None}
    if setup.get("attitude_derivative") == "analytic" and \
            CONTROLLERS[values["controller"]].law is None:
        raise SystemDescriptionError([f"--attitude-derivative analytic: {values['controller']} "
                                      "is not a cascade law (only RISE-type laws define u_dot)"])
    gains = () if getattr(args, "omega_f", None) is None else (("omega_f", args.omega_f),)
    return Case(values["controller"], values["unc"], values["magnitude"], values["preset"],
                values["stop_time"], values["step"],
                Scenario(trajectory=values["trajectory"], speed=values["speed"],
                         t_on=values["t_on"], disturbance=values["disturbance"], **setup),
                None, plant, gains, output_interval=values["output_interval"], sensor=sensor,
                rotors=rotors)


def fmu_refusals(args: argparse.Namespace) -> list[str]:
    """The in-process set-up options given to the FMU engine (it runs the letter's)."""
    return [f"--{name.replace('_', '-')} needs --engine core or compiled (the FMUs run the "
            "letter's start and the command filter of the controller's omega_f)"
            for name in (*IN_PROCESS_DEFAULTS, "omega_f") if getattr(args, name, None)
            is not None]


def run_in_process(args: argparse.Namespace, controller: str | None,
                   sink: Sink | None = None) -> RunResult:
    """The run of ``mrise run`` on ``args.engine`` (core or compiled); with a `sink`, the
    result table's rows go to it in chunks (both engines stream) and the table returned is
    empty."""
    case = letter_case(args, controller)
    rows = MeasuredRows(with_errors, case.scenario.t_on, sink)
    stream = None if sink is None else rows
    if args.engine == "compiled":
        from harness.studies.compiled_runner import CompiledRunner

        try:
            result = CompiledRunner((case.controller,)).run_table(case, sink=stream)
        except ValueError as exc:
            raise SystemDescriptionError([str(exc)]) from None
    else:
        from mrise_fmu.simulate import simulate

        result = simulate(core_scenario(case), sink=stream)
    table = rows(result.table)  # the whole table, or (streamed) the empty rest
    return RunResult(result.status, result.diverged_at, result.message, table, rows.metrics(),
                     result.wall_time_s)
