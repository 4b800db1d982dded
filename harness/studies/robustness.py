"""Robustness that separates the law from the set-up (docs/RESULTS.md, "Robustness against
the set-up").

The Monte Carlo's plants (``sweep.draw_plant``: twelve parameters independent and uniform in
nominal (1 +/- unc)) flown by MRISE and RISE over the first second, per configuration
(omega_f, start, attitude derivative) and step, on the compiled engine. Every failure of
the 50 s Monte Carlo is a flip before 0.22 s, so the first second decides it. Each
configuration's outcome per (law, draw) is stored in one CSV, so a study resumes.

A verdict rule reads the paired counts at the two finest steps: the paired difference
(MRISE-only minus RISE-only failures) is resolved only where it is larger than its change
between those steps (``verdict``).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from harness.studies.speed_study import mcnemar_p, wilson
from harness.studies.sweep import draw_plant
from mrise_fmu.controllers import Gains
from mrise_fmu.experiment import LETTER, Experiment
from mrise_fmu.params import QuadrotorParams

LAWS = ("mrise", "rise")
HORIZON = 1.0  # s
UNC = 0.3
OMEGAS = (20.0, 30.0, 40.0, 50.0, 60.0, 80.0, 100.0)
STARTS = ("letter", "on-reference", "ramp")
STEPS = (2.5e-4, 1.25e-4)  # the two finest steps of the verdict rule
FIELDS = ("law", "draw", "status", "diverged_at")


@dataclass(frozen=True)
class Config:
    """One set-up: the command filter's omega_f, the start, the attitude derivative."""

    omega_f: float = 40.0
    start: str = "letter"
    derivative: str = "filter"

    @property
    def name(self) -> str:
        return f"w{self.omega_f:g}-{self.start}-{self.derivative}"


def scenario(config: Config, law: str, draw: int, step: float, seed: int = 0,
             unc: float = UNC) -> Experiment:
    """Draw ``draw`` of the Monte Carlo flown by ``law`` under ``config`` for HORIZON s."""
    plant = QuadrotorParams.from_mapping(dict(draw_plant(seed, draw, unc)))
    gains = replace(Gains.preset(LETTER.preset), omega_f=config.omega_f)
    return Experiment(controller=law, gains=gains, plant=plant, stop_time=HORIZON, step=step,
                    output_every=max(1, round(LETTER.output_interval / step)),
                    start=config.start, attitude_derivative=config.derivative)


def run_config(config: Config, step: float, draws: int, out: Path, threads: int | None = None,
               batch: int = 2000) -> list[dict]:
    """Outcomes of draws 0..draws-1 for both laws (resumed from ``out``'s CSV)."""
    from mrise_fmu.compiled import simulate_batch  # numba: only when a study runs

    path = out / f"{config.name}-h{step * 1e3:g}ms.csv"
    rows = read_outcomes(path)
    done = {(r["law"], r["draw"]) for r in rows}
    todo = [(law, d) for d in range(draws) for law in LAWS if (law, d) not in done]
    out.mkdir(parents=True, exist_ok=True)
    new = not path.exists()
    with path.open("a", newline="") as f:
        writer = csv.DictWriter(f, FIELDS)
        if new:
            writer.writeheader()
        for k in range(0, len(todo), batch):
            part = todo[k:k + batch]
            results = simulate_batch([scenario(config, law, d, step) for law, d in part],
                                     threads=threads, t_on=None)
            for (law, d), r in zip(part, results, strict=True):
                row = {"law": law, "draw": d, "status": r.status,
                       "diverged_at": "" if r.diverged_at is None else r.diverged_at}
                writer.writerow(row)
                rows.append({**row, "diverged_at": r.diverged_at})
            f.flush()
    return [r for r in rows if r["draw"] < draws]


def discordant(rows: Sequence[dict], law: str) -> list[int]:
    """The draws that fail for ``law`` only."""
    failed = {(r["law"], r["draw"]): r["status"] != "ok" for r in rows}
    other = next(x for x in LAWS if x != law)
    return sorted(d for (w, d), f in failed.items()
                  if w == law and f and not failed.get((other, d), True))


def tilt_margin(config: Config, law: str, draw: int, step: float) -> float:
    """pi/2 minus the largest |roll| or |pitch| of ``law`` on ``draw`` over HORIZON, every
    step recorded: how narrowly a run that does not flip misses it."""
    from mrise_fmu.compiled import simulate_compiled

    table = simulate_compiled(replace(scenario(config, law, draw, step), output_every=1)).table
    largest = max(float(abs(table["phi"]).max()), float(abs(table["theta"]).max()))
    return math.pi / 2 - largest


def read_outcomes(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return [{"law": r["law"], "draw": int(r["draw"]), "status": r["status"],
                 "diverged_at": float(r["diverged_at"]) if r["diverged_at"] else None}
                for r in csv.DictReader(f)]


@dataclass(frozen=True)
class Paired:
    """Both laws over the same draws: failures, intervals, discordant pairs."""

    draws: int
    failures: dict[str, int]
    intervals: dict[str, tuple[float, float]]
    only_mrise: int
    only_rise: int
    p_value: float
    latest_failure: float | None  # s, the latest divergence time of any failed run

    @property
    def difference(self) -> int:
        """MRISE's failures minus RISE's (= MRISE-only minus RISE-only pairs)."""
        return self.only_mrise - self.only_rise


def paired(rows: Sequence[dict]) -> Paired:
    failed: dict[tuple[str, int], bool] = {(r["law"], r["draw"]): r["status"] != "ok"
                                           for r in rows}
    draws = sorted({d for _, d in failed})
    pairs = [(failed[("mrise", d)], failed[("rise", d)]) for d in draws
             if ("mrise", d) in failed and ("rise", d) in failed]
    n = len(pairs)
    if n == 0:
        raise ValueError("no draw flown by both laws")
    failures = {"mrise": sum(a for a, _ in pairs), "rise": sum(b for _, b in pairs)}
    only_m = sum(a and not b for a, b in pairs)
    only_r = sum(b and not a for a, b in pairs)
    times = [r["diverged_at"] for r in rows if r["diverged_at"] is not None]
    return Paired(n, failures, {law: wilson(k, n) for law, k in failures.items()}, only_m,
                  only_r, mcnemar_p(only_m, only_r), max(times) if times else None)


def verdict(coarse: Paired, fine: Paired) -> str:
    """The verdict rule: the paired difference at the finest step counts only where it is
    larger than its change between the two finest steps (and not a chance split)."""
    change = abs(fine.difference - coarse.difference)
    if fine.difference == 0 or abs(fine.difference) <= change or fine.p_value >= 0.05:
        return "no difference resolved"
    more = "MRISE" if fine.difference > 0 else "RISE"
    return f"{more} fails more ({abs(fine.difference)} draws, change {change})"


def rate(k: int, n: int) -> str:
    return f"{100 * k / n:.2f} %"


def table_row(config: Config, coarse: Paired, fine: Paired | None) -> str:
    """One row of TABLE_HEADER; without the finer step (``fine`` None) its columns are empty
    and no verdict is given."""
    def cell(p: Paired, law: str) -> str:
        lo, hi = p.intervals[law]
        return f"{p.failures[law]} [{100 * lo:.2f}, {100 * hi:.2f}] %"

    shown = fine or coarse
    times = [t for t in (coarse.latest_failure, fine and fine.latest_failure) if t]
    latest = f"{max(times):.3f}" if times else "-"
    if fine is None:
        steps = f"{cell(coarse, 'mrise')} (coarse) | {cell(coarse, 'rise')} (coarse)"
        change, outcome = f"{coarse.difference} -> ?", "needs the finer step"
    else:
        steps = f"{cell(fine, 'mrise')} | {cell(fine, 'rise')}"
        change, outcome = f"{coarse.difference} -> {fine.difference}", verdict(coarse, fine)
    return (f"| {config.omega_f:g} | {config.start} | {config.derivative} | {shown.draws} | "
            f"{coarse.failures['mrise']} / {coarse.failures['rise']} | {steps} | "
            f"{shown.only_mrise} / {shown.only_rise} | {shown.p_value:.2g} | {change} | "
            f"{latest} | {outcome} |")


TABLE_HEADER = (
    "| omega_f [rad/s] | start | attitude derivative | draws N | failures MRISE / RISE at "
    f"{STEPS[0] * 1e3:g} ms | MRISE at {STEPS[1] * 1e3:g} ms [95 % Wilson] | RISE at "
    f"{STEPS[1] * 1e3:g} ms [95 % Wilson] | MRISE only / RISE only | McNemar p | paired "
    "difference, coarse -> fine | latest flip [s] | verdict |\n"
    "| ---: | --- | --- | ---: | ---: | --- | --- | ---: | ---: | ---: | ---: | --- |")
