"""The study of docs/RESULTS.md that only the compiled engine makes affordable.

- ``fine grid``: the letter's Section V grid (unc 0..0.3, i = 1..10, both laws, 50 s) at
  the converged step 0.25 ms, with ten times the letter's resolution in both axes
  (unc every 0.005, i every 0.1): 61 x 91 x 2 = 11,102 runs.
- ``Monte Carlo``: per level +/-10, 20, 30 % and per law, N >= 10,000 plants whose twelve
  parameters are drawn independently and uniformly in nominal (1 +/- unc)
  (``harness.studies.sweep.draw_plant``, common random numbers across laws and levels), at
  the letter's i = 10. The failure rate (diverged runs, or errors) is given with its 95 %
  Wilson score interval, and the worst draws are listed.
- ``flips``: the same plants over the first second at the steps ``FLIP_STEPS``: whether a
  draw's failure depends on the step (every failure of the 50 s runs is a flip before
  0.22 s).

Both are ordinary sweeps (``run_sweep``, resumable, one ``runs.csv`` each) on the compiled
engine; ``scripts/speed_study.py`` runs them and prints the tables.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

from harness.studies.sweep import SweepSpec

STEP = 2.5e-4  # the letter's converged step (docs/RESULTS.md, step convergence)
FINE_UNC = tuple(round(0.005 * k, 3) for k in range(61))
FINE_MAGNITUDES = tuple(round(1.0 + 0.1 * k, 1) for k in range(91))
MC_LEVELS = (0.1, 0.2, 0.3)
Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


def fine_grid_spec() -> SweepSpec:
    return SweepSpec(unc=FINE_UNC, magnitudes=FINE_MAGNITUDES, step=STEP, engine="compiled")


def monte_carlo_spec(draws: int, seed: int = 0, magnitude: float = 10.0) -> SweepSpec:
    return SweepSpec(unc=MC_LEVELS, magnitudes=(magnitude,), step=STEP, monte_carlo=draws,
                     seed=seed, engine="compiled")


FLIP_STEPS = (5e-4, 2.5e-4, 1.25e-4, 6.25e-5)
FLIP_HORIZON = 1.0  # s: every failure of the 50 s Monte Carlo is a flip before 0.22 s


def flip_spec(draws: int, step: float, seed: int = 0) -> SweepSpec:
    """The Monte Carlo's plants over its first second at another step: whether a draw flips
    is then a function of the step alone (the disturbance starts at 25 s, so the first
    second is the same experiment as the 50 s run's)."""
    return dataclasses.replace(monte_carlo_spec(draws, seed), step=step,
                               stop_time=FLIP_HORIZON)


def outcome_changes(coarse: Sequence[dict[str, Any]], fine: Sequence[dict[str, Any]]
                    ) -> dict[tuple[str, float], int]:
    """Per (controller, unc): the draws whose outcome (failed or not) differs between two
    runs of the same draws, e.g. at two steps."""
    fails = {(r["controller"], float(r["unc"]), r["draw"]): _failed(r) for r in fine}
    changes: dict[tuple[str, float], int] = {}
    for r in coarse:
        key = (r["controller"], float(r["unc"]))
        other = fails.get((*key, r["draw"]))
        if other is not None:
            changes[key] = changes.get(key, 0) + (other != _failed(r))
    return changes


def wilson(failures: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95 % by default):
    (p + z^2/2n -/+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), p = failures/n. Unlike
    p +/- z sqrt(p(1-p)/n) it stays inside [0, 1] and is not empty at 0 failures."""
    if n <= 0:
        raise ValueError(f"n: must be > 0, got {n}")
    p = failures / n
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    scale = 1 + z * z / n
    # At 0 (n) failures the bound is 0 (1) exactly; the formula gives it to round-off.
    low = 0.0 if failures == 0 else max(0.0, (centre - half) / scale)
    high = 1.0 if failures == n else min(1.0, (centre + half) / scale)
    return low, high


def _failed(row: dict[str, Any]) -> bool:
    return row["status"] != "ok"


def _value(row: dict[str, Any], key: str) -> float:
    v = row.get(key)
    return math.nan if v in (None, "") else float(v)


def failure_table(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (controller, unc): runs, failures, rate and its Wilson interval, the median and
    the largest RMS of X1 after the disturbance among the runs that finished."""
    groups: dict[tuple[str, float], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["controller"], float(r["unc"])), []).append(r)
    table = []
    for (controller, unc), members in sorted(groups.items()):
        failures = sum(_failed(r) for r in members)
        finished = sorted(_value(r, "rms_after_disturbance.X1") for r in members
                          if not _failed(r))
        low, high = wilson(failures, len(members))
        table.append({"controller": controller, "unc": unc, "runs": len(members),
                      "failures": failures, "rate": failures / len(members),
                      "wilson_low": low, "wilson_high": high,
                      "median_rms_x1": finished[len(finished) // 2] if finished else None,
                      "max_rms_x1": finished[-1] if finished else None})
    return table


def mcnemar_p(only_a: int, only_b: int) -> float:
    """The exact two-sided McNemar p-value: the discordant pairs as Binomial(n, 1/2)."""
    n, k = only_a + only_b, min(only_a, only_b)
    if n == 0:
        return 1.0
    return min(1.0, 2 * sum(math.comb(n, j) for j in range(k + 1)) / 2 ** n)


def paired_failures(rows: Sequence[dict[str, Any]], a: str = "mrise",
                    b: str = "rise") -> list[dict[str, Any]]:
    """Per unc level, over the draws both laws ran (the same plant for both): how many fail
    for both, for `a` only and for `b` only, and McNemar's p-value for "a fails as often as
    b" (the pairing removes the plant-to-plant spread the two Wilson intervals carry)."""
    by_draw: dict[tuple[float, Any], dict[str, bool]] = {}
    for r in rows:
        if r["controller"] in (a, b):
            by_draw.setdefault((float(r["unc"]), r["draw"]), {})[r["controller"]] = _failed(r)
    table = []
    for unc in sorted({u for u, _ in by_draw}):
        pairs = [v for (u, _), v in by_draw.items() if u == unc and len(v) == 2]
        both = sum(v[a] and v[b] for v in pairs)
        only_a = sum(v[a] and not v[b] for v in pairs)
        only_b = sum(v[b] and not v[a] for v in pairs)
        table.append({"unc": unc, "pairs": len(pairs), "both": both, f"only_{a}": only_a,
                      f"only_{b}": only_b, "p_value": mcnemar_p(only_a, only_b)})
    return table


def worst_draws(rows: Sequence[dict[str, Any]], count: int = 3) -> list[dict[str, Any]]:
    """Per (controller, unc): the failed draws first (earliest divergence first), then the
    largest RMS of X1 after the disturbance."""
    def badness(r: dict[str, Any]) -> tuple[int, float]:
        if _failed(r):
            return (1, -_value(r, "diverged_at"))
        return (0, _value(r, "rms_after_disturbance.X1"))

    out = []
    for key in sorted({(r["controller"], float(r["unc"])) for r in rows}):
        members = [r for r in rows if (r["controller"], float(r["unc"])) == key]
        out += sorted(members, key=badness, reverse=True)[:count]
    return out


def grid_summary(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per controller: runs, diverged runs, the smallest (unc, i) that diverges, and the
    largest RMS of X1 after the disturbance over the cells that finished."""
    out = []
    for controller in sorted({r["controller"] for r in rows}):
        members = [r for r in rows if r["controller"] == controller]
        failed = [r for r in members if _failed(r)]
        finished = [r for r in members if not _failed(r)]
        worst = max(finished, key=lambda r: _value(r, "rms_after_disturbance.X1"),
                    default=None)
        out.append({
            "controller": controller, "runs": len(members), "failures": len(failed),
            "first_failure": min(((float(r["unc"]), float(r["magnitude"])) for r in failed),
                                 default=None),
            "worst_cell": None if worst is None else (float(worst["unc"]),
                                                      float(worst["magnitude"])),
            "max_rms_x1": None if worst is None else _value(worst,
                                                            "rms_after_disturbance.X1")})
    return out


def paired(rows: Sequence[dict[str, Any]], key: str, num: str = "mrise",
           den: str = "rise") -> dict[str, Any] | None:
    """The ratio ``num``/``den`` of ``key`` over the cells both finished: median, range,
    and in how many cells ``num`` is the lower."""
    by_cell: dict[tuple[float, float], dict[str, float]] = {}
    for r in rows:
        if not _failed(r):
            cell = (float(r["unc"]), float(r["magnitude"]))
            by_cell.setdefault(cell, {})[r["controller"]] = _value(r, key)
    ratios = sorted(v[num] / v[den] for v in by_cell.values() if num in v and den in v)
    if not ratios:
        return None
    return {"key": key, "cells": len(ratios), "median": ratios[len(ratios) // 2],
            "min": ratios[0], "max": ratios[-1], "lower": sum(x < 1 for x in ratios)}
