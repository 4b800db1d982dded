"""The "Beyond the letter" study: its settings, its IMU numbers and its tables."""

from __future__ import annotations

import math

from harness.studies import beyond
from harness.studies.executors import SerialExecutor
from harness.studies.sweep import make_cases, run_sweep
from mrise_fmu.actuation import RotorParams
from tests.helpers.sweep_fakes import FakeFactory


def test_consumer_imu_is_the_stated_densities_at_1_khz():
    imu = beyond.CONSUMER_IMU
    # 200 ug/sqrt(Hz) and 0.007 deg/s/sqrt(Hz) at 1 kHz: std = density * sqrt(f_s).
    assert math.isclose(imu.accel_noise, 200e-6 * 9.80665 * math.sqrt(1000.0), rel_tol=1e-3)
    assert math.isclose(imu.gyro_noise, math.radians(0.007) * math.sqrt(1000.0), rel_tol=1e-3)
    assert imu.sample_rate == 1000.0 and imu.ang_accel == "difference"


def test_each_setting_is_a_sweep_of_the_three_controllers_holding_the_letters_case():
    by_name = {s.name: s for s in beyond.SETTINGS}
    assert beyond.spec(by_name["ideal"]).sensor is None
    assert beyond.spec(by_name["imu"]).sensor == beyond.CONSUMER_IMU
    rotors = beyond.spec(by_name["rotors"]).rotors
    assert rotors == RotorParams() and math.isclose(rotors.T_max, 2 * 2.0 * 9.81 / 4)
    assert beyond.spec(by_name["rotors-hover"]).trajectory == "hover"
    cases = make_cases(beyond.spec(by_name["imu"]))
    assert len(cases) == 4 * 3 * 3
    letter = [c for c in cases if c.unc == 0.2 and c.magnitude == 10.0]
    assert [c.controller for c in letter] == ["mrise", "rise", "se3"]
    assert all(c.step == 2.5e-4 and c.stop_time == 50.0 for c in cases)


def test_tables_show_the_letters_case_and_the_failures(tmp_path):
    dirs = {}
    for setting, factory in (("ideal", FakeFactory()), ("rotors", FakeFactory(diverge_unc=0.2))):
        spec = beyond.spec(next(s for s in beyond.SETTINGS if s.name == setting))
        dirs[setting] = tmp_path / setting
        run_sweep(spec, dirs[setting], SerialExecutor(factory), progress=False)
    text = beyond.tables(dirs, demand=False)
    assert "| ideal | SE(3) | ok |" in text
    assert "| rotors | MRISE | diverged at 16.7 s | - |" in text
    assert "| rotors | RISE | 3 / 12 | (0.2, 1), (0.2, 5), (0.2, 10) |" in text
    assert "| ideal | MRISE | 0 / 12 | none |" in text
    assert "| rotors | 9 / 12 |" in text  # the grid means use the cells all finished


def test_the_hover_reference_at_i_1_fits_the_rotors_and_the_helix_needs_negative_thrust():
    hover = beyond.thrust_demand("hover", 1.0, "mrise")
    assert all(0.0 < lo < hi < RotorParams().T_max for lo, hi in hover.values())
    helix = beyond.thrust_demand("helix", 10.0, "mrise")
    assert helix["first 2 s"][0] < 0.0 and helix["after t_on"][0] < 0.0
