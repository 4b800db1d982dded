"""A sweep's pool size without --workers: the count of least estimated wall time, from the
run count and this machine's measured start-up and cost per step (harness.studies.pool_size);
timings are not asserted (the machine is shared), the choice and its inputs are."""

from __future__ import annotations

import pytest

from harness.studies import pool_size
from harness.studies.executors import ProcessExecutor
from harness.studies.sweep import Case, SweepSpec, make_cases
from mrise_fmu.experiment import LETTER
from tests.helpers.sweep_fakes import FakeFactory

COMPILED, FMU = "CompiledRunnerFactory", "FmuRunnerFactory"


@pytest.fixture(autouse=True)
def costs(tmp_path, monkeypatch):
    """A machine that has measured nothing yet (its own costs file)."""
    path = tmp_path / "sweep-costs.json"
    monkeypatch.setattr(pool_size, "costs_file", lambda: path)
    return path


def letter_runs(n: int) -> list[Case]:
    """n of the default grid's runs (50 s at 0.25 ms)."""
    return [Case(LETTER.with_changes(unc=0.3 * k / n)) for k in range(n)]


def test_below_the_break_even_one_worker_is_faster_above_it_every_core():
    # The defaults: S(1) = 1.9 s, S(2) = 2.65 s, a compiled 50 s run 0.092 s (2 cores).
    assert [pool_size.choose(letter_runs(n), COMPILED, cores=2) for n in (1, 5, 17)] == [1] * 3
    assert [pool_size.choose(letter_runs(n), COMPILED, cores=2) for n in (18, 20, 140)] == [2] * 3
    # The default grid itself, as `mrise sweep --engine compiled` makes it.
    assert pool_size.choose(make_cases(SweepSpec(engine="compiled")), COMPILED, cores=2) == 2
    # An FMU run costs seconds: two runs already pay for a second worker.
    assert pool_size.choose(letter_runs(2), FMU, cores=2) == 2
    assert pool_size.choose(letter_runs(1), FMU, cores=8) == 1  # never more than the runs
    assert pool_size.choose(letter_runs(500), FMU, cores=1) == 1
    # Shorter runs move the break-even up: 1 s runs of the compiled engine.
    short = [c.with_changes(stop_time=1.0) for c in letter_runs(200)]
    assert pool_size.choose(short, COMPILED, cores=2) == 1


def test_a_pool_records_its_costs_and_the_next_choice_reads_them(costs):
    assert pool_size.startup_s(COMPILED, 2) == pytest.approx(2.65)
    pool_size.record(COMPILED, 2, 100.0, [(0.5, 200_000.0), (0.7, 200_000.0)])
    assert pool_size.startup_s(COMPILED, 2) == 100.0
    assert pool_size.step_s(COMPILED) == pytest.approx(1.2 / 400_000)
    # On this machine a pool of two costs 100 s: 140 runs of 0.6 s stay on one worker.
    assert pool_size.choose(letter_runs(140), COMPILED, cores=2) == 1
    pool_size.record(COMPILED, 2, 20.0, [])  # a running mean, the runs' figure kept
    assert pool_size.startup_s(COMPILED, 2) == pytest.approx(60.0)
    assert pool_size.step_s(COMPILED) == pytest.approx(1.2 / 400_000)
    assert pool_size.startup_s(COMPILED, 1) == pytest.approx(1.9)  # not measured: default


@pytest.mark.parametrize("text", ["", "not json", "[1, 2]", '{"CompiledRunnerFactory": 3}',
                                  '{"CompiledRunnerFactory": {"startup_s": {"2": -1}, '
                                  '"step_s": "x"}}'])
def test_a_damaged_costs_file_gives_the_defaults_and_is_rewritten(costs, text):
    costs.write_text(text)
    assert pool_size.startup_s(COMPILED, 2) == pytest.approx(2.65)
    assert pool_size.step_s(COMPILED) == pool_size.DEFAULT_STEP_S[COMPILED]
    pool_size.record(COMPILED, 1, 1.0, [(1.0, 1e6)])
    assert pool_size.startup_s(COMPILED, 1) == 1.0 and pool_size.step_s(COMPILED) == 1e-6


@pytest.mark.slow  # starts a process pool
def test_a_sweep_without_workers_starts_the_pool_its_runs_pay_for(costs):
    executor = ProcessExecutor(FakeFactory())  # no --workers
    cases = [c.with_changes(stop_time=0.01) for c in letter_runs(3)]
    rows = list(executor.run(cases))
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert executor.workers == 1  # three runs of 40 steps: not worth a second worker
    assert pool_size.startup_s("FakeFactory", 1) > 0  # measured and recorded
    assert ProcessExecutor(FakeFactory(), 3).workers == 3  # given: used as given
