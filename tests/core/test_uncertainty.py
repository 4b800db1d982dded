"""The uncertainty models: the letter's leaves the attitude loop exact; independent draws."""

from __future__ import annotations

import pytest

from mrise_fmu.errors import ParameterError
from mrise_fmu.experiment import Experiment
from mrise_fmu.params import QuadrotorParams
from mrise_fmu.uncertainty import UNCERTAIN_PARAMETERS, independent_factors, true_plant

NOMINAL = QuadrotorParams()


def attitude_ratios(p: QuadrotorParams) -> tuple[float, ...]:
    """What eq. (2) and the translational damping depend on, besides 1/m."""
    J1, J2, J3 = p.J
    return (p.l / J1, p.l / J2, p.c / J3, *(k / J for k, J in zip(p.K2, p.J)),
            *(k / p.m for k in p.K1))


def test_letter_model_leaves_the_inner_loop_exact_and_scales_thrust_effectiveness():
    p = true_plant(NOMINAL, 0.3, "letter")
    assert attitude_ratios(p) == pytest.approx(attitude_ratios(NOMINAL), rel=1e-14)
    assert NOMINAL.m / p.m == pytest.approx(1 / 1.3, rel=1e-14)
    assert p.g == NOMINAL.g


def test_independent_model_perturbs_the_inner_loop_within_the_level():
    p = true_plant(NOMINAL, 0.3, "independent", seed=4)
    ratios, nominal = attitude_ratios(p), attitude_ratios(NOMINAL)
    assert all(abs(a / b - 1) > 1e-6 for a, b in zip(ratios, nominal))
    flat, base = p.to_mapping(), NOMINAL.to_mapping()
    for name in UNCERTAIN_PARAMETERS:
        assert abs(flat[name] / base[name] - 1) <= 0.3
    assert flat["g"] == base["g"]


def test_independent_draws_are_seeded_and_shared_across_levels():
    a, b = independent_factors(0.2, seed=7, draw=3), independent_factors(0.2, seed=7, draw=3)
    assert a == b
    assert a != independent_factors(0.2, seed=8, draw=3)
    assert a != independent_factors(0.2, seed=7, draw=4)
    # Common random numbers: the normalised factor is the same at every level.
    c = independent_factors(0.1, seed=7, draw=3)
    for name in a:
        assert (a[name] - 1) / 0.2 == pytest.approx((c[name] - 1) / 0.1, rel=1e-12)


def test_scenario_letter_default_is_unchanged_and_independent_uses_the_seed():
    assert Experiment(unc=0.2).true_plant() == NOMINAL.with_uncertainty(0.2)
    one = Experiment(unc=0.2, uncertainty="independent", seed=1).true_plant()
    assert one == Experiment(unc=0.2, uncertainty="independent", seed=1).true_plant()
    assert one != Experiment(unc=0.2, uncertainty="independent", seed=2).true_plant()


def test_unknown_model_and_negative_seed_are_named():
    with pytest.raises(ParameterError) as info:
        true_plant(NOMINAL, 0.1, "gaussian")
    assert info.value.name == "uncertainty"
    with pytest.raises(ParameterError) as info:
        independent_factors(0.1, seed=-1)
    assert info.value.name == "seed"
