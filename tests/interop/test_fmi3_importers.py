"""`mrise ssp --fmi 3`'s archive in the SSP importers of docs/HOSTS.md, as far as each runs
FMI 3.0 (ecos: tests/interop/test_ecos.py).

fmu-manipulation-toolbox's container embeds FMI 3.0 FMUs (behind an FMI 2.0 or an FMI 3.0
interface) and gives our master's numbers over the FMI 2.0 FMUs bit for bit. fmpy.ssp
(0.3.32) and libcosim (libcosimpy 0.0.6) do not run FMI 3.0 FMUs: the tests below hold what
they do instead, which docs/HOSTS.md states.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from harness.cosim.experiment import DEFAULT_FMU_DIR, letter_system, run_experiment
from harness.cosim.wiring import default_locator, resolve
from harness.fmus.cache import ensure_fmus
from harness.fmus.versions import FMI3
from harness.interop import container_run
from harness.interop.ssp import write_ssp
from mrise_fmu.experiment import LETTER

pytestmark = pytest.mark.slow  # builds or runs FMUs

H = 0.001
# The case of tests/interop/test_ssp_importers.py: the letter's, the disturbance from 0.05 s.
CASE = LETTER.with_changes(stop_time=0.5, step=H, output_interval=H, algorithm="jacobi",
                           t_on=0.05)


@pytest.fixture(scope="module")
def letter_ssp3(tmp_path_factory):
    ensure_fmus(DEFAULT_FMU_DIR, FMI3)
    wiring = resolve(letter_system(CASE), default_locator(FMI3.folder(DEFAULT_FMU_DIR)))
    return write_ssp(wiring, tmp_path_factory.mktemp("ssp3") / "letter3.ssp")


@pytest.mark.parametrize("sequential, algorithm, interface", [
    (False, "jacobi", 3), (True, "gauss-seidel", 3), (False, "jacobi", 2)])
def test_the_container_runs_the_fmi3_archive_like_our_master_over_fmi2(
        letter_ssp3, tmp_path, sequential, algorithm, interface):
    reason = container_run.missing_requirement()
    if reason is not None:
        pytest.skip(reason)
    container = container_run.build_container(letter_ssp3, tmp_path, H, sequential=sequential,
                                              fmi_version=interface)
    from fmpy import read_model_description

    assert read_model_description(str(container.path)).fmiVersion == f"{interface}.0"
    theirs = container_run.run_container(container, CASE.stop_time, H)
    ours = run_experiment(dataclasses.replace(CASE, algorithm=algorithm))  # FMI 2.0 FMUs
    assert ours.status == "ok"
    assert len(theirs) == len(ours.table) == 501
    compared = theirs.dtype.names[1:]
    assert len(compared) == 18 + 5 + 11 + 12 + 6  # every Real output of the four FMUs
    for name in ("time", *compared):
        np.testing.assert_array_equal(theirs[name], ours.table[name], err_msg=name)
    assert np.abs(theirs["d_x"]).max() > 0.9  # the archive's t_on, not the FMU's 25 s


def test_fmpy_ssp_loads_every_fmu_as_fmi2(letter_ssp3):
    """fmpy.ssp's instantiate_fmu makes an FMU2Slave of every FMU that is not FMI 1.0, which
    looks for FMI 2.0's binaries/linux64 folder."""
    from fmpy.ssp.simulation import simulate_ssp

    with pytest.raises(Exception, match=r"Cannot find shared library .*binaries/linux64/"):
        simulate_ssp(str(letter_ssp3), stop_time=0.01, step_size=H)


_LIBCOSIM = """
import sys
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimSlave import CosimLocalSlave
execution = CosimExecution.from_step_size(step_size=1_000_000)
slave = CosimLocalSlave(fmu_path=sys.argv[1], instance_name="reference")
print("added", execution.add_local_slave(local_slave=slave), flush=True)
"""


@pytest.mark.parametrize("fmi", ["2", "3"])
def test_libcosim_adds_an_fmi2_fmu_and_dies_on_its_fmi3_twin(fmi):
    """libcosimpy 0.0.6's libcosim knows FMI 1.0 and 2.0 only; adding an FMI 3.0 FMU ends the
    process with a segmentation fault (so it runs in a child process here)."""
    pytest.importorskip("libcosimpy")
    from harness.fmus.versions import version

    fmu = ensure_fmus(DEFAULT_FMU_DIR, version(fmi))["TrajectoryGenerator"]
    done = subprocess.run([sys.executable, "-c", _LIBCOSIM, str(fmu)], capture_output=True,
                          text=True, timeout=300)
    if fmi == "2":
        assert done.returncode == 0 and "added 0" in done.stdout, done.stderr[-2000:]
    else:
        assert done.returncode == -11 and "added" not in done.stdout, done.returncode
