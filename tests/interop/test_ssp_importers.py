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

from harness.cosim.experiment import LetterCase, letter_system, run_experiment
from harness.cosim.wiring import resolve
from harness.interop.libcosim_run import run_ssp
from harness.interop.ssp import write_ssp
from mrise_fmu.references import make_reference

pytestmark = pytest.mark.slow  # builds or runs FMUs

H = 0.001
CASE = LetterCase(stop_time=0.5, step=H, output_interval=H, algorithm="jacobi", t_on=0.05)
FIGURE8 = dataclasses.replace(CASE, trajectory="figure8", speed=1.5)


def _archive(case: LetterCase, folder) -> object:
    from harness.cosim.experiment import DEFAULT_FMU_DIR
    from harness.fmus.cache import ensure_fmus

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


# fmpy.ssp starts every connection at 0: the controller's first step sees no plant and
# no reference, its second the helix 4 m away. The sampled-data laws act proportionally
# on a change of the measured error (their linear term is integrated exactly), so that
# jump is a thrust kick and the vehicle flips at t = 0.109 s (at 1 ms). A Jacobi master
# (ours, libcosim, ecos) passes the start outputs and runs the loop; fmpy.ssp's runs are
# compared here before the flip, on what does not depend on that first step.
FMPY_SSP_STOP = 0.1


def test_fmpy_ssp_runs_the_archive_with_its_values(letter_ssp):
    theirs = simulate_ssp(str(letter_ssp), stop_time=FMPY_SSP_STOP, step_size=H)
    ours = run_experiment(CASE).table
    # fmpy.ssp's row at t holds the outputs after the step from t, i.e. at t + h.
    n = len(theirs)
    assert n == round(FMPY_SSP_STOP / H)
    # Stateless components: the same numbers (t_on from the archive, not the FMU's 25 s).
    for column in ("d_x", "d_phi"):
        np.testing.assert_allclose(theirs[f"disturbance.{column}"], ours[column][1:n + 1],
                                   rtol=0, atol=1e-12)
    for column in ("xd", "yd", "zd"):
        np.testing.assert_allclose(theirs[f"reference.{column}"], ours[column][1:n + 1],
                                   rtol=0, atol=1e-12)
    assert np.abs(theirs["disturbance.d_x"]).max() > 0.9  # it is on (t_on = 0.05 s)


def test_fmpy_ssp_and_libcosim_run_a_baked_string_parameter(figure8_ssp):
    """The trajectory's shape is a String: no importer sets it, every one runs it."""
    reference = make_reference("figure8", speed=1.5)
    theirs = simulate_ssp(str(figure8_ssp), stop_time=FMPY_SSP_STOP, step_size=H)
    expected = np.array([reference.evaluate(t + H)[:2] for t in theirs["time"]])
    np.testing.assert_allclose(np.column_stack([theirs["reference.xd"], theirs["reference.yd"]]),
                               expected, rtol=0, atol=1e-12)
    cosim = run_ssp(figure8_ssp, FIGURE8.stop_time, H, H)
    assert cosim.status == "ok"
    ours = run_experiment(FIGURE8).table
    np.testing.assert_allclose(cosim.table["xd"], ours["xd"][1:], rtol=0, atol=1e-11)
    np.testing.assert_allclose(cosim.table["y"], ours["y"][1:], rtol=0, atol=1e-10)
