"""``mrise bench`` runs and prints well-formed output (no timing assertions: timings are noisy)."""

from __future__ import annotations

import json
import math

import pytest

from harness.bench import VARIANTS, BenchSettings, format_report, run_bench
from harness.cli import main

pytestmark = pytest.mark.slow  # builds or runs FMUs

TINY = ["--stop-time", "0.05", "--repeats", "1"]


@pytest.fixture(scope="module")
def report() -> dict:
    """A tiny benchmark with the sweep estimate (one 0.02 s sample run on one worker)."""
    return run_bench(BenchSettings(stop_time=0.05, repeats=1, workers=1, sweep_runs=1,
                                   sweep_stop_time=0.02))


def _positive(value) -> bool:
    return isinstance(value, float) and math.isfinite(value) and value > 0


def test_report_has_every_variant_and_the_ratios(report):
    assert set(report["realtime_factor"]) == set(VARIANTS)
    for name in VARIANTS:
        run = report["runs"][name]
        assert run["status"] == "ok", (name, run["note"])
        assert _positive(run["realtime_factor"]) and _positive(run["steps_per_s"])
        assert len(run["walls_s"]) == 1
        assert run["realtime_factor"] == report["realtime_factor"][name]
    assert report["scenario"]["macro_steps"] == 50
    assert _positive(report["fmi_overhead"]) and _positive(report["libcosim_over_ours"])
    assert report["fmi_overhead"] == pytest.approx(
        report["runs"]["gauss_seidel"]["wall_s"] / report["runs"]["in_process"]["wall_s"])


def test_variants_simulate_the_same_system(report):
    """Gauss-Seidel is the in-process loop; libcosim is our Jacobi (to round-off)."""
    d = report["final_position_distance_m"]
    assert d["gauss_seidel_vs_in_process"] < 1e-9
    assert d["libcosim_vs_jacobi"] < 1e-9


def test_sweep_estimate_covers_the_default_grid(report):
    sweep = report["sweep"]
    assert sweep["grid_runs"] == 2 * 7 * 10 and sweep["grid_stop_time_s"] == 50.0
    assert sweep["sample_runs"] == 1 and sweep["sample_statuses"] == {"ok": 1}
    assert _positive(report["sweep_estimate_s"]) and report["sweep_estimate_s"] == (
        sweep["estimate_s"])
    assert set(report["targets"]) == {"gauss_seidel_realtime_factor", "fmi_overhead",
                                      "libcosim_over_ours", "sweep_estimate_s"}
    assert all(isinstance(t["met"], bool) for t in report["targets"].values())


def test_table_has_a_row_per_variant_and_the_targets(report):
    text = format_report(report)
    rows = [line for line in text.splitlines() if line.startswith("| (")]
    assert len(rows) == len(VARIANTS)
    assert all(len(row.split("|")) == 7 for row in rows)  # variant + 4 numbers
    assert "FMI overhead" in text and "default sweep (140 runs x 50 s" in text
    assert text.count(" -> ") == 4


def test_cli_json_is_one_object_with_the_required_keys(capsys):
    assert main(["bench", "--json", "--no-sweep", *TINY]) == 0
    out = json.loads(capsys.readouterr().out)  # the whole stdout is one JSON document
    assert set(out["realtime_factor"]) == {"in_process", "gauss_seidel", "jacobi", "libcosim"}
    assert {"fmi_overhead", "libcosim_over_ours", "sweep_estimate_s"} <= set(out)
    assert out["sweep_estimate_s"] is None and out["targets"]["sweep_estimate_s"]["met"] is None


def test_cli_table_without_libcosim_says_so(capsys):
    assert main(["bench", "--no-sweep", "--no-libcosim", *TINY]) == 0
    out = capsys.readouterr().out
    assert "| (c) libcosim, Jacobi           | - | - | - | - |" in out
    assert "not run (--no-libcosim)" in out


@pytest.mark.parametrize("argv", [["--stop-time", "0"], ["--repeats", "0"],
                                  ["--step", "nan"]])
def test_bad_arguments_are_refused(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", *argv])
    assert exc.value.code == 2
    assert "must be" in capsys.readouterr().err
