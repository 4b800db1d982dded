"""`mrise run` with --sensor, the IMU's settings, the rotor model and --compare LIST."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harness.cli import build_parser, main
from harness.cli.run import _system
from harness.cosim.experiment import LETTER_SYSTEM, ExperimentRunner
from harness.cosim.sensor_and_rotors import SENSOR, sensor_of, with_rotors, with_sensor
from harness.cosim.system import load_system
from harness.results.result_files import read_result
from mrise_fmu.actuation import RotorParams
from mrise_fmu.experiment import Experiment
from mrise_fmu.metrics import compute_metrics
from mrise_fmu.sensors import ImuParams
from mrise_fmu.simulate import simulate

IMU_SYSTEM = LETTER_SYSTEM.with_name("letter_imu.toml")
SHORT = ["--stop-time", "0.5", "--t-on", "0.25", "--no-progress"]


def _args(*argv: str):
    return build_parser().parse_args(["run", *argv])


@pytest.mark.slow
def test_sensor_ideal_gives_the_same_table_as_no_option(tmp_path):
    assert main(["run", "--out", str(tmp_path / "plain"), *SHORT]) == 0
    assert main(["run", "--sensor", "ideal", "--mixer", "none",
                 "--out", str(tmp_path / "ideal"), *SHORT]) == 0
    plain = read_result(tmp_path / "plain" / "result.csv")
    ideal = read_result(tmp_path / "ideal" / "result.csv")
    assert plain.dtype.names == ideal.dtype.names
    for name in plain.dtype.names:
        assert np.array_equal(plain[name], ideal[name]), name
    a = json.loads((tmp_path / "plain" / "metrics.json").read_text())
    b = json.loads((tmp_path / "ideal" / "metrics.json").read_text())
    assert a["rms_after_disturbance"] == b["rms_after_disturbance"]


@pytest.mark.slow
def test_the_imu_system_file_measures_errors_on_the_true_states():
    """The shipped system file with a sensor, as FMUs, against the core loop with the same
    IMU: the metrics (true states) agree bit for bit; h = 2^-10 makes t_n + h exact."""
    h, stop, t_on = 2.0 ** -10, 0.5, 0.25
    system = load_system(IMU_SYSTEM).with_experiment(stop=stop, step=h, output_interval=h)
    system = system.with_parameters({"disturbance": {"t_on": t_on}})
    imu = sensor_of(system)
    assert imu is not None and imu.accel_noise > 0 and imu.sample_rate == 1000.0
    with ExperimentRunner(system) as runner:
        ours = runner.run()
    assert ours.status == "ok"
    names = ours.table.dtype.names
    assert "x" in names and "sensor.x" in names and "plant.x" not in names
    assert not np.array_equal(ours.table["ax"], ours.table["sensor.ax"])
    core = simulate(Experiment(stop_time=stop, step=h, t_on=t_on, sensor=imu))
    assert np.array_equal(ours.table["x"], core.table["x"])
    assert ours.metrics["rms_after_disturbance"] == \
        compute_metrics(core.table, t_on)["rms_after_disturbance"]


def test_sensor_options_add_replace_and_remove_the_sensor():
    system, _ = _system(_args("--sensor", "imu", "--accel-noise", "0.5", "--imu-rate", "500"))
    assert sensor_of(system) == ImuParams(accel_noise=0.5, sample_rate=500.0)
    assert {(c.src_fmu, c.dst_fmu) for c in system.connections} == {
        ("plant", SENSOR), (SENSOR, "controller")}
    # A file's sensor keeps its other settings; IMU settings alone imply --sensor imu.
    system, _ = _system(_args("--system", str(IMU_SYSTEM), "--gyro-noise", "0"))
    assert sensor_of(system) == ImuParams(accel_noise=0.062, gyro_noise=0.0, sample_rate=1000.0,
                                          ang_accel_tau=0.01)
    system, _ = _system(_args("--system", str(IMU_SYSTEM), "--sensor", "ideal"))
    assert sensor_of(system) is None and not system.connections
    assert sensor_of(_system(_args())[0]) is None


def test_rotor_options_set_the_plant_and_none_restores_ideal_actuation():
    system, _ = _system(_args("--mixer", "+", "--T-max", "14.7"))
    assert {k: system.fmu("plant").parameters[k] for k in ("mixer", "T_max", "tau_motor")} == {
        "mixer": "+", "T_max": 14.7, "tau_motor": RotorParams.tau_motor}
    base = with_rotors(with_sensor(load_system(LETTER_SYSTEM), None), RotorParams())
    assert base.fmu("plant").parameters["mixer"] == "x"
    assert with_rotors(base, None).fmu("plant").parameters["mixer"] == "none"


@pytest.mark.parametrize("argv, message", [
    (["--sensor", "ideal", "--accel-noise", "0.1"], "--sensor ideal has no IMU settings"),
    (["--T-max", "5"], "--T-max needs a rotor model"),
    (["--mixer", "x", "--T-max", "0"], "--T-max: must be a finite number > 0"),
])
def test_contradictory_or_bad_hardware_options_are_errors(tmp_path, capsys, argv, message):
    assert main(["run", *argv, "--out", str(tmp_path), *SHORT]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "result.csv").exists()


def test_compare_takes_a_list_and_names_an_unknown_controller(capsys):
    assert _args("--compare").compare == ("mrise", "rise")
    assert _args("--compare", "mrise,rise,se3").compare == ("mrise", "rise", "se3")
    with pytest.raises(SystemExit):
        _args("--compare", "mrise,no-such-law")
    assert "no-such-law: choose from" in capsys.readouterr().err


@pytest.mark.slow
def test_se3_with_rotor_limits_reports_saturation(tmp_path, capsys):
    out = tmp_path / "se3"
    assert main(["run", "--controller", "se3", "--mixer", "x", "--stop-time", "0.25",
                 "--t-on", "0.1", "--no-progress", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["saturation"]["saturated_s"] > 0
    assert "rotors saturated" in capsys.readouterr().out
    assert read_result(out / "result.csv")["saturated"].any()


@pytest.mark.slow
def test_the_specific_force_imu_runs_the_same_on_the_fmus_and_the_core(tmp_path):
    """--sensor imu-specific-force: the IMU FMU's model = specific-force gives the core
    loop's run bit for bit (metrics of the true states)."""
    argv = ["--sensor", "imu-specific-force", "--imu-grade", "tactical", "--imu-seed", "2",
            *SHORT]
    assert main(["run", "--out", str(tmp_path / "fmu"), *argv]) == 0
    assert main(["run", "--engine", "core", "--out", str(tmp_path / "core"), *argv]) == 0
    fmu, core = (json.loads((tmp_path / e / "metrics.json").read_text())
                 for e in ("fmu", "core"))
    assert fmu["rms"] == core["rms"] and fmu["rms_after_disturbance"] == \
        core["rms_after_disturbance"]
    ideal = simulate(Experiment(stop_time=0.5, t_on=0.25, output_every=40))
    assert compute_metrics(ideal.table, 0.25)["rms"] != core["rms"]  # the sensor acted
    assert sensor_of(_system(_args(*argv))[0]).grade == "tactical"
