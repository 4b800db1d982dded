"""``mrise sweep --engine compiled --verify N``: random cases re-run on the FMUs."""

from __future__ import annotations

import math

import pytest

from harness.cli import main
from harness.studies import verify
from harness.studies.sweep import SweepSpec, make_cases

pytest.importorskip("numba")


def test_relative_difference_is_relative_but_near_zero():
    assert verify.relative_difference(1.0, 1.0 + 1e-10) == pytest.approx(1e-10, rel=1e-3)
    assert verify.relative_difference(-2.0, -2.0) == 0.0
    # Round-off around zero is absolute, not a 100 % difference.
    assert verify.relative_difference(1e-17, -1e-17) == pytest.approx(2e-5)
    assert verify.relative_difference(1.0, math.nan) == math.inf
    assert verify.relative_difference(math.inf, math.inf) == 0.0


def test_pick_is_seeded_and_takes_cases_of_the_sweep():
    spec = SweepSpec(unc=(0.0, 0.1), magnitudes=(1.0, 2.0), seed=3)
    first, again = verify.pick(spec, 3), verify.pick(spec, 3)
    assert first == again and len(first) == 3 and set(first) <= set(make_cases(spec))
    assert len(verify.pick(spec, 100)) == len(make_cases(spec))


SHORT = SweepSpec(controllers=("rise",), unc=(0.2,), magnitudes=(10.0,), stop_time=1.0,
                  t_on=0.5)


@pytest.mark.slow  # FMUs
def test_check_finds_a_different_run_and_passes_the_same_one():
    from harness.studies.compiled_runner import CompiledRunner
    from harness.studies.sweep_runners import FmuRunnerFactory

    compiled, fmu = CompiledRunner(), FmuRunnerFactory.prepare()()
    case = make_cases(SHORT)[0]
    try:
        same = verify.check_case(case, compiled.run_table, fmu.run_table)
        other = verify.check_case(  # a disturbance 1e-6 larger on the compiled side
            case, lambda c: compiled.run_table(c.with_changes(magnitude=c.magnitude * (1 + 1e-6))),
            fmu.run_table)
        paper = verify.check_case(  # diverges on the compiled side only
            case, lambda c: compiled.run_table(c.with_changes(preset="paper")), fmu.run_table)
    finally:
        fmu.close()
    assert same.status == ("ok", "ok") and verify.passed([same]), verify.format_check(same)
    assert same.largest < 1e-12
    assert other.figures > verify.TOLERANCE and not verify.passed([other])
    assert paper.problems and "status diverged (compiled) != ok (fmu)" in paper.problems[0]


@pytest.mark.slow  # FMUs
def test_cli_verifies_a_tiny_sweep(tmp_path, capsys):
    code = main(["sweep", "--engine", "compiled", "--controllers", "mrise,rise", "--unc",
                 "0,0.3", "--magnitude", "10", "--stop-time", "1", "--t-on", "0.5",
                 "--no-progress", "--out", str(tmp_path / "s"), "--verify", "2"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert out.count("verify ") == 2
    summary = out.strip().splitlines()[-1]
    assert summary.startswith("verify: 2 case(s)") and summary.endswith(": ok")


def test_cli_refuses_verify_on_another_engine(tmp_path, capsys):
    assert main(["sweep", "--engine", "core", "--out", str(tmp_path / "s"),
                 "--verify", "1"]) == 2
    assert "--engine compiled" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()
