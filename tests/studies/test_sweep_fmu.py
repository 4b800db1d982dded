"""The sweep on the real FMU co-simulation: a tiny grid with a short horizon.

One sweep is killed (SIGKILL, as a crash would) in the middle and resumed; its table must
equal an uninterrupted sweep of the same arguments run on a Dask LocalCluster. A run with an
invalid plant parameter must become an error row without disturbing the runs after it on the
same (reused) FMU set.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from harness.cli import build_parser
from harness.cli.sweep import runner_factory, spec_from_args
from harness.studies import sweep_runners
from harness.studies.executors import DaskExecutor, SerialExecutor
from harness.studies.runs_table import RUNS_FILE, read_runs
from harness.studies.sweep import make_cases, run_sweep

pytestmark = pytest.mark.slow  # builds or runs FMUs

ROOT = Path(__file__).resolve().parents[2]


def sweep_args(out: Path, horizon: str = "2") -> list[str]:
    """2 controllers x 2 unc x 2 magnitudes = 8 runs of the FMU co-simulation, each long
    enough (~0.3 s) that the kill lands while runs are still to do."""
    t = horizon
    return ["sweep", "--engine", "fmu", "--controllers", "mrise,rise", "--unc", "0,0.2",
            "--magnitude", "5,10", "--stop-time", t, "--t-on", str(float(t) / 2),
            "--out", str(out), "--workers", "2", "--no-progress"]


def without_wall_time(out: Path) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in read_runs(out)]


def data_rows(out: Path) -> int:
    path = out / RUNS_FILE
    return max(0, path.read_text().count("\n") - 1) if path.exists() else 0


def children(pid: int) -> set[int]:
    found: set[int] = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        text = (task / "children").read_text() if (task / "children").exists() else ""
        found |= {int(p) for p in text.split()}
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(") ")[1][0]
    except (FileNotFoundError, IndexError):
        return False
    return state != "Z"


def test_killed_sweep_resumes_to_the_dask_table(tmp_path, dask_cluster):
    args = sweep_args(tmp_path / "cut")
    spec = spec_from_args(build_parser().parse_args(args))
    factory = runner_factory(spec)  # builds the FMUs if needed, before anything is timed

    # The reference: uninterrupted, on Dask.
    run_sweep(spec, tmp_path / "dask", DaskExecutor(factory, dask_cluster.scheduler_address),
              progress=False)
    reference = without_wall_time(tmp_path / "dask")
    assert len(reference) == 8
    assert {r["status"] for r in reference} == {"ok"}, [r["message"] for r in reference]

    cmd = [sys.executable, "-m", "harness.cli", *args]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while data_rows(tmp_path / "cut") < 2 and proc.poll() is None:
        assert time.monotonic() < deadline, "the sweep wrote no rows"
        time.sleep(0.05)
    if proc.poll() is not None:  # ended on its own (an error, or done): say how, not "killed"
        text = b"".join(proc.communicate()).decode(errors="replace")
        pytest.fail(f"the sweep ended with exit {proc.returncode} before it could be killed, "
                    f"after {data_rows(tmp_path / 'cut')} rows:\n{text[-3000:]}")
    workers = children(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    done_at_kill = len(read_runs(tmp_path / "cut"))
    assert 2 <= done_at_kill < 8, "the sweep finished before it could be killed"
    # The pool workers die with the sweep (no orphan simulations left running).
    deadline = time.monotonic() + 20
    while any(alive(p) for p in workers):
        assert time.monotonic() < deadline, f"orphan workers: {workers}"
        time.sleep(0.1)

    resumed = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert f"({done_at_kill} already done)" in resumed.stdout
    assert without_wall_time(tmp_path / "cut") == reference


def test_an_invalid_parameter_is_an_error_row_and_the_fmus_recover(tmp_path, monkeypatch):
    spec = spec_from_args(build_parser().parse_args(sweep_args(tmp_path, horizon="0.5")))
    good = make_cases(spec)[0]
    # An Experiment cannot hold m = -1 (it is refused when made): the bad case's plant
    # parameters are set on the FMU past it, as a damaged runner would.
    bad = good.with_changes(magnitude=good.magnitude + 1.0)
    overrides = sweep_runners.case_overrides

    def with_bad_mass(case):
        values = overrides(case)
        if case == bad:
            values["plant"]["m"] = -1.0
        return values

    monkeypatch.setattr(sweep_runners, "case_overrides", with_bad_mass)
    rows = list(SerialExecutor(runner_factory(spec)).run([good, bad, good]))
    assert [r["status"] for r in rows] == ["ok", "error", "ok"]
    assert "invalid parameter 'm'" in rows[1]["message"]
    strip = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in (rows[0], rows[2])]
    assert strip[0] == strip[1]  # the reused FMU set gives the same run after a failure
