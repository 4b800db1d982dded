"""``mrise run``'s set-up options (--start, --attitude-derivative, --omega-f) and the
specific-force IMU's (--sensor imu-specific-force, --imu-grade, --k-tilt)."""

from __future__ import annotations

import argparse
from contextlib import nullcontext

import pytest

from harness.cli import hardware_options, main
from harness.cli.run import _system
from harness.cli.run_engine import run_experiment_of
from mrise_fmu.accelerometer import SpecificForceParams


@pytest.mark.parametrize("argv, culprit", [
    (["--start", "ramp"], "--start"),  # the FMU engine runs the letter's start
    (["--attitude-derivative", "analytic"], "--attitude-derivative"),
    (["--omega-f", "80"], "--omega-f"),
    (["--engine", "core", "--controller", "se3", "--attitude-derivative", "analytic"], "se3"),
    (["--engine", "core", "--sensor", "imu-specific-force", "--accel-noise", "0.1"],
     "--accel-noise"),
    (["--engine", "core", "--imu-grade", "tactical"], "--imu-grade"),
    (["--engine", "core", "--start", "sideways"], "sideways"),
])
def test_refused_with_one_line_and_exit_2(argv, culprit, capsys, tmp_path):
    out = tmp_path / "run"
    with pytest.raises(SystemExit) if culprit == "sideways" else nullcontext() as raised:
        code = main(["run", *argv, "--stop-time", "0.01", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    if raised is None:
        assert code == 2
    assert culprit in err[-1] and not out.exists()


def _args(**given) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    from harness.cli.run import register

    sub = p.add_subparsers()
    register(sub)
    argv = ["run", "--engine", "core"]
    for k, v in given.items():
        argv += [f"--{k.replace('_', '-')}", str(v)]
    return p.parse_args(argv)


def test_the_options_reach_the_in_process_scenario():
    args = _args(start="on-reference", attitude_derivative="analytic", omega_f=80)
    sc = run_experiment_of(args, _system(args)[0])
    assert (sc.start, sc.attitude_derivative, sc.gains.omega_f) == ("on-reference",
                                                                      "analytic", 80.0)


def test_the_specific_force_sensor_from_its_options():
    args = _args(sensor="imu-specific-force", imu_grade="tactical", k_tilt=2, imu_seed=4)
    assert hardware_options.sensor_from_args(args, None) == SpecificForceParams(
        "tactical", k_tilt=2.0, seed=4)
