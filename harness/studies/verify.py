"""``mrise sweep --engine compiled --verify N``: N cases of a sweep re-run on the FMUs.

N cases are drawn at random (seeded by the sweep's seed, so the same command checks the same
cases) and run on both paths: the compiled loop and the FMU co-simulation of the letter's
system (Gauss-Seidel, the same step and recording interval). For each, the status and the
time of divergence must agree, and the final plant state and every figure of the row's
metrics (RMS of X1..X4 and per axis, per window, control effort, largest position error)
are compared by their relative difference |a - b| / max(|a|, |b|). A value below
``FLOOR`` in both is round-off around zero (a yaw angle that stays at 1e-17 rad, say): it is
compared as an absolute difference, so noise at zero does not read as a 100 % difference.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from harness.studies.sweep import Case, SweepSpec, flatten_metrics, make_cases
from harness.studies.sweep_runners import case_metrics

TOLERANCE = 1e-9  # the check fails above this
FLOOR = 1e-12  # below this in both values, a difference is absolute (see the module doc)
STATE = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "phi_dot", "theta_dot",
         "psi_dot")


def relative_difference(a: float, b: float) -> float:
    """|a - b| / max(|a|, |b|); absolute below FLOOR; inf when exactly one is not finite."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return 0.0 if a == b or (math.isnan(a) and math.isnan(b)) else math.inf
    return abs(a - b) / max(abs(a), abs(b), FLOOR) if a != b else 0.0


@dataclass
class CaseCheck:
    """One case on both paths."""

    case_id: str
    status: tuple[str, str]  # (compiled, fmu)
    diverged_at: tuple[float | None, float | None]
    final_state: float  # largest relative difference over the 12 states
    figures: float  # ... over every metric figure
    worst_figure: str
    problems: list[str] = field(default_factory=list)

    @property
    def largest(self) -> float:
        return max(self.final_state, self.figures)


def _largest(ours: dict[str, float], theirs: dict[str, float]) -> tuple[float, str]:
    worst, name = 0.0, ""
    for key in sorted(ours.keys() | theirs.keys()):
        a, b = ours.get(key), theirs.get(key)
        if not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
            if a != b:
                return math.inf, key  # a figure one path has and the other has not
            continue
        d = relative_difference(float(a), float(b))
        if d > worst or not name:
            worst, name = d, key
    return worst, name


def check_case(case: Case, compiled: Callable, fmu: Callable) -> CaseCheck:
    """``compiled(case)`` and ``fmu(case)`` return results with status, diverged_at, table."""
    a, b = compiled(case), fmu(case)
    problems = []
    if a.status != b.status:
        problems.append(f"status {a.status} (compiled) != {b.status} (fmu)")
    times = (a.diverged_at, b.diverged_at)
    if None not in times and relative_difference(*times) > TOLERANCE:
        problems.append(f"diverged at {times[0]} s (compiled) != {times[1]} s (fmu)")
    state = (_largest({n: float(a.table[n][-1]) for n in STATE},
                      {n: float(b.table[n][-1]) for n in STATE})[0]
             if len(a.table) and len(b.table) else math.inf)
    figures, worst = _largest(flatten_metrics(case_metrics(case, a.table)),
                              flatten_metrics(case_metrics(case, b.table)))
    return CaseCheck(case.case_id, (a.status, b.status), times, state, figures, worst,
                     problems)


def pick(spec: SweepSpec, n: int) -> list[Case]:
    """``n`` of the sweep's cases at random, seeded by the sweep's seed, in case order."""
    cases = make_cases(spec)
    chosen = sorted(random.Random(spec.seed).sample(range(len(cases)), min(n, len(cases))))
    return [cases[k] for k in chosen]


def verify(spec: SweepSpec, n: int,
           on_check: Callable[[CaseCheck], None] = lambda _: None) -> list[CaseCheck]:
    """Run ``n`` random cases of ``spec`` compiled and on the FMUs; one check per case."""
    from harness.studies.compiled_runner import CompiledRunner
    from harness.studies.sweep_runners import FmuRunnerFactory

    compiled, fmu = CompiledRunner(spec.controllers), FmuRunnerFactory.prepare()()
    checks = []
    try:
        for case in pick(spec, n):
            checks.append(check_case(case, compiled.run_table, fmu.run_table))
            on_check(checks[-1])
    finally:
        fmu.close()
    return checks


def passed(checks: Sequence[CaseCheck]) -> bool:
    return all(not c.problems and c.largest <= TOLERANCE for c in checks)


def format_check(c: CaseCheck) -> str:
    """One line per case."""
    line = (f"verify {c.case_id}: {c.status[0]} / {c.status[1]} (compiled / fmu); largest "
            f"relative difference: final state {c.final_state:.2e}, metrics {c.figures:.2e} "
            f"({c.worst_figure})")
    return line + "".join(f"; {p}" for p in c.problems)


def format_summary(checks: Sequence[CaseCheck]) -> str:
    state = max((c.final_state for c in checks), default=0.0)
    figures = max((c.figures for c in checks), default=0.0)
    verdict = "ok" if passed(checks) else "FAILED"
    return (f"verify: {len(checks)} case(s) on the FMUs: largest relative difference of the "
            f"final state {state:.2e}, of the RMS figures {figures:.2e} (tolerance "
            f"{TOLERANCE:g}): {verdict}")
