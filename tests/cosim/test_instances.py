"""FMU instances are kept and reused across runners (pythonfmu leaks at every instantiation):
a reused instance gives exactly the results of a fresh one, and its log reaches its new
master only."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from harness.cosim import instances
from harness.cosim.experiment import ExperimentRunner, letter_system, run_experiment
from mrise_fmu.experiment import LETTER

pytestmark = pytest.mark.slow  # every test here runs the FMUs

CASE = LETTER.with_changes(stop_time=0.3, t_on=0.1, unc=0.2, magnitude=5.0)


def test_a_second_run_experiment_reuses_the_instances_with_identical_results():
    first = run_experiment(CASE)
    kept = instances.idle_count()
    path_length = len(sys.path)  # pythonfmu adds one entry per fmi2Instantiate
    second = run_experiment(CASE)
    assert first.status == second.status == "ok"
    assert kept >= 4 and instances.idle_count() == kept  # taken and given back
    assert len(sys.path) == path_length  # nothing instantiated again
    assert first.table.dtype == second.table.dtype
    for name in first.table.dtype.names:
        np.testing.assert_array_equal(first.table[name], second.table[name])


def test_reused_instances_start_from_their_defaults_not_the_last_run():
    run_experiment(LETTER.with_changes(stop_time=0.3, t_on=0.1, unc=0.0, magnitude=0.0,
                              controller="rise"))
    again = run_experiment(CASE)
    with ExperimentRunner(letter_system(CASE)) as a, ExperimentRunner(letter_system(CASE)) as b:
        # Two runners open at once: the second cannot take the first's instances.
        fresh_a, fresh_b = a.run(), b.run()
    for name in again.table.dtype.names:
        np.testing.assert_array_equal(again.table[name], fresh_a.table[name])
        np.testing.assert_array_equal(fresh_a.table[name], fresh_b.table[name])


def test_the_log_of_a_reused_instance_reaches_its_new_master_only():
    diverge = {"disturbance": {"magnitude": 1e5, "t_on": 0.0}}
    with ExperimentRunner(letter_system(CASE)) as old:
        assert old.run().status == "ok"
        old_master = old.master
    with ExperimentRunner(letter_system(CASE)) as new:
        result = new.run(overrides=diverge)
        assert result.status == "diverged"
        assert "QuadrotorPlant: stopped" in result.message
        assert any("stopped" in m.message for m in new.master.log)
    assert not any("stopped" in m.message for m in old_master.log)
