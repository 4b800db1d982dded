"""Sweep options that used to fail late: step/output-interval, the seed, the scheduler
address, oversubscribed workers, and error rows retried on resume."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from harness.cli import main
from harness.studies.executors import SerialExecutor, default_workers
from harness.studies.runs_table import read_runs
from harness.studies.sweep import SweepSpec, make_cases, run_sweep
from tests.helpers.sweep_fakes import FakeFactory

ROOT = Path(__file__).resolve().parents[1]
CORE = ["--engine", "core", "--controllers", "mrise", "--unc", "0", "--magnitude", "1",
        "--t-on", "0.1", "--no-progress"]


@pytest.mark.parametrize("argv, fragment", [
    (["--step", "0.02", "--stop-time", "5"],
     "output-interval: 0.01 s (the letter's, as no --output-interval) is not a positive "
     "multiple of step = 0.02 s; give --output-interval as a multiple of the step"),
    (["--step", "0.002", "--stop-time", "1", "--output-interval", "0.005"],
     "output-interval: 0.005 s is not a positive multiple of step = 0.002 s"),
    (["--output-interval", "nan"], "output-interval: must be a finite number > 0, got nan"),
    (["--output-interval", "-1"], "output-interval: must be a finite number > 0"),
    (["--monte-carlo", "1", "--unc", "0.1", "--seed", "-1"],
     "seed: must be a whole number >= 0, got -1"),
])
def test_a_sweep_that_cannot_run_is_refused_before_anything(tmp_path, capsys, argv, fragment):
    out = tmp_path / "out"
    assert main(["sweep", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize("engine", ["core", pytest.param("fmu", marks=pytest.mark.slow)])
def test_a_coarse_step_runs_with_a_matching_output_interval(tmp_path, capsys, engine):
    out = tmp_path / engine
    argv = ["sweep", "--engine", engine, "--controllers", "mrise", "--unc", "0", "--magnitude",
            "1", "--stop-time", "0.4", "--t-on", "0.2", "--step", "0.02", "--output-interval",
            "0.04", "--workers", "1", "--no-progress", "--out", str(out)]
    assert main(argv) == 0, capsys.readouterr().err
    (row,) = read_runs(out)
    assert row["status"] == "ok", row["message"]
    assert row["output_interval"] == 0.04 and row["rms.X1"] > 0


def test_the_output_interval_changes_the_case_and_its_metrics():
    spec = SweepSpec(engine="core", controllers=("mrise",), unc=(0.2,), magnitudes=(5.0,),
                     stop_time=1.0, step=0.01, t_on=0.5)
    every = make_cases(spec)[0]
    coarse = make_cases(SweepSpec(**{**spec.__dict__, "output_interval": 0.05}))[0]
    assert every.case_id != coarse.case_id and "output_interval" not in every.inputs()
    from harness.studies.sweep import run_case
    from harness.studies.sweep_runners import CoreRunnerFactory

    runner = CoreRunnerFactory()()
    a, b = run_case(runner, every), run_case(runner, coarse)
    assert a["status"] == b["status"] == "ok"
    assert a["rms.X1"] != b["rms.X1"]  # fewer samples, another RMS


def test_error_rows_are_kept_on_resume_unless_retried(tmp_path):
    spec = SweepSpec(controllers=("mrise",), unc=(0.0, 0.1), magnitudes=(1.0, 2.0),
                     stop_time=1.0, t_on=0.5)
    first = run_sweep(spec, tmp_path, SerialExecutor(FakeFactory(fail_magnitude=2.0)),
                      progress=False)
    assert first.counts["error"] == 2
    fixed = SerialExecutor(FakeFactory())
    again = run_sweep(spec, tmp_path, fixed, progress=False)
    assert again.ran == 0 and again.counts["error"] == 2
    retried = run_sweep(spec, tmp_path, fixed, progress=False, retry_errors=True)
    assert (retried.skipped, retried.ran) == (2, 2)
    rows = read_runs(tmp_path)
    assert [r["status"] for r in rows] == ["ok"] * 4
    assert [r["case_id"] for r in rows] == [c.case_id for c in make_cases(spec)]


def test_the_retry_option_from_the_command_line(tmp_path, capsys, monkeypatch):
    import harness.cli.sweep as cli

    argv = ["sweep", "--out", str(tmp_path), "--stop-time", "1", "--t-on", "0.5",
            "--controllers", "mrise", "--unc", "0", "--magnitude", "1,2", "--no-progress"]
    monkeypatch.setattr(cli, "make_executor", lambda settings, factory: SerialExecutor(factory))
    monkeypatch.setattr(cli, "runner_factory", lambda spec: FakeFactory(fail_magnitude=2.0))
    assert main(argv) == 0
    monkeypatch.setattr(cli, "runner_factory", lambda spec: FakeFactory())
    assert main(argv) == 0 and "0 runs in" in capsys.readouterr().out
    assert main([*argv, "--retry-errors"]) == 0
    out = capsys.readouterr().out
    assert "1 run in" in out and "2 ok, 0 diverged, 0 errors" in out
    assert [r["status"] for r in read_runs(tmp_path)] == ["ok", "ok"]


def test_oversubscribed_workers_are_a_warning_not_a_refusal(tmp_path, capsys, monkeypatch):
    import harness.cli.sweep as cli

    monkeypatch.setattr(cli, "runner_factory", lambda spec: FakeFactory())
    many = 2 * default_workers() + 1
    code = main(["sweep", *CORE, "--stop-time", "0.2", "--out", str(tmp_path),
                 "--workers", str(many)])
    err = capsys.readouterr().err
    assert code == 0
    assert f"warning: --workers {many} is more than twice the {default_workers()} core" in err
    assert main(["sweep", *CORE, "--stop-time", "0.2", "--out", str(tmp_path / "b"),
                 "--workers", str(2 * default_workers())]) == 0
    assert "warning" not in capsys.readouterr().err


@pytest.mark.parametrize("address, fragment", [
    ("not-an-address", "--scheduler 'not-an-address' is not a Dask scheduler address"),
    ("tcp://127.0.0.1:9", "cannot connect to the Dask scheduler at 'tcp://127.0.0.1:9'"),
])
def test_a_bad_scheduler_fails_at_once_with_one_line(tmp_path, address, fragment):
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "harness.cli", "sweep", *CORE, "--stop-time",
                           "0.2", "--out", str(out), "--scheduler", address], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith(f"mrise sweep: error: {fragment}")
    # No half-built Client whose finaliser blocks the exit and then complains.
    assert "Exception ignored" not in done.stderr and "Traceback" not in done.stderr
    assert not out.exists()
