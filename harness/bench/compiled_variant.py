"""The benchmark's compiled engine and the study estimates per engine.

- ``compiled`` (single run): ``mrise_fmu.compiled.simulate_compiled`` on the benchmark's
  scenario, timed beside the other variants (its first call, outside the timing, loads or
  compiles the loop).
- Per engine (``fmu``, ``core``, ``compiled``), a sample of the default ``mrise sweep`` grid
  (2 controllers x 7 uncertainties x 10 magnitudes, 50 s at the letter's step) runs on the
  process pool with all cores, through the executors and runners the sweeps use. The grid's
  wall time is estimated as fixed cost + grid runs x mean run time / workers, and a
  Monte Carlo of 10,000 draws x 50 s as fixed cost + 10,000 x mean run time / workers (a
  draw costs what a grid run costs: only the plant's parameters differ). The compiled
  engine's sample is the whole grid, so its grid figure is a measurement.
- The compiled engine again at each of ``BenchSettings.compiled_steps`` (single run and grid):
  the targets were set at 1 ms, the grid runs at the letter's 0.25 ms.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from harness.bench.settings import BenchSettings

ENGINES = ("fmu", "core", "compiled")
MONTE_CARLO_DRAWS = 10_000

Outcome = tuple[str, tuple[float, float, float] | None]


def compiled_variant(s: BenchSettings, interval: float,
                     step: float | None = None) -> Callable[[], Outcome]:
    """The benchmark's scenario on the compiled loop at ``step`` (default: the benchmark's),
    recorded every ``interval`` s, loaded (or compiled) before timing."""
    from mrise_fmu.compiled import simulate_compiled
    from mrise_fmu.experiment import Experiment

    h = s.step if step is None else step
    scenario = Experiment(controller=s.controller, stop_time=s.stop_time, step=h,
                        output_every=max(1, round(interval / h)) if interval else 1)
    simulate_compiled(replace(scenario, stop_time=min(s.stop_time, 100 * h)))

    def run() -> Outcome:
        r = simulate_compiled(scenario)
        last = r.table[-1]
        return r.status, (float(last["x"]), float(last["y"]), float(last["z"]))

    return run


def estimate_engine(s: BenchSettings, engine: str,
                    log: Callable[[str], None] = lambda _: None,
                    step: float | None = None) -> dict[str, Any]:
    """Time a sample of the default sweep grid on ``engine`` (at ``step``, default the
    grid's); extrapolate to the grid and to a 10,000-draw Monte Carlo."""
    from harness.studies.engines import runner_factory
    from harness.studies.executors import ExecutorSettings, default_workers, make_executor
    from harness.studies.sweep import SweepSpec, make_cases

    spec = SweepSpec()  # what `mrise sweep --out DIR` runs
    if step is not None:
        spec = replace(spec, step=step)
    cases = make_cases(spec)
    workers = s.workers or default_workers()
    n = s.sweep_runs or (len(cases) if engine == "compiled" else 2 * workers)
    stride = max(1, len(cases) // n)  # spread over the grid: both controllers, all levels
    sample = [c.with_changes(stop_time=s.sweep_stop_time) for c in cases[::stride][:n]]
    log(f"sweep sample ({engine}): {len(sample)} runs of {s.sweep_stop_time:g} s at "
        f"{spec.step * 1e3:g} ms on {workers} workers ...")
    executor = make_executor(ExecutorSettings(workers), runner_factory(engine))
    t0 = time.perf_counter()
    rows = list(executor.run(sample))
    wall = time.perf_counter() - t0
    run_walls = [float(r["wall_time_s"]) for r in rows]
    mean_run = statistics.fmean(run_walls) * spec.stop_time / s.sweep_stop_time
    busy = min(workers, len(sample))
    # What the sample spent besides running cases: the pool's start-up (its own measure: to
    # its first row, less that row's run), the parent's share and the last runs' imbalance.
    fixed = max(0.0, wall - sum(run_walls) / busy)
    startup = getattr(executor, "startup_s", None)
    statuses = {st: sum(r["status"] == st for r in rows) for st in {r["status"] for r in rows}}
    return {"engine": engine, "grid_runs": len(cases), "grid_stop_time_s": spec.stop_time,
            "step_s": spec.step, "workers": workers, "sample_runs": len(sample),
            "sample_stop_time_s": s.sweep_stop_time, "sample_wall_s": wall,
            "sample_statuses": statuses, "fixed_s": fixed, "pool_startup_s": startup,
            "mean_run_s": mean_run, "per_run_s": mean_run / workers,
            "estimate_s": fixed + len(cases) * mean_run / workers,
            "monte_carlo_10k_estimate_s": fixed + MONTE_CARLO_DRAWS * mean_run / workers}


def estimate_engines(s: BenchSettings, log: Callable[[str], None] = lambda _: None
                     ) -> dict[str, dict[str, Any]]:
    """:func:`estimate_engine` for every engine, one after the other (each has every core)."""
    return {engine: estimate_engine(s, engine, log) for engine in ENGINES}


def estimate_batch(s: BenchSettings, log: Callable[[str], None] = lambda _: None
                   ) -> dict[str, Any]:
    """The batch engine on ``s.batch_draws`` draws of the letter's Monte Carlo (50 s at
    0.25 ms, ``harness.studies.agreement``) beside the compiled engine on the same draws:
    its 10,000-draw estimate (the sample's wall time scaled by draws) and the agreement
    check (the same verdict on every draw, every metric within 1e-9); not run, with the
    reason, where the batch engine's loops cannot run (no AVX2)."""
    from harness.studies.agreement import TOLERANCE, compare, letter_monte_carlo
    from mrise_fmu.compiled.vector_math import problem

    why = problem()
    if why is not None:
        return {"not_run": why}
    compare(letter_monte_carlo(2, stop_time=0.01))  # load (or compile) both engines
    log(f"batch engine: {s.batch_draws} draws of the letter's Monte Carlo on it and on the "
        "compiled engine ...")
    a = compare(letter_monte_carlo(s.batch_draws), s.workers)
    scale = MONTE_CARLO_DRAWS / a.draws
    return {"draws": a.draws, "diverged": a.diverged, "batch_wall_s": a.batch_wall_s,
            "compiled_wall_s": a.compiled_wall_s, "speedup": a.speedup,
            "monte_carlo_10k_estimate_s": a.batch_wall_s * scale,
            "compiled_monte_carlo_10k_estimate_s": a.compiled_wall_s * scale,
            "largest_relative_difference": a.largest, "worst": a.worst,
            "tolerance": TOLERANCE, "disagreements": [d.line() for d in a.disagreements],
            "agreement_passed": a.passed}


def compiled_by_step(s: BenchSettings, sweep: dict[str, dict[str, Any]],
                     log: Callable[[str], None] = lambda _: None
                     ) -> dict[float, dict[str, Any]]:
    """The compiled engine's grid estimate at each of ``s.compiled_steps`` (the one at the
    grid's own step is ``sweep["compiled"]``, not measured twice)."""
    return {h: sweep["compiled"] if h == sweep["compiled"]["step_s"]
            else estimate_engine(s, "compiled", log, step=h) for h in s.compiled_steps}


def fixed_cost(calls: int = 200, steps: int = 10, step: float = 1e-3) -> dict[str, Any]:
    """The compiled engine's cost per call outside the loop: a run of ``steps`` steps after
    warm-up (the loop loaded), each call a new plant (unc differs in the 7th digit: its
    numbers are computed anew, as in a sweep; the row of the experiment's shape is kept,
    ``compiled.engine.packed_arguments``), CPU time; median and spread of ``calls`` calls."""
    from mrise_fmu.compiled import simulate_compiled
    from mrise_fmu.experiment import Experiment

    base = Experiment(controller="mrise", stop_time=steps * step, step=step)
    simulate_compiled(base)
    cpus = []
    for k in range(calls):
        scenario = base.with_changes(unc=base.unc + 1e-7 * (k + 1))
        cpu = time.process_time()
        simulate_compiled(scenario)
        cpus.append(time.process_time() - cpu)
    cpus.sort()
    return {"steps": steps, "step_s": step, "calls": calls,
            "median_us": statistics.median(cpus) * 1e6, "p10_us": cpus[calls // 10] * 1e6,
            "p90_us": cpus[calls * 9 // 10] * 1e6}
