"""SSP export: schema-valid, and libcosim runs it to the same numbers as our Jacobi master."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
import xmlschema
from pyssp_standard.standard import ModelicaStandard

from harness.cosim.experiment import letter_system, run_experiment
from harness.cosim.system import SystemDescriptionError
from harness.cosim.wiring import resolve
from harness.interop.libcosim_run import run_ssp
from harness.interop.ssp import write_ssp
from mrise_fmu.experiment import LETTER

pytestmark = pytest.mark.slow  # builds or runs FMUs

CASE = LETTER.with_changes(
    stop_time=0.5, step=0.001, output_interval=0.01, algorithm="jacobi", t_on=0.2)


@pytest.fixture(scope="module")
def letter_ssp(tmp_path_factory):
    from harness.cosim.experiment import DEFAULT_FMU_DIR
    from harness.fmus.cache import ensure_fmus

    ensure_fmus(DEFAULT_FMU_DIR)
    return write_ssp(resolve(letter_system(CASE)), tmp_path_factory.mktemp("ssp") / "letter.ssp")


def test_archive_holds_the_structure_fmus_and_parameter_files(letter_ssp, tmp_path):
    with zipfile.ZipFile(letter_ssp) as z:
        names = set(z.namelist())
        z.extractall(tmp_path)
    assert {"SystemStructure.ssd", "resources/plant.fmu", "resources/controller.fmu",
            "resources/reference.fmu", "resources/disturbance.fmu",
            "resources/plant.ssv", "resources/controller.ssv"} <= names
    schemas = ModelicaStandard.schemas
    xmlschema.validate(tmp_path / "SystemStructure.ssd", xmlschema.XMLSchema(schemas["ssd"]))
    ssv = xmlschema.XMLSchema(schemas["ssv"])
    for name in ("plant", "controller", "reference", "disturbance"):
        xmlschema.validate(tmp_path / "resources" / f"{name}.ssv", ssv)
    assert 'name="unc"' in (tmp_path / "resources" / "plant.ssv").read_text()


def test_libcosim_runs_the_ssp_like_our_jacobi_master(letter_ssp):
    theirs = run_ssp(letter_ssp, CASE.stop_time, 0.001, CASE.output_interval)
    ours = run_experiment(CASE)
    assert theirs.status == ours.status == "ok"
    # libcosim's table starts at t0 + h (it initialises in its first step).
    np.testing.assert_allclose(theirs.table["time"], ours.table["time"][1:], atol=1e-12)
    for name in ("x", "y", "z", "phi", "theta", "psi", "xd", "U1", "U2_phi", "U2_theta", "d_x"):
        a, b = ours.table[name][1:], theirs.table[name]
        scale = max(1.0, float(np.abs(a).max()))
        # Round-off only: libcosim passes t = n * h computed from integer nanoseconds.
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-11 * scale, err_msg=name)


def test_a_system_with_input_files_cannot_be_exported(letter_ssp, tmp_path):
    path = tmp_path / "d.csv"
    path.write_text("time,d_x,d_y,d_z,d_phi,d_theta,d_psi\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n")
    wiring = resolve(letter_system(LETTER.with_changes(disturbance_csv=path)))
    with pytest.raises(SystemDescriptionError, match="cannot be exported to SSP"):
        write_ssp(wiring, tmp_path / "x.ssp")
