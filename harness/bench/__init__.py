"""``mrise bench``: how fast the letter's closed loop runs, in-process, on our master, on libcosim.

One process runs the letter's scenario (helix, unc 0.2, i = 10 from 25 s,
tuned gains, 1 ms, recorded every 10 ms) side by side with

- (a) ``in_process``: the core's closed loop (``mrise_fmu.simulate``), no FMI;
- (b) ``gauss_seidel`` and ``jacobi``: our master (``harness.cosim.master``) over the
  four FMUs;
- (c) ``libcosim``: libcosim (libcosimpy) over the same FMUs, from the SSP
  export (``harness.interop.ssp``) when it is available, otherwise wired directly
  from the same system; libcosim's fixed-step algorithm is Jacobi. It steps
  the whole horizon in one call with a last-value observer, its fastest way.

Each variant is set up once (FMUs instantiated, outside the timing) and then
run ``repeats`` times; the repeats are interleaved and their order rotates, so
that noise from other processes hits every variant alike, and medians are
reported. Wall and CPU time are both measured: on a shared machine the CPU
time says how much of the wall time was ours.

The sweep estimate runs a sample of the default ``mrise sweep`` grid (2
controllers x 7 uncertainties x 10 magnitudes, 50 s each) on the process
pool with all cores, and extrapolates: pool start-up + grid runs x mean run
time / workers.

Ratios: ``fmi_overhead`` = wall (b, Gauss-Seidel) / wall (a);
``libcosim_over_ours`` = wall (c) / wall (b, Gauss-Seidel) (> 1: ours is
faster); ``libcosim_over_jacobi`` compares the same algorithm.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from harness.cli.args import positive_float, positive_int

VARIANTS = ("in_process", "gauss_seidel", "jacobi", "libcosim")
LABELS = {
    "in_process": "(a) in-process core loop",
    "gauss_seidel": "(b) our master, Gauss-Seidel",
    "jacobi": "(b) our master, Jacobi",
    "libcosim": "(c) libcosim, Jacobi",
}
# Issue 6's targets for this machine.
TARGET_REALTIME = 25.0  # our master (Gauss-Seidel) at least 25x real time at 1 ms
TARGET_FMI_OVERHEAD = 1.5  # (b) / (a) at most
TARGET_SWEEP_S = 600.0  # the default sweep grid in under 10 minutes

Outcome = tuple[str, tuple[float, float, float] | None]  # status, final (x, y, z)


@dataclass(frozen=True)
class BenchSettings:
    """What to run; the defaults are the issue's benchmark."""

    controller: str = "mrise"
    stop_time: float = 10.0  # s of simulated time per run
    step: float = 1e-3  # communication step [s]
    repeats: int = 5
    libcosim: bool = True
    sweep: bool = True
    workers: int | None = None  # sweep pool size; None: every core
    sweep_runs: int | None = None  # sample size; None: two per worker
    sweep_stop_time: float = 50.0  # horizon of the sample runs (the grid's is 50 s)


@dataclass
class Timing:
    """The repeats of one variant."""

    walls: list[float] = field(default_factory=list)
    cpus: list[float] = field(default_factory=list)
    status: str = "not run"
    final_position: tuple[float, float, float] | None = None
    note: str = ""

    def summary(self, simulated_s: float, n_steps: int) -> dict[str, Any]:
        if not self.walls:
            return {"status": self.status, "note": self.note, "wall_s": None, "cpu_s": None,
                    "steps_per_s": None, "realtime_factor": None, "walls_s": []}
        wall = statistics.median(self.walls)
        return {"status": self.status, "note": self.note, "wall_s": wall,
                "cpu_s": statistics.median(self.cpus), "steps_per_s": n_steps / wall,
                "realtime_factor": simulated_s / wall, "walls_s": self.walls}


# The variants: set up once, then run() per repeat ------------------------------------


def _in_process(s: BenchSettings, every: int) -> Callable[[], Outcome]:
    from mrise_fmu.simulate import Scenario, simulate

    # Recorded every `every` steps, as the letter's system file records the co-simulation.
    scenario = Scenario(controller=s.controller, stop_time=s.stop_time, step=s.step,
                        output_every=every)

    def run() -> Outcome:
        r = simulate(scenario)
        last = r.table[-1]
        return r.status, (float(last["x"]), float(last["y"]), float(last["z"]))

    return run


def _master(runner: Any, s: BenchSettings, algorithm: str) -> Callable[[], Outcome]:
    def run() -> Outcome:
        r = runner.run(stop_time=s.stop_time, step=s.step, algorithm=algorithm)
        last = r.table[-1]
        return r.status, (float(last["x"]), float(last["y"]), float(last["z"]))

    return run


class _Libcosim:
    """A fresh libcosim execution per run (it cannot be reset), built outside the timing."""

    def __init__(self, wiring: Any, s: BenchSettings, workdir: Path, runs: int) -> None:
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

        log_output_level(CosimLogLevel.ERROR)  # its debug log goes to stderr otherwise
        self.wiring, self.settings = wiring, s
        self.n_steps = round(s.stop_time / s.step)
        self.step_ns = round(s.step * 1e9)
        self.ssp: Path | None = None
        self.source = "direct"
        try:
            from harness.interop.ssp import write_ssp

            self.ssp = write_ssp(wiring, workdir / "letter.ssp")
            self.source = "ssp"
        except Exception as exc:  # noqa: BLE001 - the export is optional here
            self.source = f"direct (SSP export unavailable: {type(exc).__name__}: {exc})"
        self._left = runs
        self._next = self._build()

    def _build(self) -> tuple[Any, Any, int, list[int]]:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimObserver import CosimObserver

        if self.ssp is not None:
            ex = CosimExecution.from_ssp_file(str(self.ssp), step_size=self.step_ns)
            index = {i.name.decode(): i.index for i in ex.slave_infos()}
        else:
            ex, index = self._build_direct()
        observer = CosimObserver.create_last_value()
        ex.add_observer(observer)
        plant = self.wiring.fmu("plant").variables
        return ex, observer, index["plant"], [plant[n].valueReference for n in ("x", "y", "z")]

    def _build_direct(self) -> tuple[Any, dict[str, int]]:
        """The same system without the SSP: FMUs, connections, start values, parameters."""
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimSlave import CosimLocalSlave

        w = self.wiring
        ex = CosimExecution.from_step_size(step_size=self.step_ns)
        index = {f.name: ex.add_local_slave(CosimLocalSlave(fmu_path=str(f.path),
                                                            instance_name=f.name))
                 for f in w.fmus}
        for c in w.connections:
            if ex.connect_real_variables(
                    index[c.src_fmu], w.fmu(c.src_fmu).variables[c.src_var].valueReference,
                    index[c.dst_fmu], w.fmu(c.dst_fmu).variables[c.dst_var].valueReference) != 0:
                raise RuntimeError(f"libcosim refused {c.src_fmu}.{c.src_var} -> "
                                   f"{c.dst_fmu}.{c.dst_var}")
        setters = {"Real": ex.real_initial_value, "Integer": ex.integer_initial_value,
                   "Boolean": ex.boolean_initial_value, "String": ex.string_initial_value}
        for spec in w.system.fmus:
            variables = w.fmu(spec.name).variables
            for name, value in {**spec.start, **spec.parameters}.items():
                v = variables[name]
                if not setters[v.type](index[spec.name], v.valueReference, value):
                    raise RuntimeError(f"libcosim refused {spec.name}.{name} = {value!r}")
        return ex, index

    def run(self) -> Outcome:
        ex, observer, plant, refs = self._next
        ok = ex.step(step_count=self.n_steps)
        position = tuple(observer.last_real_values(plant, refs)) if ok else None
        self._left -= 1
        # The next repeat's execution, built outside its timing.
        self._next = self._build() if self._left > 0 else None
        return ("ok" if ok else "error"), position

    def close(self) -> None:
        self._next = None


# Running ----------------------------------------------------------------------------


def _measure(run: Callable[[], Outcome], timing: Timing) -> None:
    wall, cpu = time.perf_counter(), time.process_time()
    status, position = run()
    timing.walls.append(time.perf_counter() - wall)
    timing.cpus.append(time.process_time() - cpu)
    timing.status, timing.final_position = status, position


def run_bench(settings: BenchSettings | None = None,
              log: Callable[[str], None] = lambda _: None) -> dict[str, Any]:
    """Run the benchmark; return the report (what ``--json`` prints)."""
    from harness.cosim.experiment import ExperimentRunner, LetterCase, letter_system

    s = settings or BenchSettings()
    system = letter_system(LetterCase(controller=s.controller, stop_time=s.stop_time,
                                      step=s.step))
    n_steps = round(s.stop_time / s.step)
    interval = system.experiment.output_interval
    every = max(1, round(interval / s.step)) if interval else 1
    timings = {v: Timing() for v in VARIANTS}
    runs: dict[str, Callable[[], Outcome]] = {}
    closers: list[Callable[[], Any]] = []
    with tempfile.TemporaryDirectory(prefix="mrise-bench-") as tmp:
        try:
            log("setting up the FMUs ...")
            runs["in_process"] = _in_process(s, every)
            runner = ExperimentRunner(system)
            closers.append(runner.close)
            runs["gauss_seidel"] = _master(runner, s, "gauss-seidel")
            runs["jacobi"] = _master(runner, s, "jacobi")
            if s.libcosim:
                try:
                    lc = _Libcosim(runner.wiring, s, Path(tmp), s.repeats)
                    runs["libcosim"], timings["libcosim"].note = lc.run, lc.source
                    closers.append(lc.close)
                except Exception as exc:  # noqa: BLE001 - reported, the rest still runs
                    timings["libcosim"].note = f"not run: {type(exc).__name__}: {exc}"
            else:
                timings["libcosim"].note = "not run (--no-libcosim)"
            # Warm-up: first calls pay for imports and caches, not for the loop.
            runner.run(stop_time=min(s.stop_time, 100 * s.step), step=s.step)
            names = [v for v in VARIANTS if v in runs]
            for rep in range(s.repeats):
                order = names[rep % len(names):] + names[:rep % len(names)]
                log(f"repeat {rep + 1}/{s.repeats}: {', '.join(order)}")
                for name in order:
                    _measure(runs[name], timings[name])
        finally:
            for close in reversed(closers):
                close()
        sweep = estimate_sweep(s, log) if s.sweep else None
    return make_report(s, timings, n_steps, sweep)


def estimate_sweep(s: BenchSettings, log: Callable[[str], None] = lambda _: None
                   ) -> dict[str, Any]:
    """Time a sample of the default sweep grid on the process pool; extrapolate to the grid."""
    from harness.studies.executors import ExecutorSettings, default_workers, make_executor
    from harness.studies.sweep import SweepSpec, make_cases
    from harness.studies.sweep_runners import FmuRunnerFactory

    spec = SweepSpec()  # what `mrise sweep --out DIR` runs
    cases = make_cases(spec)
    workers = s.workers or default_workers()
    n = s.sweep_runs or 2 * workers
    stride = max(1, len(cases) // n)  # spread over the grid: both controllers, all levels
    sample = [replace(c, stop_time=s.sweep_stop_time) for c in cases[::stride][:n]]
    log(f"sweep sample: {len(sample)} runs of {s.sweep_stop_time:g} s on {workers} workers ...")
    executor = make_executor(ExecutorSettings(workers), FmuRunnerFactory.prepare())
    t0 = time.perf_counter()
    rows = list(executor.run(sample))
    wall = time.perf_counter() - t0
    run_walls = [float(r["wall_time_s"]) for r in rows]
    mean_run = statistics.fmean(run_walls) * spec.stop_time / s.sweep_stop_time
    busy = min(workers, len(sample))
    # What the pool spent besides running cases (spawning, imports, FMU loading).
    startup = max(0.0, wall - sum(run_walls) / busy)
    estimate = startup + len(cases) * mean_run / workers
    statuses = {st: sum(r["status"] == st for r in rows) for st in {r["status"] for r in rows}}
    return {"grid_runs": len(cases), "grid_stop_time_s": spec.stop_time, "workers": workers,
            "sample_runs": len(sample), "sample_stop_time_s": s.sweep_stop_time,
            "sample_wall_s": wall, "sample_statuses": statuses, "startup_s": startup,
            "mean_run_s": mean_run, "estimate_s": estimate}


def make_report(s: BenchSettings, timings: dict[str, Timing], n_steps: int,
                sweep: dict[str, Any] | None) -> dict[str, Any]:
    """The JSON report from the measurements."""
    runs = {v: timings[v].summary(s.stop_time, n_steps) for v in VARIANTS}

    def ratio(num: str, den: str) -> float | None:
        a, b = runs[num]["wall_s"], runs[den]["wall_s"]
        return a / b if a is not None and b else None

    def distance(a: str, b: str) -> float | None:
        pa, pb = timings[a].final_position, timings[b].final_position
        return None if pa is None or pb is None else math.dist(pa, pb)

    rtf = {v: runs[v]["realtime_factor"] for v in VARIANTS}
    fmi_overhead = ratio("gauss_seidel", "in_process")
    libcosim_over_ours = ratio("libcosim", "gauss_seidel")
    estimate = sweep["estimate_s"] if sweep else None
    targets = {
        "gauss_seidel_realtime_factor": _target(rtf["gauss_seidel"], ">=", TARGET_REALTIME),
        "fmi_overhead": _target(fmi_overhead, "<=", TARGET_FMI_OVERHEAD),
        "libcosim_over_ours": _target(libcosim_over_ours, ">", 1.0),
        "sweep_estimate_s": _target(estimate, "<", TARGET_SWEEP_S),
    }
    return {
        "scenario": {"controller": s.controller, "trajectory": "helix", "unc": 0.2,
                     "magnitude": 10.0, "stop_time_s": s.stop_time, "step_s": s.step,
                     "macro_steps": n_steps, "repeats": s.repeats},
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "platform": platform.platform()},
        "runs": runs,
        "realtime_factor": rtf,
        "fmi_overhead": fmi_overhead,
        "libcosim_over_ours": libcosim_over_ours,
        "libcosim_over_jacobi": ratio("libcosim", "jacobi"),
        # The same system must give the same answer, or the timings compare different work.
        "final_position_distance_m": {
            "gauss_seidel_vs_in_process": distance("gauss_seidel", "in_process"),
            "libcosim_vs_jacobi": distance("libcosim", "jacobi"),
        },
        "sweep": sweep,
        "sweep_estimate_s": estimate,
        "targets": targets,
        "settings": asdict(s),
    }


def _target(value: float | None, op: str, bound: float) -> dict[str, Any]:
    met = None if value is None else {">=": value >= bound, "<=": value <= bound,
                                      ">": value > bound, "<": value < bound}[op]
    return {"value": value, "target": f"{op} {bound:g}", "met": met}


# Output -----------------------------------------------------------------------------


def format_report(r: dict[str, Any]) -> str:
    """The human-readable table."""
    sc = r["scenario"]
    lines = [f"mrise bench: the letter's case ({sc['controller'].upper()}, helix, unc "
             f"{sc['unc']:g}, i = {sc['magnitude']:g}), {sc['stop_time_s']:g} s at "
             f"{sc['step_s'] * 1e3:g} ms = {sc['macro_steps']} macro steps; median of "
             f"{sc['repeats']} interleaved repeats; {r['machine']['cpus']} cores",
             "",
             f"| {'variant':<30} | wall [s] | cpu [s] | steps/s | x real time |",
             f"| {'-' * 30} | ---: | ---: | ---: | ---: |"]
    for v in VARIANTS:
        run = r["runs"][v]
        if run["wall_s"] is None:
            lines.append(f"| {LABELS[v]:<30} | - | - | - | - |")
            continue
        lines.append(f"| {LABELS[v]:<30} | {run['wall_s']:.3f} | {run['cpu_s']:.3f} | "
                     f"{run['steps_per_s']:,.0f} | {run['realtime_factor']:.1f} |")
    lines.append("")
    notes = [f"{LABELS[v]}: {r['runs'][v]['status']}, {r['runs'][v]['note']}"
             for v in VARIANTS if r["runs"][v]["note"] or r["runs"][v]["status"] != "ok"]
    lines += notes
    d = r["final_position_distance_m"]
    lines.append("final position, Gauss-Seidel vs in-process: "
                 f"{_num(d['gauss_seidel_vs_in_process'])} m; libcosim vs our Jacobi: "
                 f"{_num(d['libcosim_vs_jacobi'])} m")
    lines.append(f"FMI overhead (b Gauss-Seidel / a): {_x(r['fmi_overhead'])}")
    lines.append(f"libcosim / our master (c / b Gauss-Seidel): {_x(r['libcosim_over_ours'])}; "
                 f"c / b Jacobi: {_x(r['libcosim_over_jacobi'])}")
    sw = r["sweep"]
    if sw:
        lines.append(f"default sweep ({sw['grid_runs']} runs x {sw['grid_stop_time_s']:g} s, "
                     f"{sw['workers']} workers): {sw['estimate_s']:.0f} s estimated from "
                     f"{sw['sample_runs']} runs of {sw['sample_stop_time_s']:g} s "
                     f"({sw['mean_run_s']:.2f} s per 50 s run, pool start-up "
                     f"{sw['startup_s']:.1f} s; {sw['sample_statuses']})")
    lines.append("")
    lines.append("targets:")
    for name, t in r["targets"].items():
        met = {True: "met", False: "NOT met", None: "not measured"}[t["met"]]
        lines.append(f"  {name} {t['target']}: {_num(t['value'])} -> {met}")
    return "\n".join(lines)


def _num(value: float | None) -> str:
    if value is None:
        return "-"
    return f"{value:.3g}" if abs(value) >= 1e-3 or value == 0 else f"{value:.1e}"


def _x(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}x"


# CLI --------------------------------------------------------------------------------


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``bench`` to the ``mrise`` command."""
    p = subparsers.add_parser(
        "bench", help="time the letter's case in-process, on our master and on libcosim",
        description="Run the letter's scenario side by side: (a) the in-process core loop, "
        "(b) our master over the FMUs (Gauss-Seidel, Jacobi), (c) libcosim over the same FMUs; "
        "report wall time, macro steps per second and real-time factor (medians of "
        "interleaved repeats), the ratios, and the default sweep's time on this machine.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    d = BenchSettings()
    p.add_argument("--controller", choices=("mrise", "rise"), default=d.controller)
    p.add_argument("--stop-time", type=positive_float, default=d.stop_time,
                   help="simulated time per run [s]")
    p.add_argument("--step", type=positive_float, default=d.step,
                   help="communication step [s]")
    p.add_argument("--repeats", type=positive_int, default=d.repeats)
    p.add_argument("--workers", type=positive_int, default=None,
                   help="sweep pool size (default: all cores)")
    p.add_argument("--sweep-runs", type=positive_int, default=None,
                   help="sample size for the sweep estimate (default: 2 per worker)")
    p.add_argument("--sweep-stop-time", type=positive_float, default=d.sweep_stop_time,
                   help="horizon of the sample runs [s]")
    p.add_argument("--no-sweep", action="store_true", help="skip the sweep estimate")
    p.add_argument("--no-libcosim", action="store_true", help="skip libcosim")
    p.add_argument("--json", action="store_true", help="print one JSON object instead")
    p.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    from harness.cosim.system import SystemDescriptionError

    settings = BenchSettings(controller=args.controller, stop_time=args.stop_time,
                             step=args.step, repeats=args.repeats,
                             libcosim=not args.no_libcosim, sweep=not args.no_sweep,
                             workers=args.workers, sweep_runs=args.sweep_runs,
                             sweep_stop_time=args.sweep_stop_time)
    try:
        report = run_bench(settings, log=lambda m: print(m, file=sys.stderr, flush=True))
    except SystemDescriptionError as exc:
        print(f"mrise bench: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(report, indent=2) if args.json else format_report(report))
    return 0
