"""The plant, eq. (1)-(2): equilibria, free fall, torque and force responses, uncertainty."""

import math

import pytest

from mrise_fmu.dynamics import QuadrotorDynamics, derivatives
from mrise_fmu.errors import DomainError, ParameterError
from mrise_fmu.params import QuadrotorParams

P = QuadrotorParams()
ZERO6 = (0.0,) * 6


def test_hover_equilibrium_stays_put():
    plant = QuadrotorDynamics(P, initial=(1.0, -2.0, 3.0, 0.7))
    hover = (P.m * P.g, 0.0, 0.0, 0.0)
    for _ in range(5000):
        plant.step(1e-3, hover, ZERO6)
    y = plant.outputs()
    assert y[0:3] == pytest.approx((1.0, -2.0, 3.0), abs=1e-12)
    assert max(abs(v) for v in y[3:9]) < 1e-12
    assert y[9:12] == pytest.approx((0.0, 0.0, 0.7), abs=1e-15)


def test_free_fall_matches_closed_form_with_linear_drag():
    plant = QuadrotorDynamics(P)
    t = 2.0
    for _ in range(2000):
        plant.step(1e-3, (0.0, 0.0, 0.0, 0.0), ZERO6)
    k = P.K1[2] / P.m
    vz = -P.g / k * (1.0 - math.exp(-k * t))
    z = -P.g / k * t + P.g / k ** 2 * (1.0 - math.exp(-k * t))
    assert plant.state[5] == pytest.approx(vz, rel=1e-10)
    assert plant.state[2] == pytest.approx(z, rel=1e-10)
    assert plant.outputs()[8] == pytest.approx(-P.g - P.K1[2] / P.m * vz, rel=1e-12)


@pytest.mark.parametrize("axis, gain", [(0, P.l / P.J[0]), (1, P.l / P.J[1]), (2, P.c / P.J[2])])
def test_pure_torque_gives_l_U2_over_J(axis, gain):
    plant = QuadrotorDynamics(P)
    U = [P.m * P.g, 0.0, 0.0, 0.0]
    U[1 + axis] = 0.3
    plant.step(1e-6, U, ZERO6)
    ang_acc = plant.outputs()[15:18]
    assert ang_acc[axis] == pytest.approx(gain * 0.3, rel=1e-4)
    assert [a for i, a in enumerate(ang_acc) if i != axis] == pytest.approx([0.0, 0.0], abs=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_pure_force_disturbance_gives_d_over_m(axis):
    d = [0.0] * 6
    d[axis] = 1.5
    rates = derivatives([0.0] * 12, P.m * P.g, 0.0, 0.0, 0.0, d, P)
    assert rates[3 + axis] == pytest.approx(1.5 / P.m, rel=1e-12)


def letter_right_hand_side(s, U1, U2, d, p):
    """Eq. (1)-(2) in the letter's symbols, written out independently of the plant's kernel."""
    x, y, z, vx, vy, vz, phi, theta, psi, p_, q_, r_ = s
    cphi, sphi, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    G1 = (cpsi * sth * cphi + spsi * sphi, spsi * sth * cphi - cpsi * sphi, cth * cphi)
    g_vec = (0.0, 0.0, p.m * p.g)
    lin = [(-p.K1[i] * (vx, vy, vz)[i] - g_vec[i] + G1[i] * U1 + d[i]) / p.m for i in range(3)]
    G2 = (p.l, p.l, p.c)
    ang = [(-p.K2[i] * (p_, q_, r_)[i] + G2[i] * U2[i] + d[3 + i]) / p.J[i] for i in range(3)]
    return [vx, vy, vz, *lin, p_, q_, r_, *ang]


def test_plant_right_hand_side_is_the_letters():
    state = [0.1, -0.2, 0.3, 1.0, -2.0, 0.5, 0.2, -0.3, 0.4, 0.5, -0.6, 0.7]
    U, d = (21.0, 0.3, -0.2, 0.1), (1.0, -2.0, 0.5, 0.1, 0.2, -0.3)
    true = P.with_uncertainty(0.2)
    expected = letter_right_hand_side(state, U[0], U[1:], d, true)
    assert QuadrotorDynamics(true)._rhs(state, U, d) == pytest.approx(expected, rel=1e-13,
                                                                     abs=1e-13)
    assert list(derivatives(state, *U, d, true)) == pytest.approx(expected, rel=1e-13, abs=1e-13)


def test_uncertainty_scales_exactly_the_documented_parameters():
    true = P.with_uncertainty(0.3)
    assert true.m == pytest.approx(2.6)
    assert true.l == pytest.approx(0.52)
    assert true.c == pytest.approx(0.065)
    assert pytest.approx((0.208, 0.208, 0.416)) == true.J
    assert pytest.approx((0.013,) * 3) == true.K1
    assert pytest.approx((0.0156,) * 3) == true.K2
    assert true.g == P.g


def test_monte_carlo_scaling_touches_only_named_parameters():
    true = P.scaled({"m": 1.1, "J2": 0.9})
    assert true.m == pytest.approx(2.2)
    assert pytest.approx((0.16, 0.144, 0.32)) == true.J
    assert (true.l, true.c, true.K1, true.K2) == (P.l, P.c, P.K1, P.K2)


def test_rk4_converges_at_fourth_order():
    def final(h):
        plant = QuadrotorDynamics(P)
        U = (P.m * P.g * 1.05, 0.2, -0.1, 0.05)
        for _ in range(round(0.5 / h)):
            plant.step(h, U, (0.5, 0.2, 0.0, 0.0, 0.0, 0.0))
        return plant.state[0]

    e1 = abs(final(0.02) - final(0.0025))
    e2 = abs(final(0.01) - final(0.0025))
    assert e1 / e2 > 12.0  # 2^4 = 16 for a fourth-order method


def test_substeps_equal_smaller_steps():
    a, b = QuadrotorDynamics(P, substeps=4), QuadrotorDynamics(P)
    U = (P.m * P.g * 1.1, 0.2, -0.1, 0.05)
    a.step(0.004, U, ZERO6)
    for _ in range(4):
        b.step(0.001, U, ZERO6)
    assert a.state == pytest.approx(b.state, rel=1e-14, abs=1e-15)


def test_flip_is_a_domain_error_with_its_time():
    plant = QuadrotorDynamics(P)
    with pytest.raises(DomainError, match="pi/2") as info:
        for _ in range(10000):
            plant.step(1e-3, (P.m * P.g, 5.0, 0.0, 0.0), ZERO6)
    assert 0.0 < info.value.time < 10.0


def test_non_finite_state_is_a_domain_error():
    plant = QuadrotorDynamics(P)
    with pytest.raises(DomainError, match="not finite"):
        plant.step(1e-3, (float("nan"), 0.0, 0.0, 0.0), ZERO6)


def test_state_round_trip_continues_identically():
    a = QuadrotorDynamics(P)
    U = (P.m * P.g * 1.1, 0.2, -0.1, 0.05)
    for _ in range(10):
        a.step(1e-3, U, ZERO6)
    b = QuadrotorDynamics(P)
    b.set_state(a.get_state())
    a.step(1e-3, U, ZERO6)
    b.step(1e-3, U, ZERO6)
    assert a.outputs() == b.outputs()


@pytest.mark.parametrize("kwargs, name", [
    ({"m": 0.0}, "m"), ({"m": -1.0}, "m"), ({"J": (0.16, 0.0, 0.32)}, "J2"),
    ({"l": float("nan")}, "l"), ({"K1": (0.01, -0.01, 0.01)}, "k_y"),
])
def test_invalid_parameters_are_named(kwargs, name):
    with pytest.raises(ParameterError) as info:
        QuadrotorParams(**kwargs)
    assert info.value.name == name
    assert name in str(info.value)


@pytest.mark.parametrize("unc", [-1.0, -2.0, float("inf")])
def test_invalid_uncertainty_is_named(unc):
    with pytest.raises(ParameterError, match="unc"):
        P.with_uncertainty(unc)


def test_invalid_substeps_is_named():
    with pytest.raises(ParameterError, match="substeps"):
        QuadrotorDynamics(P, substeps=0)
