"""The IMU model: ideal pass-through, noise statistics, seeding, bias walk, sampling, filters."""

import math

import numpy as np
import pytest

from mrise_fmu import interface
from mrise_fmu.errors import ParameterError
from mrise_fmu.experiment import Experiment
from mrise_fmu.sensors import ImuParams, ImuSensor
from mrise_fmu.simulate import simulate

STATE = [n for n, _, _ in interface.PLANT_STATE]
H = 1e-3
IDEAL = ImuParams(ang_accel="true")

# The letter's case (MRISE, tuned gains, 50 s at 1 ms) as computed before the IMU and
# the rotor model existed, with the issue-9 sampled-data law and the true accelerations
# at t0 (issue 12) and the generators evaluated at t_n + h, as their FMUs (issue 13):
# final x .. psi_dot, U1, hex.
LETTER_FINAL = {
    "x": "-0x1.ee9c332f01c0ap-1",
    "y": "0x1.f85530247bee1p+1",
    "z": "0x1.90055eb5c0eefp+5",
    "vx": "0x1.f8fda7125ac12p+1",
    "vy": "0x1.eb9b0aec26c74p-1",
    "vz": "0x1.18724575d776ap+0",
    "phi": "0x1.1b386763533d3p-1",
    "theta": "0x1.6ceadeda7c9d7p-2",
    "psi": "-0x1.0a0dcd7728e82p-2",
    "phi_dot": "0x1.a790a6d383928p-1",
    "theta_dot": "-0x1.05f63e8fbd070p+0",
    "psi_dot": "0x1.eebde30e18f53p-1",
    "U1": "0x1.05b185a5b1351p+5",
}


def truth_rows(n: int = 400) -> np.ndarray:
    """True plant outputs of the letter's loop, one row per step, PLANT_STATE order."""
    table = simulate(Experiment(stop_time=n * H, t_on=0.0)).table
    return np.stack([table[c] for c in STATE], axis=1)


def measure(params: ImuParams, rows, h: float = H) -> np.ndarray:
    imu = ImuSensor(params)
    return np.array([imu.update(k * h, h, row) for k, row in enumerate(rows)])


def constant_truth(n: int) -> np.ndarray:
    return np.tile(np.linspace(-1.0, 1.0, 18), (n, 1))


def test_ideal_settings_pass_the_truth_through_exactly():
    rows = truth_rows()
    assert np.array_equal(measure(IDEAL, rows), rows)
    assert np.ptp(rows, axis=0).min() > 0  # every channel moves


def test_letter_case_is_unchanged_with_the_ideal_sensor_and_no_rotor_model():
    plain = simulate(Experiment(step=H))
    with_imu = simulate(Experiment(step=H, sensor=IDEAL))
    for name in plain.table.dtype.names:
        assert np.array_equal(plain.table[name], with_imu.table[name]), name
    last = plain.table[-1]
    assert {n: float(last[n]).hex() for n in LETTER_FINAL} == LETTER_FINAL
    for name, _, _ in interface.ACTUATION:
        assert not plain.table[name].any()


def test_white_noise_has_the_set_std_and_is_white_and_independent():
    n = 20000
    truth = constant_truth(n)
    noisy = measure(ImuParams(accel_noise=0.5, gyro_noise=0.02, ang_accel="true"), truth)
    e = noisy - truth
    limit = 5.0 / math.sqrt(n)  # five standard errors of a correlation
    for cols, std in ((slice(6, 9), 0.5), (slice(12, 15), 0.02)):
        block = e[:, cols]
        # The sample std of n normals has a standard error std / sqrt(2 n).
        assert np.abs(block.std(axis=0) - std).max() < 5 * std / math.sqrt(2 * n)
        assert np.abs(block.mean(axis=0)).max() < 5 * std / math.sqrt(n)
        for column in block.T:
            assert abs(np.corrcoef(column[1:], column[:-1])[0, 1]) < limit
    corr = np.corrcoef(e[:, [6, 7, 8, 12, 13, 14]].T)
    assert np.abs(corr - np.eye(6)).max() < limit
    untouched = [i for i in range(18) if i not in (6, 7, 8, 12, 13, 14)]
    assert not e[:, untouched].any()  # positions, velocities, angles: no noise by default


def test_same_seed_same_noise_other_seed_other_noise():
    truth = constant_truth(200)
    p = {"accel_noise": 0.1, "gyro_noise": 0.01, "pos_noise": 0.01}
    a = measure(ImuParams(seed=3, **p), truth)
    assert np.array_equal(a, measure(ImuParams(seed=3, **p), truth))
    assert not np.array_equal(a, measure(ImuParams(seed=4, **p), truth))


def test_state_save_and_restore_continue_bit_identically_including_the_generator():
    rows = truth_rows(300)
    params = ImuParams(accel_noise=0.2, gyro_noise=0.01, gyro_bias_walk=0.05,
                       accel_tau=0.01, ang_accel_tau=0.005, sample_rate=300.0, seed=11)
    imu = ImuSensor(params)
    for k in range(150):
        imu.update(k * H, H, rows[k])
    saved = imu.get_state()
    assert all(isinstance(v, float) for v in saved)
    rest = [imu.update(k * H, H, rows[k]) for k in range(150, 300)]
    other = ImuSensor(params)
    other.set_state(saved)
    assert [other.update(k * H, H, rows[k]) for k in range(150, 300)] == rest
    imu.reset()
    assert [imu.update(k * H, H, rows[k]) for k in range(150)] == \
        [tuple(r) for r in measure(params, rows[:150])]


def test_bias_random_walk_increments_have_std_walk_sqrt_dt():
    n, walk = 20000, 0.3
    truth = constant_truth(n)
    out = measure(ImuParams(accel_bias_walk=walk, accel_bias=(1.0, 0.0, 0.0),
                            ang_accel="true"), truth)
    bias = out[:, 6:9] - truth[:, 6:9]
    assert bias[0, 0] == 1.0  # the start value, no increment over dt = 0
    steps = np.diff(bias, axis=0)
    expected = walk * math.sqrt(H)
    assert np.abs(steps.std(axis=0) - expected).max() < 5 * expected / math.sqrt(2 * n)


def test_sample_rate_holds_samples_between_instants():
    rows = truth_rows(100)
    out = measure(ImuParams(sample_rate=250.0, ang_accel="true"), rows)
    for k in range(100):
        assert np.array_equal(out[k], rows[4 * (k // 4)])  # a sample every 4 ms, held


def test_angular_acceleration_is_the_gyro_difference():
    t = np.arange(500) * H
    rows = np.zeros((500, 18))
    rows[:, 12] = np.sin(2.0 * t)
    out = measure(ImuParams(), rows)
    assert out[0, 15] == 0.0
    expected = (rows[1:, 12] - rows[:-1, 12]) / H
    np.testing.assert_allclose(out[1:, 15], expected, rtol=0, atol=1e-12)
    # A backward difference is the derivative half a step earlier, to O(h^2).
    assert np.abs(out[1:, 15] - 2.0 * np.cos(2.0 * (t[1:] - H / 2))).max() < 1e-5


def test_first_order_filters_are_exact_for_a_step():
    tau, n = 0.01, 60
    rows = np.zeros((n, 18))
    rows[1:, 6] = 1.0  # accelerometer step after the first sample
    rows[:, 12] = np.arange(n) * H * 3.0  # a gyro ramp: difference 3 from the second sample
    out = measure(ImuParams(accel_tau=tau, ang_accel_tau=tau), rows)
    k = np.arange(1, n)
    np.testing.assert_allclose(out[1:, 6], 1.0 - np.exp(-k * H / tau), rtol=0, atol=1e-13)
    np.testing.assert_allclose(out[1:, 15], 3.0 * (1.0 - np.exp(-k * H / tau)), rtol=0,
                               atol=1e-10)


@pytest.mark.parametrize("name, value", [("accel_noise", -1.0), ("sample_rate", math.nan),
                                         ("ang_accel", "integral"), ("seed", 1.5),
                                         ("gyro_bias", (0.0, 0.0))])
def test_invalid_parameters_name_themselves(name, value):
    with pytest.raises(ParameterError, match=f"'{name}'"):
        ImuParams(**{name: value})
