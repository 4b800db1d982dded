"""Step convergence: the numerics of order and limit, the study on the core loop, the CLI."""

from __future__ import annotations

import json
import math

import pytest

from harness.cli import main
from harness.studies.convergence import (
    GROUPS,
    WINDOWS,
    analyse,
    check_steps,
    observed_order,
    run_study,
)
from harness.studies.executors import SerialExecutor
from harness.studies.sweep import Case
from harness.studies.sweep_runners import CoreRunnerFactory
from mrise_fmu.experiment import LETTER


@pytest.mark.parametrize("order", [1.0, 2.0])
def test_order_and_limit_of_a_known_sequence(order):
    steps = (4e-3, 2e-3, 1e-3, 5e-4)
    values = [0.5 + 3.0 * h ** order for h in steps]
    conv = analyse(steps, values)
    assert conv.order == pytest.approx(order, rel=1e-9)
    assert conv.limit == pytest.approx(0.5, rel=1e-9)
    # Within 1 % of 0.5: 3 h^p <= 0.005.
    expected = max(h for h in steps if 3.0 * h ** order <= 0.005)
    assert conv.converged_at == expected


def test_no_order_from_round_off_or_a_non_monotone_sequence():
    assert observed_order((4e-3, 2e-3, 1e-3), (1.0, 1.0, 1.0)) is None
    assert observed_order((4e-3, 2e-3, 1e-3), (1.0, 1.1, 1.0)) is None
    conv = analyse((2e-3, 1e-3), (1.02, 1.0))  # two steps: no order, the finest is the limit
    assert conv.order is None and conv.limit == 1.0 and conv.converged_at == 1e-3


@pytest.mark.parametrize("steps, culprit", [
    ((), "at least one"), ((0.0,), "0.0"), ((-1e-3,), "-0.001"), ((math.nan,), "nan"),
    ((math.inf,), "inf"), ((0.003,), "0.003"), ((1e-3, 1e-3), "twice")])
def test_bad_steps_are_named(steps, culprit):
    with pytest.raises(ValueError, match="--steps") as info:
        check_steps(steps, 50.0, 0.01)
    assert culprit in str(info.value)


def short_case() -> Case:
    return Case(LETTER.with_changes(unc=0.2, magnitude=10.0, stop_time=2.0, step=1e-3,
                                    t_on=1.0))


def test_the_closed_loop_converges_at_first_order():
    # The zero-order hold of the command makes every figure first order in h (the laws'
    # own quadratures are exact or second order): the letter's case has this property
    # after the onset, and so has its first 2 s.
    steps = (5e-3, 2.5e-3, 1.25e-3)
    study = run_study(SerialExecutor(CoreRunnerFactory()), short_case(), ("mrise", "rise"),
                      steps)
    assert not study.failed()
    for controller in ("mrise", "rise"):
        after = study.figures[controller]["rms_after_disturbance"]
        for group in GROUPS:
            assert 0.8 <= after[group].order <= 1.6, (controller, group, after[group].order)


def test_json_has_the_documented_shape(capsys, tmp_path):
    code = main(["convergence", "--stop-time", "0.5", "--t-on", "0.25", "--steps",
                 "0.005,0.0025,0.00125", "--workers", "1", "--json", "--out", str(tmp_path)])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["steps"] == [0.005, 0.0025, 0.00125]
    for key in ("order", "limit", "converged_at"):
        assert set(out[key]) == {"mrise", "rise"}
        assert set(out[key]["mrise"]) == set(WINDOWS)
    for window in WINDOWS:
        assert set(out["controllers"]["rise"][window]) == set(GROUPS)
        assert len(out["controllers"]["rise"][window]["X3"]) == 3
    assert (tmp_path / "convergence.png").stat().st_size > 0
    assert json.loads((tmp_path / "convergence.json").read_text()) == out


def exit_code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's own refusals
        return int(exc.code)


@pytest.mark.parametrize("argv, culprit", [
    (["--steps", ""], "--steps"), (["--steps", "0"], "0.0"), (["--steps", "nan"], "nan"),
    (["--steps", "-0.001"], "-0.001"), (["--steps", "0.003"], "0.003"),
    (["--steps", "0.001,x"], "--steps"), (["--controllers", "no-such-law"], "no-such-law")])
def test_bad_options_exit_2_before_anything_runs(argv, culprit, capsys, tmp_path):
    out = tmp_path / "never"
    assert exit_code(["convergence", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]  # argparse prints its usage above the one line
    assert culprit in last and "error" in last and "Traceback" not in err
    assert not out.exists()
