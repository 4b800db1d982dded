"""Gain analysis: the linearised poles of each loop and the conditions (33)-(35)."""

import numpy as np
import pytest

from harness.studies.gains_report import report
from mrise_fmu.analysis import characteristic_polynomial, gain_conditions, loop_poles, warnings_for
from mrise_fmu.controllers import Gains

PAPER = Gains.preset("paper")


def test_without_tanh_slope_the_poles_are_those_of_model_notes():
    outer = np.roots(characteristic_polynomial("mrise", 2.0, 0.0, 5.0, 2.5, 1.0))
    inner = np.roots(characteristic_polynomial("mrise", 5.0, 0.0, 10.0, 9.0, 1.0))
    np.testing.assert_allclose(sorted(outer, key=lambda p: (p.real, p.imag)),
                               [-1.84126, -0.57937 - 4.47558j, -0.57937 + 4.47558j], atol=1e-4)
    np.testing.assert_allclose(sorted(inner, key=lambda p: (p.real, p.imag)),
                               [-4.96114, -0.51943 - 10.41999j, -0.51943 + 10.41999j], atol=1e-4)


def test_mrise_polynomial_has_zeros_at_minus_alphas():
    # s^3 + K (s + a)(s + b): for large K two poles approach -a and -b.
    poles = np.roots(characteristic_polynomial("mrise", 1e6, 0.0, 5.0, 2.5, 1.0))
    slow = sorted(poles, key=lambda p: -p.real)[:2]
    np.testing.assert_allclose(sorted(np.real(slow)), [-5.0, -2.5], rtol=1e-4)


@pytest.mark.parametrize("law", ["mrise", "rise"])
def test_paper_preset_is_flagged_and_tuned_is_not(law):
    assert len(warnings_for(*loop_poles(PAPER, law))) == 3
    assert warnings_for(*loop_poles(Gains.preset("tuned"), law)) == []


def test_disturbance_bounds_of_condition_35():
    gc = gain_conditions(PAPER, magnitude=10.0, unc=0.2)
    # ||d_Lambda_dot|| / m peaks near i*sqrt(2)/m_true on the helix plus ||X1d_ddot|| = 4.
    assert 6.0 < gc.zeta_N1d < 4.0 + 10.0 * np.sqrt(3) / 2.4
    assert not gc.beta1_ok and not gc.beta2_ok
    assert gain_conditions(PAPER, magnitude=0.0).zeta_N1d == pytest.approx(4.0, rel=1e-3)


def test_report_names_the_violations():
    text, warnings = report(PAPER)
    assert "VIOLATED" in text
    assert any("lightly damped" in w for w in warnings)
