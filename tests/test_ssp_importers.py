"""`mrise ssp`'s archive runs the same experiment in importers that ignore .ssv files.

fmpy.ssp applies no parameter file (and cannot set a String): the archive's
FMU copies carry the values as their start values (harness.fmu_copy).
"""

from __future__ import annotations

import dataclasses
import json
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.ssp.simulation import simulate_ssp

from harness.experiment import LetterCase, letter_system, run_experiment
from harness.libcosim_run import run_ssp
from harness.ssp import write_ssp
from harness.wiring import resolve
from mrise_fmu.references import make_reference

H = 0.001
CASE = LetterCase(stop_time=0.5, step=H, output_interval=H, algorithm="jacobi", t_on=0.2)
FIGURE8 = dataclasses.replace(CASE, trajectory="figure8", speed=1.5)


def _archive(case: LetterCase, folder) -> object:
    from harness.experiment import DEFAULT_FMU_DIR
    from harness.fmus import ensure_fmus

    ensure_fmus(DEFAULT_FMU_DIR)
    return write_ssp(resolve(letter_system(case)), folder / "letter.ssp")


@pytest.fixture(scope="module")
def letter_ssp(tmp_path_factory):
    return _archive(CASE, tmp_path_factory.mktemp("ssp"))


@pytest.fixture(scope="module")
def figure8_ssp(tmp_path_factory):
    return _archive(FIGURE8, tmp_path_factory.mktemp("ssp8"))


def test_each_fmu_copy_carries_its_instances_values(figure8_ssp, tmp_path):
    with zipfile.ZipFile(figure8_ssp) as z:
        z.extractall(tmp_path)
        ssv = z.read("resources/reference.ssv").decode()
    md = read_model_description(str(tmp_path / "resources" / "reference.fmu"))
    start = {v.name: v.start for v in md.modelVariables}
    assert start["trajectory"] == "figure8" and float(start["speed"]) == 1.5
    with zipfile.ZipFile(tmp_path / "resources" / "reference.fmu") as z:
        baked = json.loads(z.read("resources/start_values.json"))
    assert baked["trajectory"] == "figure8" and baked["speed"] == 1.5
    assert 'name="speed"' in ssv and "trajectory" not in ssv  # fmpy.ssp cannot set Strings
    plant = read_model_description(str(tmp_path / "resources" / "plant.fmu"))
    assert float({v.name: v.start for v in plant.modelVariables}["unc"]) == CASE.unc


def test_fmpy_ssp_runs_the_archive_with_its_values(letter_ssp):
    theirs = simulate_ssp(str(letter_ssp), stop_time=CASE.stop_time, step_size=H)
    ours = run_experiment(CASE).table
    ours_nominal = run_experiment(dataclasses.replace(CASE, unc=0.0)).table
    # fmpy.ssp's row at t holds the outputs after the step from t, i.e. at t + h.
    n = len(theirs)
    assert n == 500
    # Stateless components: the same numbers (t_on = 0.2 s, not the FMU's 25 s).
    for column in ("d_x", "d_phi"):
        np.testing.assert_allclose(theirs[f"disturbance.{column}"], ours[column][1:n + 1],
                                   rtol=0, atol=1e-12)
    for column in ("xd", "yd", "zd"):
        np.testing.assert_allclose(theirs[f"reference.{column}"], ours[column][1:n + 1],
                                   rtol=0, atol=1e-12)
    assert np.abs(theirs["disturbance.d_x"]).max() > 1.0
    # The loop: fmpy.ssp starts every connection at 0 (the controller's first
    # step sees no plant and no reference, the plant no thrust) where a Jacobi
    # master passes the start outputs, so it differs by that first step; the
    # plant's uncertainty (unc = 0.2, ignored before) moves it much further.
    for column in ("y", "z"):
        off = np.abs(theirs[f"plant.{column}"] - ours[column][1:n + 1]).max()
        unc_effect = np.abs(ours_nominal[column] - ours[column]).max()
        assert off < 0.01 and off < unc_effect / 5, (column, off, unc_effect)


def test_fmpy_ssp_and_libcosim_run_a_baked_string_parameter(figure8_ssp):
    """The trajectory's shape is a String: no importer sets it, every one runs it."""
    reference = make_reference("figure8", speed=1.5)
    theirs = simulate_ssp(str(figure8_ssp), stop_time=FIGURE8.stop_time, step_size=H)
    expected = np.array([reference.evaluate(t + H)[:2] for t in theirs["time"]])
    np.testing.assert_allclose(np.column_stack([theirs["reference.xd"], theirs["reference.yd"]]),
                               expected, rtol=0, atol=1e-12)
    cosim = run_ssp(figure8_ssp, FIGURE8.stop_time, H, H)
    assert cosim.status == "ok"
    ours = run_experiment(FIGURE8).table
    np.testing.assert_allclose(cosim.table["xd"], ours["xd"][1:], rtol=0, atol=1e-11)
    np.testing.assert_allclose(cosim.table["y"], ours["y"][1:], rtol=0, atol=1e-10)
