"""The SE(3) geometric controller: kinematics, matched gains, hover, tracking the letter's case."""

import math

import numpy as np
import pytest

from mrise_fmu.analysis import characteristic_polynomial
from mrise_fmu.controllers import SE3_FROM_CASCADE, Gains, SE3Gains, make_controller, se3
from mrise_fmu.dynamics import derivatives
from mrise_fmu.errors import ParameterError
from mrise_fmu.experiment import Experiment
from mrise_fmu.metrics import compute_metrics
from mrise_fmu.params import QuadrotorParams
from mrise_fmu.references import make_reference
from mrise_fmu.simulate import simulate

P = QuadrotorParams()
ANGLES = [(0.3, -0.4, 1.2), (-0.7, 0.5, -2.0), (0.0, 0.0, 0.0)]


# The kinematics return plain tuples (the FMUs import no numpy); as arrays for the checks.
def rotation_zyx(*angles):
    return np.array(se3.rotation_zyx(*angles))


def body_rates(phi, theta, rates):
    return np.array(se3.body_rates(phi, theta, rates))


def rates_coupling(phi, theta, rates):
    return np.array(se3.rates_coupling(phi, theta, rates))


def euler_accelerations(phi, theta, b):
    return np.array(se3.euler_accelerations(phi, theta, b))


def hat(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def euler_path(t):
    """A smooth Euler-angle trajectory and its first two derivatives."""
    a = np.array([0.3 * math.sin(t), -0.2 * math.cos(2 * t), 1.5 * t])
    da = np.array([0.3 * math.cos(t), 0.4 * math.sin(2 * t), 1.5])
    dda = np.array([-0.3 * math.sin(t), 0.8 * math.cos(2 * t), 0.0])
    return a, da, dda


@pytest.mark.parametrize("angles", ANGLES)
def test_rotation_is_the_plants_zyx_convention(angles):
    R = rotation_zyx(*angles)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
    assert np.linalg.det(R) == pytest.approx(1.0)
    # Its third column is G1 of eq. (1): the plant's thrust direction.
    s = [0, 0, 0, 0, 0, 0, *angles, 0, 0, 0]
    acc = derivatives(s, 1.0, 0, 0, 0, (0.0,) * 6, QuadrotorParams(K1=(0, 0, 0)))[3:6]
    G1 = np.array(acc) * P.m + [0, 0, P.m * P.g]
    np.testing.assert_allclose(R[:, 2], G1, atol=1e-15)


def test_body_rates_and_their_derivative_match_the_rotation():
    t, dt = 0.7, 1e-6
    a, da, dda = euler_path(t)
    R = rotation_zyx(*a)
    dR = (rotation_zyx(*euler_path(t + dt)[0]) - rotation_zyx(*euler_path(t - dt)[0])) / (2 * dt)
    np.testing.assert_allclose(hat(body_rates(a[0], a[1], da)), R.T @ dR, atol=1e-8)
    W_dot = (body_rates(*euler_path(t + dt)[0][:2], euler_path(t + dt)[1])
             - body_rates(*euler_path(t - dt)[0][:2], euler_path(t - dt)[1])) / (2 * dt)
    np.testing.assert_allclose(body_rates(a[0], a[1], dda) + rates_coupling(a[0], a[1], da),
                               W_dot, atol=1e-8)
    np.testing.assert_allclose(euler_accelerations(a[0], a[1], body_rates(a[0], a[1], dda)),
                               dda, atol=1e-14)


def test_attitude_gains_give_the_cascades_linearised_inner_poles():
    tuned = Gains.preset("tuned")
    g = SE3Gains.from_cascade(tuned)
    cascade = characteristic_polynomial("mrise", tuned.k_s2, tuned.beta2, tuned.alpha3,
                                        tuned.alpha4, tuned.eps)
    np.testing.assert_allclose(cascade, (1.0, g.k_Omega, g.k_R, g.k_I_R), rtol=1e-15)
    # Position: the cascade's target dynamics r1 = 0, poles -alpha1, -alpha2.
    np.testing.assert_allclose(sorted(np.roots([1.0, g.k_vel, g.k_pos]).real),
                               [-tuned.alpha1, -tuned.alpha2])
    assert make_controller("se3").gains == SE3_FROM_CASCADE


def test_hover_at_the_reference_commands_exactly_hover():
    ctrl = make_controller("se3")
    y = (1.0, 2.0, 3.0) + (0.0,) * 15
    ref = make_reference("hover").evaluate(0.0)
    ref = (1.0, 2.0, 3.0) + tuple(ref[3:])
    for k in range(10):
        out = ctrl.update(k * 1e-3, 1e-3, y, ref)
    assert out[:4] == pytest.approx((P.m * P.g, 0.0, 0.0, 0.0), abs=1e-12)
    assert len(out) == len(ctrl.initial_output()) == 11


def test_state_save_and_restore_continue_bit_identically():
    table = simulate(Experiment(stop_time=0.2, t_on=0.0)).table
    names = ["x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "phi", "theta", "psi",
             "phi_dot", "theta_dot", "psi_dot", "phi_ddot", "theta_ddot", "psi_ddot"]
    refs = ["xd", "yd", "zd", "psid", "xd_dot", "yd_dot", "zd_dot", "psid_dot",
            "xd_ddot", "yd_ddot", "zd_ddot", "psid_ddot"]
    rows = [([float(r[n]) for n in names], [float(r[n]) for n in refs]) for r in table]
    ctrl = make_controller("se3")
    for k, (y, ref) in enumerate(rows[:100]):
        ctrl.update(k * 1e-3, 1e-3, y, ref)
    saved = ctrl.get_state()
    rest = [ctrl.update(k * 1e-3, 1e-3, y, ref) for k, (y, ref) in enumerate(rows[100:], 100)]
    other = make_controller("se3")
    other.set_state(saved)
    assert [other.update(k * 1e-3, 1e-3, y, ref)
            for k, (y, ref) in enumerate(rows[100:], 100)] == rest


def test_exact_model_tracks_the_helix_up_to_the_command_filter_lag():
    r = simulate(Experiment(controller="se3", unc=0.0, disturbance="none", stop_time=20.0))
    m = compute_metrics(r.table, 10.0)["rms_after_disturbance"]
    # Nominal plant, exact feedforward: what is left is the 40 rad/s filter's lag
    # and the neglected damping, a small fraction of the 4 m helix.
    assert r.status == "ok" and m["X1"] < 0.02 and m["X3"] < 0.01


def linear_prediction(g: SE3Gains, unc: float = 0.2, i: float = 10.0) -> float:
    """RMS position error after t_on from the linearised position loop.

    Per axis m_t e_ddot + m k_vel e_dot + m k_pos e = forcing, with the nominal
    m in the law and m_t = m (1 + unc) in the plant: the disturbance (Section
    V) and the feedforward deficit (m_t - m) X1d_ddot, and (m_t - m) g along z.
    """
    m, mt = P.m, P.m * (1 + unc)

    def gain(w):
        return abs(1.0 / (-mt * w * w + m * g.k_pos + 1j * m * g.k_vel * w))

    # x, y: i sin t + 0.4 * 4 sin t (helix: X1d_ddot = -4 sin t, -4 cos t) in phase.
    horizontal = (i + (mt - m) * 4.0) * gain(1.0)
    z_sine = 0.5 * i * gain(2.0)  # d_z = i sin t cos t
    z_offset = (mt - m) * P.g / (m * g.k_pos)
    return math.sqrt(2 * horizontal ** 2 / 2 + z_offset ** 2 + z_sine ** 2 / 2)


@pytest.mark.slow
def test_tracks_the_letters_case_as_the_linear_analysis_predicts():
    from mrise_fmu.compiled import simulate_compiled

    se3 = simulate(Experiment(controller="se3"))
    # The letter's MRISE run on the compiled engine: the core's numbers bit for bit
    # (tests/cosim/test_compiled.py), without 50 s of the core's steps in CPython.
    mrise = simulate_compiled(Experiment(controller="mrise"))
    assert se3.status == "ok"
    m = compute_metrics(se3.table, 25.0)["rms_after_disturbance"]
    ref = compute_metrics(mrise.table, 25.0)["rms_after_disturbance"]
    predicted = linear_prediction(SE3_FROM_CASCADE)
    # No integral in the position loop (Lee et al.): the error is the linear
    # response to the force and the mass error (damping and tilt lag neglected).
    assert m["X1"] == pytest.approx(predicted, rel=0.05)
    assert m["X1"] > 2 * ref["X1"]  # the cascade's integrators reject what a PD cannot
    # The attitude loop has the cascade's linearised poles: a similar attitude error.
    assert 0.5 * ref["X3"] < m["X3"] < 2 * ref["X3"]
    # Thrust envelope: the same order as the cascade's peak (78.5 N, first second).
    assert se3.table["U1"].max() < 1.25 * mrise.table["U1"].max()


@pytest.mark.parametrize("name", ["k_pos", "k_Omega", "omega_f"])
def test_non_positive_gains_are_refused(name):
    with pytest.raises(ParameterError, match=f"'{name}'"):
        SE3Gains(**{name: 0.0})


def test_the_matched_pid_has_the_cascade_s_outer_polynomial():
    from mrise_fmu.controllers import CONTROLLERS

    tuned = Gains.preset("tuned")
    pid = SE3Gains.matched_pid(tuned)
    mrise = characteristic_polynomial("mrise", tuned.k_s1, tuned.beta1, tuned.alpha1,
                                      tuned.alpha2, tuned.eps)
    assert (1.0, pid.k_vel, pid.k_pos, pid.k_I_pos) == pytest.approx(mrise, rel=1e-15)
    assert (pid.k_R, pid.k_Omega, pid.k_I_R) == (SE3_FROM_CASCADE.k_R, SE3_FROM_CASCADE.k_Omega,
                                                SE3_FROM_CASCADE.k_I_R)
    assert pid.e_sat == 1.0 and CONTROLLERS["se3"].presets["tuned-pid"] == pid


def test_the_error_saturation_bounds_the_position_terms():
    from dataclasses import replace

    from mrise_fmu.experiment import Experiment
    from mrise_fmu.simulate import simulate

    wide = replace(SE3Gains.matched_pid(Gains.preset("tuned")), e_sat=0.0)
    tight = SE3Gains.matched_pid(Gains.preset("tuned"), e_sat=0.5)
    first = [simulate(Experiment(controller="se3", gains=g, stop_time=0.01, output_every=40))
             .table[1] for g in (wide, tight)]
    # The 4 m start: the saturated P term is smaller in the first command.
    assert abs(first[1]["u1_y"]) < abs(first[0]["u1_y"])
