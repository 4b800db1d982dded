"""`mrise run`, `mrise ssp`: the files they write and their errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harness.cli import main
from harness.results.plots import FIGURES
from harness.results.result_files import read_result
from mrise_fmu.experiment import LETTER_COMPARED

pytestmark = pytest.mark.slow  # builds or runs FMUs

SHORT = ["--stop-time", "0.5", "--output-interval", "0.01", "--no-progress"]


def test_run_compare_writes_results_metrics_and_figures(tmp_path, capsys):
    assert main(["run", "--compare", "--t-on", "0.25", "--out", str(tmp_path), *SHORT]) == 0
    for controller in LETTER_COMPARED:
        metrics = json.loads((tmp_path / controller / "metrics.json").read_text())
        assert metrics["status"] == "ok" and metrics["diverged_at"] is None
        assert set(metrics["rms"]) == set(metrics["rms_after_disturbance"]) == {
            "X1", "X2", "X3", "X4"}
        assert metrics["wall_time_s"] > 0
        table = read_result(tmp_path / controller / "result.csv")
        names = table.dtype.names
        assert names[0] == "time" and len(table) == 51
        assert {"x", "phi", "xd", "psid", "U1", "U2_psi", "d_x", "e_x", "e_theta"} <= set(names)
        for figure in FIGURES:
            assert (tmp_path / controller / figure).stat().st_size > 10_000
    for figure in FIGURES:
        assert (tmp_path / figure).stat().st_size > 10_000
    assert "comparison figures" in capsys.readouterr().out


def test_paper_preset_reports_divergence_not_nan(tmp_path):
    assert main(["run", "--preset", "paper", "--stop-time", "2", "--out", str(tmp_path),
                 "--no-progress"]) == 0
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["status"] == "diverged"
    assert 0 < metrics["diverged_at"] < 2
    table = read_result(tmp_path / "result.csv")
    assert np.isfinite(table.view((np.float64, len(table.dtype)))).all()


def test_zero_started_connections_flip_the_jacobi_loop(tmp_path):
    """fmpy.ssp's start (tests/interop/test_ssp_importers.py) from the command line."""
    grid = ["--algorithm", "jacobi", "--step", "0.001", "--stop-time", "0.2", "--no-progress"]
    status = {}
    for start in ("start-outputs", "zero"):
        out = tmp_path / start
        assert main(["run", *grid, "--connections-start", start, "--out", str(out)]) == 0
        status[start] = json.loads((out / "metrics.json").read_text())
    assert status["start-outputs"]["status"] == "ok"
    assert status["zero"]["status"] == "diverged"
    assert status["zero"]["diverged_at"] == pytest.approx(0.110)  # the step from 0.109 s


def test_bad_step_is_an_error_before_the_run(tmp_path, capsys):
    assert main(["run", "--step", "0.0003", "--out", str(tmp_path), *SHORT[:2]]) == 2
    assert "does not divide the horizon" in capsys.readouterr().err
    assert not (tmp_path / "result.csv").exists()


def test_ssp_export(tmp_path, capsys):
    out = tmp_path / "letter.ssp"
    assert main(["ssp", "--out", str(out), "--stop-time", "1"]) == 0
    assert out.stat().st_size > 0 and "wrote" in capsys.readouterr().out


def test_a_system_file_keeps_its_values_unless_an_option_is_given(tmp_path):
    from harness.cli import build_parser
    from harness.cli.run import _system
    from harness.cosim.experiment import LETTER_SYSTEM

    text = LETTER_SYSTEM.read_text().replace("parameters = { unc = 0.2 }",
                                             "parameters = { unc = 0.05 }")
    path = tmp_path / "mine.toml"
    path.write_text(text)
    args = build_parser().parse_args(["run", "--system", str(path), "--magnitude", "3"])
    system, _ = _system(args)
    assert system.fmu("plant").parameters["unc"] == 0.05
    assert system.fmu("disturbance").parameters["magnitude"] == 3.0
    assert system.experiment.stop == 50.0


def test_disturbance_csv_missing_a_column_is_reported(tmp_path, capsys):
    csv = tmp_path / "d.csv"
    csv.write_text("time,d_x,d_y,d_z,d_phi,d_theta\n0,0,0,0,0,0\n1,1,1,1,1,1\n")
    code = main(["run", "--disturbance-csv", str(csv), "--out", str(tmp_path / "o"), *SHORT])
    assert code == 2
    assert "missing input signal column(s) ['d_psi']" in capsys.readouterr().err
