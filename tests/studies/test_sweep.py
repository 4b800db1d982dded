"""Sweep mechanics with a cheap fake runner: cases, resume, failures, executors, manifest."""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest

from harness.studies.executors import (
    CRASH_MESSAGE,
    DaskExecutor,
    ExecutorSettings,
    ProcessExecutor,
    SerialExecutor,
    make_executor,
)
from harness.studies.runs_table import RUNS_FILE, RunsTable, SweepDirError, read_runs
from harness.studies.sweep import (
    LETTER_MAGNITUDES,
    LETTER_UNC,
    MC_PARAMETERS,
    NOMINAL_PLANT,
    Case,
    Row,
    SpecError,
    SweepSpec,
    draw_plant,
    make_cases,
    run_sweep,
)
from mrise_fmu.experiment import LETTER, LETTER_COMPARED
from tests.helpers.sweep_fakes import FakeFactory

SMALL = SweepSpec(unc=(0.0, 0.1), magnitudes=(1.0, 2.0, 3.0), stop_time=1.0,
                  t_on=0.5)


def table(out: Path) -> list[Row]:
    """The stored rows without wall time (the only column allowed to differ), by case id."""
    rows = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in read_runs(out)]
    return sorted(rows, key=lambda r: r["case_id"])


class StopAfter:
    """An executor that behaves like Ctrl-C after ``k`` rows have been stored."""

    def __init__(self, inner, k: int) -> None:
        self.inner, self.k = inner, k

    def run(self, cases: Sequence[Case]) -> Iterator[Row]:
        for n, row in enumerate(self.inner.run(cases)):
            if n == self.k:
                raise KeyboardInterrupt
            yield row


# Cases -------------------------------------------------------------------------


def test_default_grid_is_the_letters():
    cases = make_cases(SweepSpec())
    assert len(cases) == 2 * len(LETTER_UNC) * len(LETTER_MAGNITUDES) == 140
    assert LETTER_UNC == (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
    assert {c.controller for c in cases} == set(LETTER_COMPARED)
    assert all(c.stop_time == 50.0 and c.step == LETTER.step and c.preset == "tuned"
               for c in cases)
    assert all((c.trajectory, c.speed, c.t_on, c.disturbance) == ("helix", 1.0, 25.0, "sinusoid")
               for c in cases)
    assert all(c.plant == () and c.plant_unc == c.unc for c in cases)


def test_case_ids_are_unique_and_depend_only_on_defining_inputs():
    ids = [c.case_id for c in make_cases(SweepSpec())]
    assert len(set(ids)) == len(ids)
    assert ids == [c.case_id for c in make_cases(SweepSpec())]
    # Another list containing the same case gives it the same id (a grid can grow).
    wider = {c.case_id for c in make_cases(SweepSpec(unc=(0.0, 0.1, 0.5)))}
    assert set(c.case_id for c in make_cases(SweepSpec(unc=(0.0, 0.1)))) <= wider
    # ... and any defining input changes it.
    base = make_cases(SweepSpec(unc=(0.1,), magnitudes=(1.0,)))[0]
    for other in (SweepSpec(unc=(0.1,), magnitudes=(1.0,), stop_time=20.0),
                  SweepSpec(unc=(0.1,), magnitudes=(1.0,), preset="paper"),
                  SweepSpec(unc=(0.1,), magnitudes=(1.0,), t_on=1.0)):
        assert make_cases(other)[0].case_id != base.case_id


def test_monte_carlo_same_seed_gives_identical_draws():
    spec = SweepSpec(unc=(0.1, 0.3), magnitudes=(5.0,), monte_carlo=4, seed=7)
    a, b = make_cases(spec), make_cases(spec)
    assert [c.plant for c in a] == [c.plant for c in b]
    assert [c.case_id for c in a] == [c.case_id for c in b]
    other = make_cases(SweepSpec(unc=(0.1, 0.3), magnitudes=(5.0,), monte_carlo=4, seed=8))
    assert [c.plant for c in a] != [c.plant for c in other]
    assert len(a) == 2 * 2 * 4 and len({c.case_id for c in a}) == len(a)


def test_monte_carlo_draws_are_independent_and_within_the_spread():
    draws = [dict(draw_plant(3, k, 0.3)) for k in range(200)]
    for name in MC_PARAMETERS:
        factors = [d[name] / NOMINAL_PLANT[name] - 1.0 for d in draws]
        assert all(-0.3 <= f <= 0.3 for f in factors)
        assert max(factors) > 0.25 and min(factors) < -0.25  # uniform over the whole band
    # Parameters are drawn independently of each other (no common factor).
    m = [d["m"] / NOMINAL_PLANT["m"] for d in draws]
    j1 = [d["J1"] / NOMINAL_PLANT["J1"] for d in draws]
    mean_m, mean_j = sum(m) / len(m), sum(j1) / len(j1)
    cov = sum((x - mean_m) * (y - mean_j) for x, y in zip(m, j1)) / len(m)
    corr = cov / math.sqrt(sum((x - mean_m) ** 2 for x in m) / len(m)
                           * sum((y - mean_j) ** 2 for y in j1) / len(j1))
    assert abs(corr) < 0.2
    assert "g" not in MC_PARAMETERS and len(MC_PARAMETERS) == 12


def test_monte_carlo_plants_are_shared_by_controllers_and_set_with_unc_zero():
    cases = make_cases(SweepSpec(unc=(0.2,), magnitudes=(1.0,), monte_carlo=3, seed=1))
    by_draw: dict[int, set] = {}
    for c in cases:
        assert c.plant_unc == 0.0 and c.unc == 0.2
        by_draw.setdefault(c.draw, set()).add(c.plant)
    assert all(len(p) == 1 for p in by_draw.values())  # both controllers, same plant
    # Draw k does not depend on N, so a study can be extended with more draws.
    more = make_cases(SweepSpec(unc=(0.2,), magnitudes=(1.0,), monte_carlo=5, seed=1))
    assert {c.case_id for c in cases} <= {c.case_id for c in more}


@pytest.mark.parametrize("kwargs, fragment", [
    ({"controllers": ("mrise", "no-such-law")}, "unknown controller 'no-such-law'"),
    ({"unc": (0.1, -0.2)}, r"unc: must be a finite number in \[0, 1\), got -0.2"),
    ({"unc": (0.1, 0.1)}, "duplicates"),
    ({"magnitudes": (float("nan"),)}, "magnitude: must be a finite number, got nan"),
    ({"step": 0.003}, "does not divide"),
    ({"stop_time": -1.0}, "stop-time"),
    ({"preset": "no-such-preset"}, "unknown preset"),
    ({"engine": "no-such-engine"}, "unknown engine"),
    ({"trajectory": "no-such-reference"}, "unknown trajectory"),
    ({"monte_carlo": -1}, "monte-carlo"),
])
def test_bad_sweep_arguments_are_clear_errors(kwargs, fragment):
    with pytest.raises(SpecError, match=fragment.replace("(", r"\(")):
        SweepSpec(**kwargs)


# Resume and the table ------------------------------------------------------------


def test_interrupted_sweep_resumes_to_the_same_table(tmp_path):
    factory = FakeFactory(fail_magnitude=2.0, diverge_unc=0.1)
    reference = run_sweep(SMALL, tmp_path / "ref", SerialExecutor(factory), progress=False)
    assert reference.complete and reference.ran == 12

    with pytest.raises(KeyboardInterrupt):
        run_sweep(SMALL, tmp_path / "cut", StopAfter(SerialExecutor(factory), 5),
                  progress=False)
    assert len(read_runs(tmp_path / "cut")) == 5
    resumed = run_sweep(SMALL, tmp_path / "cut", SerialExecutor(factory), progress=False)
    assert (resumed.skipped, resumed.ran) == (5, 7)
    assert table(tmp_path / "cut") == table(tmp_path / "ref")
    # A finished table is in case order whatever happened on the way.
    assert [r["case_id"] for r in read_runs(tmp_path / "cut")] == \
        [c.case_id for c in make_cases(SMALL)]
    # Running again does nothing and loses nothing.
    again = run_sweep(SMALL, tmp_path / "cut", SerialExecutor(factory), progress=False)
    assert again.ran == 0 and table(tmp_path / "cut") == table(tmp_path / "ref")


def test_a_torn_last_line_is_dropped_and_that_run_redone(tmp_path):
    factory = FakeFactory()
    run_sweep(SMALL, tmp_path / "ref", SerialExecutor(factory), progress=False)
    out = tmp_path / "torn"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(SMALL, out, StopAfter(SerialExecutor(factory), 4), progress=False)
    # What a kill in the middle of a write leaves: half a row, no newline.
    lines = (tmp_path / "ref" / RUNS_FILE).read_text().splitlines(keepends=True)
    with open(out / RUNS_FILE, "a") as fh:
        fh.write(lines[7][: len(lines[7]) // 2])
    summary = run_sweep(SMALL, out, SerialExecutor(factory), progress=False)
    assert (summary.skipped, summary.ran) == (4, 8)
    assert table(out) == table(tmp_path / "ref")


def test_the_header_widens_when_metrics_first_appear(tmp_path):
    path = tmp_path / RUNS_FILE
    t = RunsTable(path)
    t.append({"case_id": "a", "status": "error", "message": "boom\nline two"})
    t.append({"case_id": "b", "status": "ok", "message": "", "rms.X1": 0.1 + 0.2})
    rows = read_runs(path)
    assert [r["case_id"] for r in rows] == ["a", "b"]
    assert rows[0]["rms.X1"] is None and rows[0]["message"] == "boom | line two"
    assert rows[1]["rms.X1"] == 0.1 + 0.2  # floats round-trip exactly
    assert RunsTable(path).case_ids() == {"a", "b"}


def test_resuming_with_other_arguments_is_refused(tmp_path):
    run_sweep(SMALL, tmp_path, SerialExecutor(FakeFactory()), progress=False)
    other = SweepSpec(unc=(0.0, 0.1), magnitudes=(1.0, 2.0, 3.0), stop_time=2.0,
                      t_on=0.5)
    with pytest.raises(SweepDirError, match=r"stop_time: 1.0 in sweep.json, 2.0 now"):
        run_sweep(other, tmp_path, SerialExecutor(FakeFactory()), progress=False)
    assert len(read_runs(tmp_path)) == 12  # untouched


def test_a_table_without_manifest_is_not_overwritten(tmp_path):
    (tmp_path / RUNS_FILE).write_text("case_id,status\nx,ok\n")
    with pytest.raises(SweepDirError, match="not a directory written by"):
        run_sweep(SMALL, tmp_path, SerialExecutor(FakeFactory()), progress=False)


# Failures and executors -------------------------------------------------------------


def test_failing_and_crashing_runs_are_recorded_and_the_others_finish(tmp_path):
    factory = FakeFactory(fail_magnitude=2.0, crash_magnitude=3.0)
    summary = run_sweep(SMALL, tmp_path, ProcessExecutor(factory, 2), progress=False)
    rows = {r["case_id"]: r for r in read_runs(tmp_path)}
    assert summary.complete and len(rows) == 12
    for case in make_cases(SMALL):
        row = rows[case.case_id]
        if case.magnitude == 2.0:
            assert row["status"] == "error"
            assert row["message"] == "ValueError: magnitude 2.0 rejected | second line"
        elif case.magnitude == 3.0:
            assert row["status"] == "error" and row["message"] == CRASH_MESSAGE
        else:
            assert row["status"] == "ok" and row["rms.X1"] > 0
    assert summary.counts == {"ok": 4, "diverged": 0, "error": 8}


def test_the_pool_keeps_a_bounded_window_and_loses_no_queued_case_on_a_crash(
        tmp_path, monkeypatch):
    """Cases are submitted a few per worker at a time (a 60,000-run sweep once made the
    parent as busy as a worker); a crash with cases still queued redoes them all."""
    from concurrent.futures import ProcessPoolExecutor

    in_flight, most = set(), [0]
    submit = ProcessPoolExecutor.submit

    def counting_submit(self, fn, *args, **kwargs):
        fut = submit(self, fn, *args, **kwargs)
        in_flight.add(fut)
        fut.add_done_callback(in_flight.discard)
        most[0] = max(most[0], len(in_flight))
        return fut

    monkeypatch.setattr(ProcessPoolExecutor, "submit", counting_submit)
    executor = ProcessExecutor(FakeFactory(crash_magnitude=1.0), 2)
    executor.window_per_worker = 1
    summary = run_sweep(SMALL, tmp_path, executor, progress=False)
    rows = {r["case_id"]: r for r in read_runs(tmp_path)}
    assert summary.complete and len(rows) == len(make_cases(SMALL)) == 12
    assert most[0] <= 2
    for case in make_cases(SMALL):
        expected = "error" if case.magnitude == 1.0 else "ok"
        assert rows[case.case_id]["status"] == expected


def test_a_runner_that_cannot_be_built_gives_error_rows(tmp_path):
    summary = run_sweep(SMALL, tmp_path, ProcessExecutor(FakeFactory(fail_setup=True), 2),
                        progress=False)
    rows = read_runs(tmp_path)
    assert summary.complete and len(rows) == 12
    assert all(r["status"] == "error" and "runner setup failed: RuntimeError: cannot load"
               in r["message"] for r in rows)


def test_each_pool_worker_builds_its_runner_once(tmp_path):
    builds = tmp_path / "builds"
    builds.mkdir()
    run_sweep(SMALL, tmp_path / "out", ProcessExecutor(FakeFactory(str(builds), delay=0.05), 2),
              progress=False)
    made = list(builds.iterdir())
    assert len(made) == 2  # two workers, twelve runs
    assert len({p.name.split("-")[0] for p in made}) == 2
    assert str(os.getpid()) not in {p.name.split("-")[0] for p in made}


def test_process_pool_and_serial_give_the_same_rows(tmp_path):
    factory = FakeFactory(fail_magnitude=1.0, diverge_unc=0.0)
    run_sweep(SMALL, tmp_path / "serial", SerialExecutor(factory), progress=False)
    run_sweep(SMALL, tmp_path / "pool", make_executor(ExecutorSettings(workers=2), factory),
              progress=False)
    assert table(tmp_path / "pool") == table(tmp_path / "serial")


@pytest.mark.slow  # starts a cluster
def test_dask_gives_the_same_rows_as_the_process_pool(tmp_path, dask_cluster):
    factory = FakeFactory(fail_magnitude=2.0, diverge_unc=0.1)
    run_sweep(SMALL, tmp_path / "pool", ProcessExecutor(factory, 2), progress=False)
    settings = ExecutorSettings(scheduler=dask_cluster.scheduler_address)
    executor = make_executor(settings, factory)
    assert isinstance(executor, DaskExecutor)
    run_sweep(SMALL, tmp_path / "dask", executor, progress=False)
    assert table(tmp_path / "dask") == table(tmp_path / "pool")
    assert {r["status"] for r in read_runs(tmp_path / "dask")} == {"ok", "diverged", "error"}


def test_independent_grid_draws_one_plant_per_cell_and_letter_is_unchanged():
    letter = make_cases(SweepSpec(unc=(0.0, 0.2), magnitudes=(1.0,)))
    assert [c.case_id for c in letter] == [
        c.case_id for c in make_cases(SweepSpec(unc=(0.0, 0.2), magnitudes=(1.0,),
                                                uncertainty="letter", seed=5))]
    assert "uncertainty" not in SweepSpec().to_dict()  # old sweep folders resume unchanged
    spec = SweepSpec(unc=(0.1, 0.2), magnitudes=(1.0,), uncertainty="independent", seed=5)
    cases = make_cases(spec)
    assert all(c.plant and c.draw is None for c in cases)
    by_unc = {c.unc: dict(c.plant) for c in cases if c.controller == "mrise"}
    nominal = NOMINAL_PLANT
    for name in nominal:  # the same normalised draw at both levels (common random numbers)
        f1 = (by_unc[0.1][name] / nominal[name] - 1) / 0.1
        f2 = (by_unc[0.2][name] / nominal[name] - 1) / 0.2
        assert f1 == pytest.approx(f2, rel=1e-9)
    other = make_cases(SweepSpec(unc=(0.1, 0.2), magnitudes=(1.0,), uncertainty="independent",
                                 seed=6))
    assert {c.case_id for c in other}.isdisjoint({c.case_id for c in cases})
    assert SweepSpec(uncertainty="independent").to_dict()["seed"] == 0


def test_unknown_uncertainty_model_and_negative_seed_are_refused():
    with pytest.raises(SpecError, match="uncertainty"):
        SweepSpec(uncertainty="gaussian")
    with pytest.raises(SpecError, match="seed"):
        SweepSpec(monte_carlo=2, seed=-1)
