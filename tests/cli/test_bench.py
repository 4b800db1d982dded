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
                                   sweep_stop_time=0.02, batch_draws=2))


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
    assert report["fmi3_over_fmi2"] == pytest.approx(
        report["runs"]["gauss_seidel_fmi3"]["wall_s"] / report["runs"]["gauss_seidel"]["wall_s"])


def test_variants_simulate_the_same_system(report):
    """Gauss-Seidel is the in-process loop; libcosim is our Jacobi (to round-off)."""
    d = report["final_position_distance_m"]
    assert d["gauss_seidel_vs_in_process"] < 1e-9
    assert d["fmi3_vs_fmi2"] == 0.0  # the same slaves behind both FMI versions
    assert d["libcosim_vs_jacobi"] < 1e-9
    assert d["compiled_vs_in_process"] == 0.0  # the same loop, compiled


ENGINES = ("fmu", "core", "compiled")


@pytest.mark.parametrize("engine", ENGINES)
def test_sweep_estimate_covers_the_default_grid_per_engine(report, engine):
    sweep = report["sweep"][engine]
    assert sweep["engine"] == engine
    assert sweep["grid_runs"] == 2 * 7 * 10 and sweep["grid_stop_time_s"] == 50.0
    assert sweep["sample_runs"] == 1 and sweep["sample_statuses"] == {"ok": 1}
    assert _positive(report["sweep_estimate_s"][engine]) and report["sweep_estimate_s"][
        engine] == sweep["estimate_s"]
    # 10,000 draws cost what 10,000 grid runs cost: the same fixed cost, more runs.
    mc = report["monte_carlo_10k_estimate_s"][engine]
    assert mc == pytest.approx(sweep["fixed_s"] + 10_000 * sweep["mean_run_s"]
                               / sweep["workers"])
    # The pool's own start-up (to its first row, less its run) is part of the fixed cost.
    assert 0 < sweep["pool_startup_s"] <= sweep["fixed_s"] + 1e-9
    assert mc > report["sweep_estimate_s"][engine]


def test_compiled_engine_is_timed_at_each_step(report):
    """Single run and grid at 1 ms (where the targets were set) and at the grid's 0.25 ms,
    the latter the grid estimate above, not measured twice."""
    by_step = report["compiled_by_step"]
    assert set(by_step) == {"0.001", "0.00025"}
    for c in by_step.values():
        assert c["single"]["status"] == "ok" and _positive(c["realtime_factor"])
        assert _positive(c["single_cpu_per_step_us"]) and _positive(c["sweep_wall_per_step_us"])
        assert c["grid"]["step_s"] == c["step_s"] and c["grid"]["sample_statuses"] == {"ok": 1}
        assert c["monte_carlo_10k_s"] > c["grid_s"] > 0
    assert by_step["0.00025"]["grid"] == report["sweep"]["compiled"]
    assert by_step["0.00025"]["grid_s"] == report["sweep_estimate_s"]["compiled"]


def test_targets_cover_both_issues(report):
    assert set(report["targets"]) == {
        "gauss_seidel_realtime_factor", "fmi_overhead", "libcosim_over_ours",
        "sweep_estimate_s", "compiled_realtime_factor", "compiled_sweep_estimate_s",
        "compiled_monte_carlo_10k_estimate_s", "batch_monte_carlo_10k_estimate_s",
        "batch_agreement", "compiled_10_step_run_us"}
    assert report["targets"]["fmi_overhead"]["target"] == "<= 2"
    fixed = report["fixed_cost"]
    assert report["targets"]["compiled_10_step_run_us"]["value"] == fixed["median_us"]
    assert fixed["steps"] == 10 and 0 < fixed["p10_us"] <= fixed["median_us"] <= fixed["p90_us"]
    batch_runs = "not_run" not in report["batch"]  # libmvec's AVX2 functions run here
    assert all(isinstance(t["met"], bool) for name, t in report["targets"].items()
               if batch_runs or not name.startswith("batch"))
    assert report["targets"]["sweep_estimate_s"]["value"] == report["sweep_estimate_s"]["fmu"]
    assert report["targets"]["compiled_realtime_factor"]["value"] == (
        report["realtime_factor"]["compiled"])


def test_batch_engine_estimate_and_agreement_are_reported(report):
    b = report["batch"]
    if "not_run" in b:
        assert "batch engine: not run:" in format_report(report)
        return
    assert b["draws"] == 2 and _positive(b["monte_carlo_10k_estimate_s"])
    assert b["monte_carlo_10k_estimate_s"] == pytest.approx(b["batch_wall_s"] * 5000)
    assert b["agreement_passed"] and b["largest_relative_difference"] <= 1e-9
    assert "10,000 draws estimated" in format_report(report)


def test_table_has_a_row_per_variant_and_the_targets(report):
    text = format_report(report)
    rows = [line for line in text.splitlines() if line.startswith("| (")]
    assert len(rows) == len(VARIANTS) + 1  # and the compiled sweep's per-run row
    assert all(len(row.split("|")) == 7 for row in rows)  # variant + 4 numbers
    assert any("compiled (single run)" in row for row in rows)
    assert any("compiled (sweep, per run)" in row for row in rows)
    assert "FMI overhead" in text and "default grid (140 runs)" in text
    estimates = [line for line in text.splitlines()
                 if line.startswith(("| fmu ", "| core ", "| compiled "))]
    assert len(estimates) == 3
    assert text.count(" -> ") == len(report["targets"])  # one line per target
    assert all(f"  {name} " in text for name in report["targets"])
    assert "| 1 | " in text and "| 0.25 | " in text  # the compiled engine per step
    host = report["machine"]
    assert host["cpu"] and host["started"]["utc"] < host["ended"]["utc"]
    assert len(host["started"]["load_average"]) == 3
    target = host["compile_target"]  # the model name alone can hide the vector width
    assert target["vectors"] in ("AVX-512", "AVX2", "none") and target["cpu"]
    assert (f"host: {host['cpu']} (LLVM {target['cpu']}, {target['vectors']}: "
            f"{target['doubles']} doubles a vector), {host['cpus']} cores") in text


def test_the_limit_ratio_is_the_same_loop_in_c(report):
    """The C port ends on the compiled engine's table bit for bit before it is timed."""
    for key, limit in report["c_port"].items():
        assert limit["step_s"] == float(key)
        if limit["status"] == "not run":
            pytest.skip(limit["note"])  # no C compiler here
        assert limit["status"] == "ok", limit["note"]
        assert _positive(limit["compiled_over_c"]) and len(limit["c_cpus_s"]) == 1
        assert "-ffp-contract=off" in limit["flags"]
    text = format_report(report)
    assert text.count("limit ratio at ") == len(report["c_port"]) == 2


def test_the_c_port_refuses_what_it_does_not_port():
    from harness.bench import c_port
    from mrise_fmu.experiment import LETTER

    for changes in ({"trajectory": "figure8"}, {"disturbance": "step"},
                    {"attitude_derivative": "analytic"}, {"start": "ramp"}):
        with pytest.raises(c_port.PortUnavailableError, match="the letter's case only"):
            c_port.letter_case(LETTER.with_changes(**changes))


def test_cli_json_is_one_object_with_the_required_keys(capsys):
    assert main(["bench", "--json", "--no-sweep", *TINY]) == 0
    out = json.loads(capsys.readouterr().out)  # the whole stdout is one JSON document
    assert set(out["realtime_factor"]) == {"in_process", "gauss_seidel", "gauss_seidel_fmi3",
                                           "jacobi", "libcosim", "compiled"}
    assert _positive(out["realtime_factor"]["compiled"])
    assert {"fmi_overhead", "libcosim_over_ours", "fmi3_over_fmi2", "sweep_estimate_s",
            "monte_carlo_10k_estimate_s"} <= set(out)
    assert out["sweep_estimate_s"] == {"fmu": None, "core": None, "compiled": None}
    assert out["monte_carlo_10k_estimate_s"]["compiled"] is None
    assert out["targets"]["sweep_estimate_s"]["met"] is None


def test_cli_table_without_libcosim_says_so(capsys):
    assert main(["bench", "--no-sweep", "--no-libcosim", *TINY]) == 0
    out = capsys.readouterr().out
    assert "| (c) libcosim, Jacobi           | - | - | - | - |" in out
    assert "(c) libcosim, Jacobi: not run (--no-libcosim)" in out  # the status said once


@pytest.mark.parametrize("argv", [["--stop-time", "0"], ["--repeats", "0"],
                                  ["--step", "nan"]])
def test_bad_arguments_are_refused(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", *argv])
    assert exc.value.code == 2
    assert "must be" in capsys.readouterr().err
