"""The study of docs/RESULTS.md, "The claims" (its rows "One set of gains" and "Robust to 30 %
uncertainty"; harness.studies.speed_study).

    .venv/bin/python scripts/speed_study.py --out out/speed [--part grid|mc|both]
        [--draws 10000] [--workers N] [--verify K]
    .venv/bin/python scripts/speed_study.py --out out/speed --part flips [--draws 10000]

Runs (or resumes) the fine grid into OUT/grid/ and the Monte Carlo into OUT/mc/ on the
compiled engine (each an ordinary sweep: `mrise report OUT/grid` reads it), prints the
Markdown tables and writes them to OUT/tables.md; --verify K re-runs K random cases of each
on the FMUs (as `mrise sweep --verify`). --part flips runs the Monte Carlo's plants over
their first second at each step of speed_study.FLIP_STEPS into OUT/flips/<step>/ and prints
how the failures depend on the step.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.studies import speed_study, verify
from harness.studies.engines import runner_factory
from harness.studies.executors import ExecutorSettings, make_executor
from harness.studies.runs_table import read_runs
from harness.studies.sweep import MC_PARAMETERS, NOMINAL_PLANT, run_sweep


def _num(v: float | None, fmt: str = ".4g") -> str:
    return "-" if v is None else format(v, fmt)


def grid_tables(rows: list) -> list[str]:
    lines = ["| law | runs | diverged | first diverging (unc, i) | worst finished cell "
             "(unc, i) | its RMS X1 after t_on [m] |", "| --- | ---: | ---: | --- | --- | ---: |"]
    for s in speed_study.grid_summary(rows):
        lines.append(f"| {s['controller']} | {s['runs']} | {s['failures']} | "
                     f"{s['first_failure'] or '-'} | {s['worst_cell'] or '-'} | "
                     f"{_num(s['max_rms_x1'])} |")
    lines += ["", "| MRISE / RISE, after t_on | cells | median | range | MRISE lower in |",
              "| --- | ---: | ---: | --- | ---: |"]
    for group in ("X1", "X2", "X3", "X4"):
        t = speed_study.paired(rows, f"rms_after_disturbance.{group}")
        if t:
            lines.append(f"| {group} | {t['cells']} | {t['median']:.3f} | {t['min']:.3f}.."
                         f"{t['max']:.3f} | {t['lower']}/{t['cells']} |")
    return lines


def mc_tables(rows: list) -> list[str]:
    lines = ["| law | +/- unc | draws | failures | rate | 95 % Wilson interval | median RMS X1 "
             "after t_on [m] | largest [m] |",
             "| --- | ---: | ---: | ---: | ---: | --- | ---: | ---: |"]
    for t in speed_study.failure_table(rows):
        lines.append(f"| {t['controller']} | {t['unc']:g} | {t['runs']} | {t['failures']} | "
                     f"{t['rate']:.4%} | [{t['wilson_low']:.4%}, {t['wilson_high']:.4%}] | "
                     f"{_num(t['median_rms_x1'])} | {_num(t['max_rms_x1'])} |")
    lines += ["", "Paired over the draws (both laws fly the same plants):", "",
              "| +/- unc | pairs | both fail | MRISE only | RISE only | McNemar p |",
              "| ---: | ---: | ---: | ---: | ---: | ---: |"]
    for t in speed_study.paired_failures(rows):
        lines.append(f"| {t['unc']:g} | {t['pairs']} | {t['both']} | {t['only_mrise']} | "
                     f"{t['only_rise']} | {t['p_value']:.3g} |")
    lines += ["", "Worst draws (failed first, then the largest RMS X1 after t_on); the "
              "parameters as factors of their nominal values:", "",
              "| law | +/- unc | draw | status | RMS X1 after t_on [m] | "
              + " | ".join(MC_PARAMETERS) + " |",
              "| --- | ---: | ---: | --- | ---: |" + " ---: |" * len(MC_PARAMETERS)]
    nominal = NOMINAL_PLANT
    for r in speed_study.worst_draws(rows):
        status = r["status"] + (f" at {r['diverged_at']:g} s" if r.get("diverged_at") else "")
        factors = " | ".join(f"{float(r[f'plant_{p}']) / nominal[p]:.3f}" for p in MC_PARAMETERS)
        lines.append(f"| {r['controller']} | {float(r['unc']):g} | {r['draw']} | {status} | "
                     f"{_num(r.get('rms_after_disturbance.X1'))} | {factors} |")
    return lines


def flip_tables(by_step: dict[float, list]) -> list[str]:
    """Failures per step, and the draws whose outcome differs from the finest step's."""
    finest = by_step[min(by_step)]
    lines = ["| step [ms] | law | +/- unc | draws | failures | 95 % Wilson interval | "
             "outcome differs from the finest step in | MRISE only | RISE only |",
             "| ---: | --- | ---: | ---: | ---: | --- | ---: | ---: | ---: |"]
    for step in sorted(by_step, reverse=True):
        rows = by_step[step]
        changes = speed_study.outcome_changes(rows, finest)
        pairs = {t["unc"]: t for t in speed_study.paired_failures(rows)}
        for t in speed_study.failure_table(rows):
            pair = pairs[t["unc"]]
            lines.append(f"| {step * 1e3:g} | {t['controller']} | {t['unc']:g} | {t['runs']} | "
                         f"{t['failures']} | [{t['wilson_low']:.3%}, {t['wilson_high']:.3%}] | "
                         f"{changes.get((t['controller'], t['unc']), 0)} | "
                         f"{pair['only_mrise']} | {pair['only_rise']} |")
    return lines


def run_flips(args: argparse.Namespace, executor) -> list[str]:
    by_step = {}
    for step in speed_study.FLIP_STEPS:
        out = args.out / "flips" / f"{step * 1e3:g}ms"
        summary = run_sweep(speed_study.flip_spec(args.draws, step), out, executor)
        print(f"flips at {step * 1e3:g} ms: {summary.ran} runs in {summary.wall_time_s:.0f} s "
              f"({summary.skipped} already done)")
        by_step[step] = read_runs(out)
    return ["## flips", "", *flip_tables(by_step), ""]


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--part", choices=("grid", "mc", "both", "flips"), default="both")
    p.add_argument("--draws", type=int, default=10_000)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--verify", type=int, default=0, metavar="K")
    args = p.parse_args()
    parts = {"grid": speed_study.fine_grid_spec(),
             "mc": speed_study.monte_carlo_spec(args.draws)}
    chosen = {"both": ("grid", "mc"), "flips": ()}.get(args.part, (args.part,))
    executor = make_executor(ExecutorSettings(args.workers), runner_factory("compiled"))
    text: list[str] = run_flips(args, executor) if args.part == "flips" else []
    for part in chosen:
        spec, out = parts[part], args.out / part
        summary = run_sweep(spec, out, executor)
        print(f"{part}: {summary.ran} runs in {summary.wall_time_s:.0f} s "
              f"({summary.skipped} already done)")
        rows = read_runs(out)
        text += [f"## {part}", "", *(grid_tables(rows) if part == "grid" else mc_tables(rows)),
                 ""]
        if args.verify:
            checks = verify.verify(spec, args.verify)
            text += [verify.format_summary(checks), ""]
    name = "flips.md" if args.part == "flips" else "tables.md"
    (args.out / name).write_text("\n".join(text) + "\n")
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
