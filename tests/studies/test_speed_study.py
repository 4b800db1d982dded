"""The speed study's specs and statistics (the runs themselves are scripts/speed_study.py)."""

from __future__ import annotations

import pytest

from harness.studies import speed_study
from harness.studies.sweep import make_cases


def test_fine_grid_has_ten_times_the_letters_resolution():
    spec = speed_study.fine_grid_spec()
    assert spec.engine == "compiled" and spec.step == 2.5e-4 and spec.stop_time == 50.0
    assert spec.unc[0] == 0.0 and spec.unc[-1] == 0.3 and spec.unc[1] == 0.005
    assert spec.magnitudes[0] == 1.0 and spec.magnitudes[-1] == 10.0
    assert spec.magnitudes[1] == 1.1
    assert len(make_cases(spec)) == 61 * 91 * 2


def test_monte_carlo_draws_independently_per_level():
    spec = speed_study.monte_carlo_spec(draws=10_000)
    assert spec.unc == (0.1, 0.2, 0.3) and spec.monte_carlo == 10_000
    cases = make_cases(speed_study.monte_carlo_spec(draws=3))
    assert len(cases) == 3 * 3 * 2
    first = [c for c in cases if c.unc == 0.1 and c.controller == "mrise"]
    assert len({c.plant for c in first}) == 3  # three different plants


@pytest.mark.parametrize("k, n, low, high", [
    # Values of the Wilson score interval (z = 1.96) computed by hand.
    (0, 10, 0.0, 0.27753), (5, 10, 0.23659, 0.76341), (10, 10, 0.72247, 1.0),
    (12, 10_000, 0.000686, 0.002095),
])
def test_wilson_interval(k, n, low, high):
    lo, hi = speed_study.wilson(k, n)
    assert lo == pytest.approx(low, abs=2e-5) and hi == pytest.approx(high, abs=2e-5)
    assert lo <= k / n <= hi


def test_wilson_refuses_no_runs():
    with pytest.raises(ValueError, match="n"):
        speed_study.wilson(0, 0)


def test_failure_table_and_worst_draws():
    rows = [{"controller": "rise", "unc": 0.3, "status": s, "diverged_at": t, "draw": d,
             "rms_after_disturbance.X1": x}
            for d, (s, t, x) in enumerate([("ok", None, 0.1), ("diverged", 30.0, None),
                                           ("ok", None, 0.5), ("diverged", 26.0, None)])]
    (t,) = speed_study.failure_table(rows)
    assert (t["runs"], t["failures"], t["rate"], t["max_rms_x1"]) == (4, 2, 0.5, 0.5)
    worst = speed_study.worst_draws(rows, count=3)
    assert [r["draw"] for r in worst] == [3, 1, 2]  # earliest divergence first


@pytest.mark.parametrize("only_a, only_b, p", [
    # Exact binomial tails by hand: 2 * (1 + 5) / 32, 2 * 1 / 2, and no discordant pair.
    (1, 4, 0.375), (0, 1, 1.0), (0, 0, 1.0), (0, 10, 2 / 1024),
])
def test_mcnemar_p(only_a, only_b, p):
    assert speed_study.mcnemar_p(only_a, only_b) == pytest.approx(p)
    assert speed_study.mcnemar_p(only_b, only_a) == pytest.approx(p)


def test_paired_failures_count_each_draw_once_per_level():
    outcomes = {(0.3, 0): ("diverged", "diverged"), (0.3, 1): ("diverged", "ok"),
                (0.3, 2): ("ok", "ok"), (0.3, 3): ("diverged", "ok"),
                (0.2, 0): ("ok", "diverged")}
    rows = [{"controller": c, "unc": u, "draw": d, "status": s, "diverged_at": 1.0}
            for (u, d), pair in outcomes.items() for c, s in zip(("mrise", "rise"), pair)]
    rows.append({"controller": "mrise", "unc": 0.2, "draw": 9, "status": "diverged",
                 "diverged_at": 1.0})  # no RISE partner: not a pair
    low, high = speed_study.paired_failures(rows)
    assert (low["unc"], low["pairs"], low["both"], low["only_mrise"], low["only_rise"]) == (
        0.2, 1, 0, 0, 1)
    assert (high["pairs"], high["both"], high["only_mrise"], high["only_rise"]) == (4, 1, 2, 0)
    assert high["p_value"] == pytest.approx(0.5)


def test_paired_ratio_over_the_cells_both_finished():
    rows = [{"controller": c, "unc": 0.1, "magnitude": i, "status": s,
             "rms_after_disturbance.X1": x}
            for c, i, s, x in [("mrise", 1.0, "ok", 1.0), ("rise", 1.0, "ok", 2.0),
                               ("mrise", 2.0, "ok", 3.0), ("rise", 2.0, "ok", 2.0),
                               ("mrise", 3.0, "diverged", None), ("rise", 3.0, "ok", 1.0)]]
    t = speed_study.paired(rows, "rms_after_disturbance.X1")
    assert (t["cells"], t["min"], t["max"], t["lower"]) == (2, 0.5, 1.5, 1)


def test_flip_spec_flies_the_monte_carlos_plants_over_one_second():
    mc = make_cases(speed_study.monte_carlo_spec(draws=4))
    flips = make_cases(speed_study.flip_spec(draws=4, step=1.25e-4))
    assert [(c.controller, c.unc, c.draw, c.plant) for c in flips] == [
        (c.controller, c.unc, c.draw, c.plant) for c in mc]
    assert {(c.step, c.stop_time) for c in flips} == {(1.25e-4, speed_study.FLIP_HORIZON)}


def test_outcome_changes_between_two_runs_of_the_same_draws():
    def rows(statuses):
        return [{"controller": "rise", "unc": 0.3, "draw": d, "status": s}
                for d, s in enumerate(statuses)]
    changes = speed_study.outcome_changes(rows(["ok", "diverged", "ok", "diverged"]),
                                          rows(["ok", "ok", "diverged", "diverged"]))
    assert changes == {("rise", 0.3): 2}
