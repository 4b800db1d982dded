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


def test_paired_ratio_over_the_cells_both_finished():
    rows = [{"controller": c, "unc": 0.1, "magnitude": i, "status": s,
             "rms_after_disturbance.X1": x}
            for c, i, s, x in [("mrise", 1.0, "ok", 1.0), ("rise", 1.0, "ok", 2.0),
                               ("mrise", 2.0, "ok", 3.0), ("rise", 2.0, "ok", 2.0),
                               ("mrise", 3.0, "diverged", None), ("rise", 3.0, "ok", 1.0)]]
    t = speed_study.paired(rows, "rms_after_disturbance.X1")
    assert (t["cells"], t["min"], t["max"], t["lower"]) == (2, 0.5, 1.5, 1)
