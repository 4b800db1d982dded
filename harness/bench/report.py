"""The benchmark's report: ratios, targets, the JSON object and its text form."""

from __future__ import annotations

import math
import os
import platform
from dataclasses import asdict
from typing import Any

from harness.bench.settings import VARIANTS, BenchSettings, Timing

LABELS = {
    "in_process": "(a) in-process core loop",
    "gauss_seidel": "(b) our master, Gauss-Seidel",
    "gauss_seidel_fmi3": "(b) ditto, FMI 3.0 FMUs",
    "jacobi": "(b) our master, Jacobi",
    "libcosim": "(c) libcosim, Jacobi",
    "compiled": "(d) compiled (single run)",
}
SWEEP_LABEL = "(e) compiled (sweep, per run)"
# Issue 6's targets for this machine.
TARGET_REALTIME = 25.0  # our master (Gauss-Seidel) at least 25x real time at 1 ms
TARGET_FMI_OVERHEAD = 2.0  # (b) / (a) at most (issue 27; issue 6 asked 1.5)
TARGET_SWEEP_S = 600.0  # the default sweep grid in under 10 minutes (FMU engine)
# Issue 13's, on 2 cores with a warm cache.
TARGET_COMPILED_REALTIME = 1000.0  # compiled single run at 1 ms
TARGET_COMPILED_SWEEP_S = 10.0  # the default grid (140 x 50 s)
TARGET_COMPILED_MC_S = 180.0  # a Monte Carlo of 10,000 draws x 50 s
# Issue 27's: the batch engine's 10,000-draw Monte Carlo of the letter's case at 0.25 ms.
TARGET_BATCH_MC_S = 60.0
# Issue 27's: a 10-step compiled run after warm-up, CPU time [us].
TARGET_FIXED_COST_US = 100.0



def make_report(s: BenchSettings, timings: dict[str, Timing], n_steps: int,
                sweep: dict[str, Any] | None, by_step: dict[float, Timing] | None = None,
                grids: dict[float, dict[str, Any]] | None = None,
                batch: dict[str, Any] | None = None,
                limits: dict[float, dict[str, Any]] | None = None,
                fixed: dict[str, Any] | None = None,
                host: dict[str, Any] | None = None) -> dict[str, Any]:
    """The JSON report from the measurements; ``by_step`` and ``grids`` are the compiled
    engine's single runs and grid estimates at each of ``s.compiled_steps``, ``limits`` the
    C port against it there (harness.bench.c_port), ``fixed`` its cost per short run,
    ``host`` the time and load average at the start and the end."""
    runs = {v: timings[v].summary(s.stop_time, n_steps) for v in VARIANTS}

    def ratio(num: str, den: str) -> float | None:
        return _ratio(runs, num, den)

    def distance(a: str, b: str) -> float | None:
        pa, pb = timings[a].final_position, timings[b].final_position
        return None if pa is None or pb is None else math.dist(pa, pb)

    rtf = {v: runs[v]["realtime_factor"] for v in VARIANTS}
    fmi_overhead = ratio("gauss_seidel", "in_process")
    libcosim_over_ours = ratio("libcosim", "gauss_seidel")
    engines = ("fmu", "core", "compiled")
    estimate = {e: sweep[e]["estimate_s"] if sweep else None for e in engines}
    monte_carlo = {e: sweep[e]["monte_carlo_10k_estimate_s"] if sweep else None
                   for e in engines}
    targets = {
        "gauss_seidel_realtime_factor": _target(rtf["gauss_seidel"], ">=", TARGET_REALTIME),
        "fmi_overhead": _target(fmi_overhead, "<=", TARGET_FMI_OVERHEAD),
        "libcosim_over_ours": _target(libcosim_over_ours, ">", 1.0),
        "sweep_estimate_s": _target(estimate["fmu"], "<", TARGET_SWEEP_S),
        "compiled_realtime_factor": _target(rtf["compiled"], ">=", TARGET_COMPILED_REALTIME),
        "compiled_sweep_estimate_s": _target(estimate["compiled"], "<=",
                                             TARGET_COMPILED_SWEEP_S),
        "compiled_monte_carlo_10k_estimate_s": _target(monte_carlo["compiled"], "<=",
                                                       TARGET_COMPILED_MC_S),
        "batch_monte_carlo_10k_estimate_s": _target(
            (batch or {}).get("monte_carlo_10k_estimate_s"), "<=", TARGET_BATCH_MC_S),
        "batch_agreement": {"value": (batch or {}).get("largest_relative_difference"),
                            "target": "same verdicts, <= 1e-09",
                            "met": (batch or {}).get("agreement_passed")},
        "compiled_10_step_run_us": _target(fixed["median_us"] if fixed else None, "<=",
                                           TARGET_FIXED_COST_US),
    }
    return {
        "scenario": {"controller": s.controller, "trajectory": "helix", "unc": 0.2,
                     "magnitude": 10.0, "stop_time_s": s.stop_time, "step_s": s.step,
                     "macro_steps": n_steps, "repeats": s.repeats},
        "machine": {"cpu": cpu_model(), "compile_target": compile_target(),
                    "cpus": os.cpu_count(),
                    "python": platform.python_version(), "platform": platform.platform(),
                    **(host or {})},
        "runs": runs,
        "realtime_factor": rtf,
        "fmi_overhead": fmi_overhead,
        "libcosim_over_ours": libcosim_over_ours,
        "libcosim_over_jacobi": ratio("libcosim", "jacobi"),
        # The cost of pythonfmu3 against pythonfmu, the same slaves behind both.
        "fmi3_over_fmi2": ratio("gauss_seidel_fmi3", "gauss_seidel"),
        # The same system must give the same answer, or the timings compare different work.
        "final_position_distance_m": {
            "gauss_seidel_vs_in_process": distance("gauss_seidel", "in_process"),
            "fmi3_vs_fmi2": distance("gauss_seidel_fmi3", "gauss_seidel"),
            "libcosim_vs_jacobi": distance("libcosim", "jacobi"),
            "compiled_vs_in_process": distance("compiled", "in_process"),
        },
        "sweep": sweep,  # per engine
        "sweep_estimate_s": estimate,
        "monte_carlo_10k_estimate_s": monte_carlo,
        "compiled_by_step": _compiled_by_step(s, by_step or {}, grids or {}),
        "batch": batch,
        # The compiled loop against a flat C port of it, per step (the limit ratio).
        "c_port": {f"{h:g}": {"step_s": h, **limit} for h, limit in (limits or {}).items()},
        "fixed_cost": fixed,
        "targets": targets,
        "settings": asdict(s),
    }


def _compiled_by_step(s: BenchSettings, by_step: dict[float, Timing],
                      grids: dict[float, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per step (keyed "0.001", ...): the compiled single run, its CPU time per step, and
    the grid and 10,000-draw Monte Carlo estimates with a sweep worker's wall per step."""
    out = {}
    for h, timing in by_step.items():
        steps = round(s.stop_time / h)
        single = timing.summary(s.stop_time, steps)
        grid = grids.get(h)
        out[f"{h:g}"] = {
            "step_s": h, "single": single, "realtime_factor": single["realtime_factor"],
            "single_cpu_per_step_us": (None if single["cpu_s"] is None
                                       else single["cpu_s"] / steps * 1e6),
            "sweep_wall_per_step_us": (None if grid is None else grid["mean_run_s"]
                                       / (grid["grid_stop_time_s"] / h) * 1e6),
            "grid_s": None if grid is None else grid["estimate_s"],
            "monte_carlo_10k_s": None if grid is None else grid["monte_carlo_10k_estimate_s"],
            "grid": grid}
    return out


def cpu_model() -> str:
    """The processor's model name (Linux: /proc/cpuinfo), else what platform says."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def compile_target() -> dict[str, Any] | None:
    """What numba compiles the loops for here (``vector_math.target``): the processor as
    LLVM names it and its widest vectors; None without numba."""
    try:
        from mrise_fmu.compiled import vector_math
    except ImportError:
        return None
    return vector_math.target()


def _target(value: float | None, op: str, bound: float) -> dict[str, Any]:
    met = None if value is None else {">=": value >= bound, "<=": value <= bound,
                                      ">": value > bound, "<": value < bound}[op]
    return {"value": value, "target": f"{op} {bound:g}", "met": met}


# Output -----------------------------------------------------------------------------


def _compile_target_text(t: dict[str, Any] | None) -> str:
    return "" if not t else f" (LLVM {t['cpu']}, {t['vectors']}: {t['doubles']} doubles a vector)"


def format_report(r: dict[str, Any]) -> str:
    """The human-readable table."""
    sc, m = r["scenario"], r["machine"]
    lines = [f"mrise bench: the letter's case ({sc['controller'].upper()}, helix, unc "
             f"{sc['unc']:g}, i = {sc['magnitude']:g}), {sc['stop_time_s']:g} s at "
             f"{sc['step_s'] * 1e3:g} ms = {sc['macro_steps']} macro steps; median of "
             f"{sc['repeats']} interleaved repeats",
             f"host: {m['cpu']}{_compile_target_text(m.get('compile_target'))}, "
             f"{m['cpus']} cores, Python {m['python']}; "
             + "; ".join(f"{when} {m[when]['utc']} (load average "
                         f"{', '.join(f'{v:.1f}' for v in m[when]['load_average'])})"
                         for when in ("started", "ended") if when in m),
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
    sw = r["sweep"]
    if sw:
        c = sw["compiled"]
        run_s, steps = c["per_run_s"], c["grid_stop_time_s"] / c["step_s"]
        lines.append(f"| {SWEEP_LABEL:<30} | {run_s:.4f} | - | {steps / run_s:,.0f} | "
                     f"{c['grid_stop_time_s'] / run_s:.1f} |")
    lines.append("")
    notes = [f"{LABELS[v]}: {_status_note(r['runs'][v])}"
             for v in VARIANTS if r["runs"][v]["note"] or r["runs"][v]["status"] != "ok"]
    lines += notes
    d = r["final_position_distance_m"]
    lines.append("final position, Gauss-Seidel vs in-process: "
                 f"{_num(d['gauss_seidel_vs_in_process'])} m; libcosim vs our Jacobi: "
                 f"{_num(d['libcosim_vs_jacobi'])} m")
    lines.append(f"FMI overhead (b Gauss-Seidel / a): {_x(r['fmi_overhead'])}")
    lines.append(f"FMI 3.0 / FMI 2.0 FMUs (Gauss-Seidel): {_x(r['fmi3_over_fmi2'])}; final "
                 f"position apart by {_num(d['fmi3_vs_fmi2'])} m")
    lines.append(f"libcosim / our master (c / b Gauss-Seidel): {_x(r['libcosim_over_ours'])}; "
                 f"c / b Jacobi: {_x(r['libcosim_over_jacobi'])}")
    lines.append("final position, compiled vs in-process: "
                 f"{_num(d['compiled_vs_in_process'])} m; in-process / compiled: "
                 f"{_x(_ratio(r['runs'], 'in_process', 'compiled'))}")
    lines += _limits(r["c_port"], r["fixed_cost"])
    if sw:
        lines += _estimates(sw)
    if r["compiled_by_step"]:
        lines += _by_step(r["compiled_by_step"])
    if r.get("batch"):
        lines += _batch(r["batch"])
    lines.append("")
    lines.append("targets:")
    for name, t in r["targets"].items():
        met = {True: "met", False: "NOT met", None: "not measured"}[t["met"]]
        lines.append(f"  {name} {t['target']}: {_num(t['value'])} -> {met}")
    return "\n".join(lines)


def _status_note(run: dict[str, Any]) -> str:
    """A run's status and note, the status once ("not run (--no-libcosim)", not "not run,
    not run (--no-libcosim)")."""
    status, note = run["status"], run["note"]
    if not note:
        return status
    return note if note.startswith(status) else f"{status}, {note}"


def _ratio(runs: dict[str, Any], num: str, den: str) -> float | None:
    a, b = runs[num]["wall_s"], runs[den]["wall_s"]
    return a / b if a is not None and b else None


def _limits(limits: dict[str, dict[str, Any]], fixed: dict[str, Any] | None) -> list[str]:
    """The limit ratio (compiled / C port) per step, and the compiled engine's fixed cost."""
    lines = []
    for c in limits.values():
        at = f"at {c['step_s'] * 1e3:g} ms"
        if c["status"] != "ok":
            lines.append(f"C port of the compiled loop {at}: {c['status']}: {c['note']}")
            continue
        lines.append(f"limit ratio {at}: compiled / flat C port of the same loop "
                     f"{_x(c['compiled_over_c'])} (CPU {c['compiled_cpu_s']:.4f} s / "
                     f"{c['c_cpu_s']:.4f} s; {c['note']}; cc {c['flags']})")
    if fixed:
        lines.append(f"fixed cost: a {fixed['steps']}-step compiled run after warm-up, a new "
                     f"plant each call: {fixed['median_us']:.0f} us CPU (median of "
                     f"{fixed['calls']}; p10 {fixed['p10_us']:.0f}, p90 {fixed['p90_us']:.0f})")
    return lines


def _seconds(value: float | None) -> str:
    return "not measured" if value is None else f"{value:.2f} s"


def _estimates(sweep: dict[str, dict[str, Any]]) -> list[str]:
    """The estimated wall times per engine, and how each was measured."""
    any_engine = next(iter(sweep.values()))
    lines = ["", f"estimated wall time on {any_engine['workers']} workers, "
             f"{any_engine['grid_stop_time_s']:g} s runs at "
             f"{any_engine['step_s'] * 1e3:g} ms:", "",
             f"| engine   | default grid ({any_engine['grid_runs']} runs) [s] | "
             "Monte Carlo 10,000 draws [s] | from |", "| --- | ---: | ---: | --- |"]
    for engine, e in sweep.items():
        lines.append(f"| {engine:<8} | {e['estimate_s']:.1f} | "
                     f"{e['monte_carlo_10k_estimate_s']:.0f} | {e['sample_runs']} runs of "
                     f"{e['sample_stop_time_s']:g} s, {e['mean_run_s']:.3g} s per "
                     f"{e['grid_stop_time_s']:g} s run, fixed cost {e['fixed_s']:.1f} s "
                     f"(pool start-up {_seconds(e['pool_startup_s'])}); "
                     f"{e['sample_statuses']} |")
    return lines


def _by_step(by_step: dict[str, dict[str, Any]]) -> list[str]:
    """The compiled engine at each step: single run, grid and Monte Carlo."""
    lines = ["", "compiled engine per step (single run: the scenario above; grid and Monte "
             "Carlo: 50 s runs on the sweep's pool):", "",
             "| step [ms] | single run x real time | us/step (single, cpu) | "
             "us/step (sweep worker, wall) | default grid [s] | Monte Carlo 10,000 [s] |",
             "| ---: | ---: | ---: | ---: | ---: | ---: |"]
    for c in by_step.values():
        lines.append(f"| {c['step_s'] * 1e3:g} | {_fixed(c['realtime_factor'], 0)} | "
                     f"{_fixed(c['single_cpu_per_step_us'], 3)} | "
                     f"{_fixed(c['sweep_wall_per_step_us'], 3)} | {_fixed(c['grid_s'], 1)} | "
                     f"{_fixed(c['monte_carlo_10k_s'], 0)} |")
    return lines


def _batch(b: dict[str, Any]) -> list[str]:
    """The batch engine's 10,000-draw estimate and its agreement with the compiled engine."""
    if "not_run" in b:
        return ["", f"batch engine: not run: {b['not_run']}"]
    lines = ["", f"batch engine, the letter's Monte Carlo (MRISE, unc 0.2, 50 s at 0.25 ms): "
             f"{b['draws']} draws in {b['batch_wall_s']:.1f} s, the compiled engine "
             f"{b['compiled_wall_s']:.1f} s ({b['speedup']:.2f}x); 10,000 draws estimated "
             f"{b['monte_carlo_10k_estimate_s']:.0f} s (compiled "
             f"{b['compiled_monte_carlo_10k_estimate_s']:.0f} s)",
             f"agreement: {b['draws'] - len(b['disagreements'])} of {b['draws']} verdicts "
             f"the same ({b['diverged']} diverged), largest relative difference "
             f"{b['largest_relative_difference']:.2e} (tolerance {b['tolerance']:g}): "
             f"{'passed' if b['agreement_passed'] else 'FAILED'}"]
    lines += [f"  disagreement: {line}" for line in b["disagreements"]]
    return lines


def _fixed(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:,.{digits}f}"


def _num(value: float | None) -> str:
    if value is None:
        return "-"
    return f"{value:.3g}" if abs(value) >= 1e-3 or value == 0 else f"{value:.1e}"


def _x(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}x"
