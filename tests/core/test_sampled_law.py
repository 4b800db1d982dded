"""The sampled-data law shared by MRISE and RISE: exact linear term, quadratures, first sample."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrise_fmu.controllers.command_filter import CommandFilter
from mrise_fmu.controllers.mrise import MriseLaw
from mrise_fmu.controllers.rise import RiseLaw
from mrise_fmu.kernels import law as law_kernel

K_S, ALPHA_A, ALPHA_B = 5.0, 5.0, 2.5


def error_signal(t: float) -> tuple[list[float], list[float], list[float]]:
    """e = sin(3t + k), its first two derivatives, per axis k."""
    e = [math.sin(3 * t + k) for k in range(3)]
    e_dot = [3 * math.cos(3 * t + k) for k in range(3)]
    e_ddot = [-9 * math.sin(3 * t + k) for k in range(3)]
    return e, e_dot, e_ddot


def linear_law_exact(t: float) -> np.ndarray:
    """u(t) of u_dot = -(k_s + 1) r, u(0) = 0, in closed form for e = sin(3t + k)."""
    c1, c0 = ALPHA_A + ALPHA_B, ALPHA_A * ALPHA_B
    (e_t, e_dot_t, _), (e_0, e_dot_0, _) = error_signal(t), error_signal(0.0)
    integral_e = [(math.cos(k) - math.cos(3 * t + k)) / 3 for k in range(3)]
    return np.array([-(K_S + 1) * ((e_dot_t[k] - e_dot_0[k]) + c1 * (e_t[k] - e_0[k])
                                   + c0 * integral_e[k]) for k in range(3)])


def run_law(law, h: float, t_end: float, accel_scale: float = 1.0) -> np.ndarray:
    n = round(t_end / h)
    u = None
    for k in range(n + 1):
        e, e_dot, e_ddot = error_signal(k * h)
        u = law.command(e, e_dot, [accel_scale * a for a in e_ddot], h)
    return np.array(u)


def test_linear_term_is_integrated_exactly_up_to_the_integral_of_e():
    # k_u = beta = 0: u_dot = -(k_s + 1) r. The acceleration inside r is integrated
    # exactly (from the e_dot differences): only the trapezoid on the integral of e
    # is left, a second-order error.
    errors = []
    for h in (1e-2, 5e-3, 2.5e-3):
        law = MriseLaw(0.0, K_S, 0.0, ALPHA_A, ALPHA_B, eps=1.0)
        errors.append(np.abs(run_law(law, h, 2.0) - linear_law_exact(2.0)).max())
    assert errors[-1] < 1e-4
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.05)
    assert errors[1] / errors[2] == pytest.approx(4.0, rel=0.05)


def test_without_robust_term_the_measured_acceleration_is_not_used():
    a = MriseLaw(0.0, K_S, 0.0, ALPHA_A, ALPHA_B, eps=1.0)
    b = MriseLaw(0.0, K_S, 0.0, ALPHA_A, ALPHA_B, eps=1.0)
    assert list(run_law(a, 1e-3, 0.5)) == list(run_law(b, 1e-3, 0.5, accel_scale=-7.0))


def test_mrise_without_its_robust_term_is_rise_without_its_robust_term():
    rng = np.random.default_rng(11)
    mrise = MriseLaw(0.0, K_S, 0.0, ALPHA_A, ALPHA_B, eps=0.5)
    rise = RiseLaw(0.0, K_S, 0.0, ALPHA_A, ALPHA_B, eps=0.5)
    for _ in range(200):
        e, e_dot, e_ddot = (list(rng.normal(0, 1, 3)) for _ in range(3))
        assert mrise.command(e, e_dot, e_ddot, 1e-3) == rise.command(e, e_dot, e_ddot, 1e-3)


@pytest.mark.parametrize("law_class", [MriseLaw, RiseLaw])
def test_robust_term_is_integrated_by_the_trapezoid_rule(law_class):
    # beta alone (K = k_s + 1 taken out by comparing with beta = 0): the increment of
    # one step is -(h/2)(rho_n + rho_(n-1)).
    with_beta = law_class(0.0, K_S, 2.0, ALPHA_A, ALPHA_B, eps=0.5)
    without = law_class(0.0, K_S, 0.0, ALPHA_A, ALPHA_B, eps=0.5)
    h = 1e-3
    samples = [error_signal(k * h) for k in range(2)]
    for e, e_dot, e_ddot in samples:
        u_beta = with_beta.command(e, e_dot, e_ddot, h)
        u_plain = without.command(e, e_dot, e_ddot, h)
    rho = [law_kernel.robust(e, e_dot, e_ddot, 0.0, with_beta.constants)
           for e, e_dot, e_ddot in samples]
    for i in range(3):
        assert u_beta[i] - u_plain[i] == pytest.approx(-0.5 * h * (rho[0][i] + rho[1][i]),
                                                      rel=1e-12)


@pytest.mark.parametrize("law_class", [MriseLaw, RiseLaw])
def test_first_sample_gives_hover_whatever_the_step(law_class):
    law = law_class(0.01, K_S, 0.5, ALPHA_A, ALPHA_B, eps=1.0)
    assert law.command([1.0, 2.0, 3.0], [0.5, 0.5, 0.5], [9.0, 9.0, 9.0], 123.0) == [0, 0, 0]


@pytest.mark.parametrize("law_class", [MriseLaw, RiseLaw])
def test_thrust_floor_clamps_the_state_so_neither_law_winds_up(law_class):
    floor = -8.0
    law = law_class(0.01, K_S, 0.5, ALPHA_A, ALPHA_B, eps=1.0, z_floor=floor)
    h = 1e-3
    for k in range(2000):  # the vehicle keeps rising above the reference: u_z is driven down
        u = law.command([0.0, 0.0, 1.0 + k * h], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], h)
        assert u[2] >= floor
    assert u[2] == floor
    # The error turns: the command leaves the floor at once (no wound-up integral to undo).
    u = law.command([0.0, 0.0, -1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 0.0], h)
    assert u[2] > floor


@pytest.mark.parametrize("law_class", [MriseLaw, RiseLaw])
def test_state_round_trip(law_class):
    a = law_class(0.01, K_S, 0.5, ALPHA_A, ALPHA_B, eps=1.0)
    for k in range(10):
        a.command(*error_signal(k * 1e-3), 1e-3)
    b = law_class(0.01, K_S, 0.5, ALPHA_A, ALPHA_B, eps=1.0)
    b.set_state(a.get_state())
    for k in range(10, 20):
        assert a.command(*error_signal(k * 1e-3), 1e-3) == b.command(*error_signal(k * 1e-3),
                                                                     1e-3)


def test_command_filter_acceleration_is_the_one_just_before_the_sample():
    # The filter's acceleration jumps where its held command changes; accel() is the
    # value at the end of the step, with the command held over it, as a plant reports.
    f = CommandFilter(40.0)
    f.start(0.2)
    assert (f.value, f.rate, f.accel()) == (0.2, 0.0, 0.0)
    f.advance(0.5, 1e-3)
    w = 40.0
    assert f.accel() == w * w * (0.5 - f.value) - 2 * w * f.rate
    f.advance(-0.3, 1e-3)
    assert f.accel() == w * w * (-0.3 - f.value) - 2 * w * f.rate
