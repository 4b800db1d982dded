"""The batch engine against the compiled engine, draw by draw (docs/PERFORMANCE.md, "The batch
engine").

The batch engine is not bit for bit the compiled engine (its vector math, 1-4 ulp, where
the compiled engine calls glibc's): its promise is the same verdict (ok / diverged, and the
same time of divergence) on every draw and every metric within ``TOLERANCE`` relative.
:func:`compare` runs the same cases on both engines' batch calls (``simulate_lockstep`` and
``simulate_batch``, the metrics of the same sink code, so only the arithmetic differs) and
checks both; a draw whose verdict differs is listed and run again alone on the compiled
engine (``simulate_compiled``, its table's metrics), whose outcome is reported beside it.

The letter's Monte Carlo (:func:`letter_monte_carlo`): MRISE on the letter's case (helix,
i = 10 from 25 s, tuned gains, 50 s at 0.25 ms), the 12 plant parameters drawn independently
in nominal (1 +/- 0.2), draws 0.. of seed 0, as ``mrise sweep --monte-carlo N --unc 0.2
--magnitude 10 --controllers mrise`` runs them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from harness.studies.sweep import Case, SweepSpec, flatten_metrics, make_cases
from harness.studies.verify import relative_difference

TOLERANCE = 1e-9  # relative, every metric figure and the final state of a draw ok on both


def letter_monte_carlo(draws: int, seed: int = 0, **fixed) -> list[Case]:
    """The letter's case, ``draws`` independent plants at unc 0.2 (see the module doc);
    ``fixed``: SweepSpec's keywords (``stop_time``, ``step``) to change it."""
    return make_cases(SweepSpec(controllers=("mrise",), unc=(0.2,), magnitudes=(10.0,),
                                monte_carlo=draws, seed=seed, engine="batch", **fixed))


@dataclass
class Disagreement:
    """A draw whose verdict differs: each engine's, and the compiled engine's alone."""

    case_id: str
    batch: tuple[str, float | None]
    compiled: tuple[str, float | None]
    alone: tuple[str, float | None]

    def line(self) -> str:
        def verdict(v: tuple[str, float | None]) -> str:
            return v[0] if v[1] is None else f"{v[0]} at {v[1]:.6g} s"

        return (f"{self.case_id}: {verdict(self.batch)} (batch), {verdict(self.compiled)} "
                f"(compiled), {verdict(self.alone)} (compiled, run again alone)")


@dataclass
class Agreement:
    """The two engines on the same draws."""

    draws: int
    diverged: int  # on the compiled engine
    batch_wall_s: float
    compiled_wall_s: float
    largest: float  # relative, over every figure of every draw ok on both
    worst: str  # where: case id and figure
    disagreements: list[Disagreement] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.disagreements and self.largest <= TOLERANCE

    def summary(self) -> str:
        verdict = "passed" if self.passed else "FAILED"
        return (f"agreement, batch vs compiled engine: {self.draws} draws ({self.diverged} "
                f"diverged on the compiled engine), the same verdict on "
                f"{self.draws - len(self.disagreements)}; largest relative difference of a "
                f"metric or final state {self.largest:.2e} ({self.worst}), tolerance "
                f"{TOLERANCE:g}: {verdict}; wall time batch {self.batch_wall_s:.1f} s, "
                f"compiled {self.compiled_wall_s:.1f} s ({self.speedup:.1f}x)")

    @property
    def speedup(self) -> float:
        return self.compiled_wall_s / self.batch_wall_s if self.batch_wall_s else math.nan


def _hover(cases: Sequence[Case]) -> list[float]:
    return [c.true_plant().m * c.true_plant().g for c in cases]


def compare(cases: Sequence[Case], threads: int | None = None) -> Agreement:
    """Run `cases` on both engines (see the module doc) and compare them draw by draw."""
    from mrise_fmu.compiled import simulate_batch, simulate_compiled
    from mrise_fmu.compiled.batch import simulate_lockstep

    experiments = [c.experiment for c in cases]
    started = time.perf_counter()
    ours = simulate_lockstep(experiments, threads=threads, hover_thrust=_hover(cases))
    batch_wall = time.perf_counter() - started
    started = time.perf_counter()
    theirs = simulate_batch(experiments, threads=threads, hover_thrust=_hover(cases))
    compiled_wall = time.perf_counter() - started
    largest, worst, disagreements = 0.0, "-", []
    for case, a, b in zip(cases, ours, theirs, strict=True):
        if a.status != b.status or a.diverged_at != b.diverged_at:
            alone = simulate_compiled(case.experiment)
            disagreements.append(Disagreement(case.case_id, (a.status, a.diverged_at),
                                              (b.status, b.diverged_at),
                                              (alone.status, alone.diverged_at)))
            continue
        figures = _differences(a, b)
        for name, d in figures.items():
            if d > largest:
                largest, worst = d, f"{case.case_id} {name}"
    return Agreement(len(cases), sum(r.status != "ok" for r in theirs), batch_wall,
                     compiled_wall, largest, worst, disagreements)


def _differences(a, b) -> dict[str, float]:
    """Relative difference per metric figure (and per final state, for an ok run)."""
    ours, theirs = flatten_metrics(a.metrics), flatten_metrics(b.metrics)
    out = {}
    for key in ours.keys() | theirs.keys():
        x, y = ours.get(key), theirs.get(key)
        if x is None or y is None:
            out[key] = 0.0 if x is y else math.inf  # a window one engine has, not the other
        else:
            out[key] = relative_difference(float(x), float(y))
    if a.status == "ok":
        for k, (x, y) in enumerate(zip(a.final_state, b.final_state, strict=True)):
            out[f"final_state.{k}"] = relative_difference(x, y)
    return out
