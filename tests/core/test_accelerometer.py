"""The specific-force IMU and its complementary filter (mrise_fmu.accelerometer)."""

from __future__ import annotations

import math

import pytest

from mrise_fmu import components, interface
from mrise_fmu.accelerometer import (
    GRADES,
    SpecificForceImu,
    SpecificForceParams,
    body_rates,
    euler_rates,
    specific_force,
)
from mrise_fmu.errors import ParameterError
from mrise_fmu.experiment import Experiment
from mrise_fmu.simulate import simulate

NAMES = [n for n, _, _ in interface.PLANT_STATE]


def test_an_accelerometer_at_rest_reads_plus_g_on_the_body_z_axis():
    level = [0.0] * 18
    assert specific_force(level, 9.81) == pytest.approx((0.0, 0.0, 9.81))
    tilted = [0.0] * 9 + [0.3, 0.0, 0.0] + [0.0] * 6  # rolled 0.3 rad, at rest
    f = specific_force(tilted, 9.81)
    assert f == pytest.approx((0.0, 9.81 * math.sin(0.3), 9.81 * math.cos(0.3)))


def test_euler_rates_invert_body_rates():
    w = body_rates(0.4, -0.7, (0.3, -1.2, 2.0))
    assert euler_rates(0.4, -0.7, w) == pytest.approx((0.3, -1.2, 2.0), rel=1e-14)


def test_the_grades_follow_their_datasheets():
    consumer, tactical = GRADES["consumer"], GRADES["tactical"]
    assert consumer.accel_density == pytest.approx(175e-6 * 9.80665)
    assert consumer.gyro_density == pytest.approx(0.014 * math.pi / 180)
    assert tactical.gyro_density == pytest.approx(0.09 / 60 * math.pi / 180)
    assert tactical.accel_density < consumer.accel_density
    assert tactical.gyro_bias_walk < consumer.gyro_bias_walk


def _feed(sensor: SpecificForceImu, table) -> list[tuple[tuple, tuple]]:
    h = float(table["time"][1] - table["time"][0])
    pairs = []
    for row in table[:-1]:
        truth = [float(row[n]) for n in NAMES]
        pairs.append((sensor.update(float(row["time"]), h, truth), tuple(truth)))
    return pairs


@pytest.fixture(scope="module")
def letter_rows():
    return simulate(Experiment(stop_time=3.0, output_every=1)).table


def test_a_noiseless_imu_estimates_what_the_laws_read(letter_rows):
    # At the sample instants (1 kHz, every 4th step): between them the hold adds its lag.
    pairs = _feed(SpecificForceImu(SpecificForceParams(noise_scale=0.0)), letter_rows)[4000::4]
    for k, tolerance in ((6, 0.2), (7, 0.2), (8, 0.2), (9, 5e-3), (10, 5e-3), (11, 5e-3)):
        worst = max(abs(m[k] - t[k]) for m, t in pairs)
        assert worst < tolerance, (NAMES[k], worst)
    assert all(m[0:6] == t[0:6] for m, t in pairs)  # the position and velocity fix


def test_noise_grows_the_error_and_the_tactical_grade_less(letter_rows):
    def rms_accel_error(**kw) -> float:
        pairs = _feed(SpecificForceImu(SpecificForceParams(**kw)), letter_rows)[4000:]
        return math.sqrt(sum((m[6] - t[6]) ** 2 for m, t in pairs) / len(pairs))

    ideal, tactical = rms_accel_error(noise_scale=0.0), rms_accel_error(grade="tactical")
    consumer = rms_accel_error(grade="consumer")
    assert ideal < tactical < consumer
    # The white noise alone: density * sqrt(1 kHz) per sample, 0.054 m/s^2 for the BMI088.
    assert consumer == pytest.approx(175e-6 * 9.80665 * math.sqrt(1000), rel=0.3)


def test_state_round_trip_continues_bit_identically(letter_rows):
    a = SpecificForceImu(SpecificForceParams(seed=3))
    _feed(a, letter_rows[:2001])
    b = SpecificForceImu(SpecificForceParams(seed=3))
    b.set_state(a.get_state())
    assert all(isinstance(v, float) for v in a.get_state())
    assert _feed(a, letter_rows[2000:3001]) == _feed(b, letter_rows[2000:3001])


def test_the_fmu_parameters_build_the_same_sensor_and_refuse_the_others():
    defaults = {p.name: p.start for p in interface.IMU_PARAMETERS}
    params = SpecificForceParams(grade="tactical", seed=7)
    built = components.build_imu({**defaults, **params.to_mapping()})
    assert isinstance(built, SpecificForceImu) and built.params == params
    # Each model ignores the other's parameters (an FMU's parameters are all set).
    ignored = components.build_imu({**defaults, **params.to_mapping(), "accel_noise": 0.1})
    assert ignored.params == params
    assert components.build_imu({**defaults, "grade": "tactical"}).params.accel_noise == 0.0
    with pytest.raises(ParameterError, match="grade"):
        SpecificForceParams(grade="navigation")
    with pytest.raises(ParameterError, match="model"):
        components.build_imu({**defaults, "model": "optical"})


def test_sampling_every_step_takes_the_noise_of_that_rate():
    every = SpecificForceImu(SpecificForceParams(sample_rate=0.0, seed=1))
    fixed = SpecificForceImu(SpecificForceParams(sample_rate=4000.0, seed=1))
    level = [0.0] * 18
    for k in range(3):
        assert every.update(k * 2.5e-4, 2.5e-4, level) == fixed.update(k * 2.5e-4, 2.5e-4,
                                                                      level)


def test_the_letter_case_flies_with_either_grade():
    for grade in GRADES:
        result = simulate(Experiment(stop_time=1.0, output_every=40,
                                   sensor=SpecificForceParams(grade)))
        assert result.status == "ok"
