"""The ``batch`` engine of the sweeps: a sweep's cases in lock-step blocks, checked where a
verdict could differ.

The cases run in chunks through ``mrise_fmu.compiled.batch.simulate_lockstep`` (the draws
that share everything but their plant advance together, vectorised; the metrics are those
of ``compute_metrics``, the effort relative to each true plant's hover thrust, as the other
engines' rows). Its results agree with the compiled engine's to round-off, not to the bit,
so a verdict could differ where a draw comes to the edge of one: every case the batch
engine reports diverged, and every case that came within ``TILT_MARGIN`` of the domain's
edge (|roll| or |pitch| = pi/2) or within ``BOUND_MARGIN`` of the position-error bound, or
whose body rates turned an angle by more than ``TURN_MARGIN`` of the batch engine's small
angle in a sub-step (where its rotated attitude columns stop being exact:
``mrise_fmu.compiled.vector_plant``), is run again on the compiled engine, whose row is
the one stored; a case whose verdict differs between the two is listed on stderr. Where
the batch engine's loops cannot run (no AVX2: :func:`make_batch_executor`), the compiled
engine runs the sweep, with one line saying why.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from harness.studies.sweep import Case, Outcome, Row, SweepSpec, error_row, make_row

TILT_MARGIN = 1e-3  # rad below pi/2
BOUND_MARGIN = 1e-3  # relative, below the position-error bound
# Of vector_math.SMALL_ANGLE, a sub-step's turn at the rates of the steps' ends (a stage's
# rate differs from them by a sub-step's angular acceleration).
TURN_MARGIN = 0.5
CHUNK = 4096  # cases per lock-step call: the rows are stored as each chunk finishes

Log = Callable[[str], None]


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def near_an_edge(case: Case, result) -> bool:
    """Whether the batch engine's verdict on `case` must be checked on the compiled engine:
    it diverged, came within the margins of the domain's edge or of the bound, or turned
    faster than its rotated columns are exact for."""
    from mrise_fmu.compiled.vector_math import SMALL_ANGLE

    turn = result.largest_rate * case.experiment.step / case.experiment.substeps
    return (result.status != "ok"
            or math.pi / 2 - result.largest_tilt < TILT_MARGIN
            or result.largest_position_error > case.error_bound * (1.0 - BOUND_MARGIN)
            or turn > TURN_MARGIN * SMALL_ANGLE)


@dataclass
class BatchExecutor:
    """Runs a sweep's cases on the batch engine, ``threads`` threads (None: all cores)."""

    controllers: tuple[str, ...]
    threads: int | None = None
    chunk: int = CHUNK
    log: Log = _stderr

    def __post_init__(self) -> None:
        self.rechecked = 0  # cases run again on the compiled engine
        self.disagreements: list[str] = []  # their verdicts' differences, one line each
        self._compiled = None

    def compiled(self):
        """The compiled engine's runner, loaded on first use."""
        if self._compiled is None:
            from harness.studies.compiled_runner import CompiledRunner

            self._compiled = CompiledRunner(self.controllers)
        return self._compiled

    def run(self, cases: Sequence[Case]) -> Iterator[Row]:
        from mrise_fmu.compiled.batch import simulate_lockstep

        for k in range(0, len(cases), self.chunk):
            part = list(cases[k:k + self.chunk])
            started = time.perf_counter()
            try:
                results = simulate_lockstep(
                    [c.experiment for c in part], threads=self.threads,
                    hover_thrust=[c.true_plant().m * c.true_plant().g for c in part])
            except Exception as exc:  # noqa: BLE001 - each case reports it; the sweep goes on
                for case in part:
                    yield error_row(case, f"batch engine: {type(exc).__name__}: {exc}")
                continue
            each = (time.perf_counter() - started) / len(part)
            for case, result in zip(part, results, strict=True):
                if near_an_edge(case, result):
                    yield self._recheck(case, result)
                    continue
                yield make_row(case, Outcome(result.status, result.diverged_at, result.message,
                                             result.metrics), each)

    def _recheck(self, case: Case, result) -> Row:
        """The compiled engine's row of `case`; a verdict that differs is listed."""
        from harness.studies.sweep import run_case

        self.rechecked += 1
        row = run_case(self.compiled(), case)
        if row["status"] != result.status or row["diverged_at"] != result.diverged_at:
            line = (f"batch engine: {case.case_id}: {_verdict(result.status, result.diverged_at)}"
                    f" on the batch engine, {_verdict(row['status'], row['diverged_at'])} on "
                    "the compiled engine; the compiled engine's row is kept")
            self.disagreements.append(line)
            self.log(line)
        return row

    def summary(self) -> str:
        return (f"batch engine: {self.rechecked} case(s) run again on the compiled engine "
                f"(diverged, within {TILT_MARGIN:g} rad of a flip or {BOUND_MARGIN:g} of the "
                "bound, or turning too fast for its rotated attitude columns); "
                f"{len(self.disagreements)} verdict(s) differed"
                + (" (listed above)" if self.disagreements else ""))


def _verdict(status: str, diverged_at: float | None) -> str:
    return status if diverged_at is None else f"{status} at {diverged_at:.6g} s"


def make_batch_executor(spec: SweepSpec, threads: int | None = None,
                        log: Log = _stderr):
    """The batch engine's executor, or, where its loops cannot run (no AVX2), the
    compiled engine's process pool, after one line saying why (the same results, slower)."""
    from mrise_fmu.compiled.vector_math import problem

    why = problem()
    if why is None:
        return BatchExecutor(tuple(spec.controllers), threads, log=log)
    from harness.studies.engines import runner_factory
    from harness.studies.executors import ExecutorSettings, make_executor

    log(f"mrise sweep: warning: the batch engine cannot run here ({why}); the compiled "
        "engine runs the cases instead")
    return make_executor(ExecutorSettings(threads), runner_factory("compiled", spec.controllers))
