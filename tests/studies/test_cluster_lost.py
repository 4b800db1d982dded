"""A Dask sweep whose scheduler or every worker dies ends non-zero and leaves the unfinished
cases without a row, so that a resume runs them (issue 19, item 4)."""

from __future__ import annotations

import threading

import pytest

from harness.studies.executors import ClusterLostError, DaskExecutor
from harness.studies.runs_table import read_runs
from harness.studies.sweep import SweepSpec, run_sweep
from tests.helpers.dask_cluster import local_cluster
from tests.helpers.sweep_fakes import FakeFactory

SPEC = SweepSpec(controllers=("mrise",), unc=(0.0, 0.1), magnitudes=(1.0, 2.0, 3.0, 4.0),
                 stop_time=1.0, t_on=0.5)


def _cluster(workers: int = 1):
    pytest.importorskip("distributed")
    return local_cluster(workers)


def _after_first_row(out, action) -> threading.Thread:
    """Run `action` once runs.csv has its first row (from another thread)."""
    def watch() -> None:
        import time

        while not (out / "runs.csv").exists():
            time.sleep(0.05)
        action()

    thread = threading.Thread(target=watch, daemon=True)
    thread.start()
    return thread


@pytest.mark.slow
def test_a_dead_scheduler_ends_the_sweep_and_leaves_unfinished_cases_unrun(tmp_path, capfd):
    cluster = _cluster()
    executor = DaskExecutor(FakeFactory(delay=0.5), cluster.scheduler_address)
    executor.poll_s = 0.5
    capfd.readouterr()
    _after_first_row(tmp_path, cluster.close)
    with pytest.raises(ClusterLostError, match="was lost"):
        run_sweep(SPEC, tmp_path, executor, progress=False)
    rows = read_runs(tmp_path)
    assert 1 <= len(rows) < 8
    assert all(r["status"] == "ok" for r in rows)  # no error row for an unfinished case
    # Dask's own log lines and tracebacks are not the sweep's output (issue 26.6); the
    # local cluster's worker processes print to the same stderr (a real cluster's, to its
    # own machines'), so theirs are left out here.
    printed = [line for line in "".join(capfd.readouterr()).splitlines()
               if "distributed.worker" not in line and "distributed.nanny" not in line]
    assert not [line for line in printed if "Traceback" in line or "distributed." in line], \
        printed


@pytest.mark.slow
def test_a_cluster_without_workers_ends_the_sweep(tmp_path):
    cluster = _cluster()
    try:
        executor = DaskExecutor(FakeFactory(delay=0.5), cluster.scheduler_address)
        executor.poll_s, executor.no_worker_grace_s = 0.5, 3.0
        _after_first_row(tmp_path, lambda: cluster.scale(0))
        with pytest.raises(ClusterLostError, match="no worker"):
            run_sweep(SPEC, tmp_path, executor, progress=False)
        rows = read_runs(tmp_path)
        assert 1 <= len(rows) < 8 and all(r["status"] == "ok" for r in rows)
    finally:
        cluster.close()
