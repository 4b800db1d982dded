"""The C++ host ecos runs the closed loop from `mrise ssp`'s archive like our Jacobi master,
with the FMI 2.0 FMUs and with their FMI 3.0 twins (`mrise ssp --fmi 3`; ecos 0.7.2 loads
FMI 3.0 Co-Simulation FMUs through fmi4c)."""

from __future__ import annotations

import zipfile
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from harness.cosim.experiment import letter_system, run_experiment
from harness.cosim.wiring import default_locator, resolve
from harness.fmus.versions import FMI2, FMI3
from harness.interop import ecos_run
from harness.interop.ssp import PARAMETER_SET, write_ssp
from mrise_fmu.experiment import LETTER

pytestmark = pytest.mark.slow  # builds or runs FMUs

# Every step recorded, so each of ecos's rows has its counterpart; the
# disturbance switched on inside the horizon so that its parameters matter.
STEP = 0.001
CASE = LETTER.with_changes(
    stop_time=0.5, step=STEP, output_interval=STEP, algorithm="jacobi", t_on=0.2)
# ecos's CSV prints reals with printf "%f" (six decimals): half its last digit,
# plus room for our own round-off on values up to ~1e2.
PRINTED = 5e-7


@pytest.fixture(scope="module", params=[FMI2, FMI3], ids=["fmi2", "fmi3"])
def letter_ssp(request, tmp_path_factory):
    from harness.cosim.experiment import DEFAULT_FMU_DIR
    from harness.fmus.cache import ensure_fmus

    fmi = request.param
    ensure_fmus(DEFAULT_FMU_DIR, fmi)
    wiring = resolve(letter_system(CASE), default_locator(fmi.folder(DEFAULT_FMU_DIR)))
    return write_ssp(wiring, tmp_path_factory.mktemp("ssp") / "letter.ssp")


def test_all_parameter_files_form_one_parameter_set(letter_ssp):
    """ecos applies one named set to every component, so all .ssv files share that name."""
    with zipfile.ZipFile(letter_ssp) as z:
        ssv = [n for n in z.namelist() if n.endswith(".ssv")]
        names = {ET.fromstring(z.read(n)).get("name") for n in ssv}
    assert len(ssv) == 4 and names == {PARAMETER_SET}


def test_ecos_runs_the_closed_loop_ssp_like_our_jacobi_master(letter_ssp, tmp_path):
    """Either archive against our master over the FMI 2.0 FMUs: the FMI 3.0 twins give the
    same numbers."""
    reason = ecos_run.missing_requirement()
    if reason is not None:
        pytest.skip(reason)
    theirs = ecos_run.run_ssp(letter_ssp, CASE.stop_time, STEP, workdir=tmp_path)
    assert theirs.status == "ok", theirs.message
    ours = run_experiment(CASE)
    assert ours.status == "ok"

    # Unlike libcosim, ecos records the initialised state at t0: no row offset.
    assert len(theirs.table) == len(ours.table) == 501
    np.testing.assert_allclose(theirs.table["time"], ours.table["time"], rtol=0, atol=1e-12)
    compared = [n for n in theirs.table.dtype.names if n != "time"]
    # Every Real output of plant, controller, reference and disturbance.
    # (the plant: its 18 states and 5 rotor outputs)
    assert len(compared) == 18 + 5 + 11 + 12 + 6 and set(compared) <= set(ours.table.dtype.names)
    for name in compared:
        a, b = ours.table[name], theirs.table[name]
        scale = max(1.0, float(np.abs(a).max()))
        np.testing.assert_allclose(b, a, rtol=0, atol=PRINTED + 1e-12 * scale, err_msg=name)
        # Tighter still: ecos printed exactly what our value prints as. Only a
        # value within round-off (~1e-16) of a rounding boundary could differ.
        assert [f"{v:f}" for v in b] == [f"{v:f}" for v in a], name

    # The parameter set was applied: the disturbance starts at t_on = 0.2 s,
    # not at the FMU's default 25 s, and the hover command heads the table.
    on = theirs.table["time"] > 0.2 - STEP / 2
    d_x = theirs.table["d_x"]
    assert np.all(d_x[~on] == 0.0) and np.abs(d_x[on]).min() > 1.0  # magnitude * sin(t)
    assert theirs.table["U1"][0] == pytest.approx(2.0 * 9.81, abs=PRINTED)
    assert abs(theirs.table["y"][-1] - theirs.table["y"][0]) > 0.01  # the loop is closed
