"""`mrise ssp`'s archive runs the same experiment in importers that ignore .ssv files.

fmpy.ssp and fmu-manipulation-toolbox's container apply no parameter file (and
fmpy.ssp cannot set a String): the archive's FMU copies carry the values as
their start values (harness.interop.fmu_copy). Each importer's whole run is
compared, signal by signal, with our master run the way that importer runs
the loop.
"""

from __future__ import annotations

import dataclasses
import json
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.ssp.simulation import simulate_ssp

from harness.cosim.experiment import letter_system, run_experiment
from harness.cosim.wiring import resolve
from harness.interop import container_run
from harness.interop.libcosim_run import run_ssp
from harness.interop.ssp import write_ssp
from mrise_fmu.experiment import LETTER, Experiment
from mrise_fmu.references import make_reference

pytestmark = pytest.mark.slow  # builds or runs FMUs

H = 0.001
# The letter's case (unc = 0.2), the disturbance switched on inside the horizon.
CASE = LETTER.with_changes(
    stop_time=0.5, step=H, output_interval=H, algorithm="jacobi", t_on=0.05)
FIGURE8 = dataclasses.replace(CASE, trajectory="figure8", speed=1.5)  # a String parameter


def _archive(case: Experiment, folder) -> object:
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


def _scale(values: np.ndarray) -> float:
    return max(1.0, float(np.abs(values).max()))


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


# fmpy.ssp 0.3.32's master starts every connection at 0 and steps every component
# with the connections of the previous step: our Jacobi master with
# connections_start = "zero". It adds the step to the time (t += h); the FMUs
# continue from the time they are given, so only round-off separates its grid from
# ours (t0 + n*h). The loop flips: the controller's second sample sees the helix 4 m
# away, and the plant refuses the step in which roll or pitch reaches pi/2.
@pytest.mark.parametrize("name, case", [("letter_ssp", CASE), ("figure8_ssp", FIGURE8)])
def test_fmpy_ssp_is_our_jacobi_master_with_zero_started_connections(name, case, request, capfd):
    ssp = request.getfixturevalue(name)
    ours = run_experiment(dataclasses.replace(case, connections_start="zero"))
    assert ours.status == "diverged" and ours.diverged_at == pytest.approx(0.106, abs=H / 2)
    # fmpy.ssp up to the last communication point before the flip. Its row at t holds the
    # connectors after the step from t, i.e. at t + h.
    last = ours.diverged_at - H
    theirs = simulate_ssp(str(ssp), stop_time=last, step_size=H)
    n = len(theirs)
    assert n == round(last / H) == len(ours.table) - 1
    # Every connector of every component (inputs hold their source's value).
    connectors = theirs.dtype.names[1:]
    assert len(connectors) == 2 * (18 + 4 + 12 + 6)
    for column in connectors:
        a, b = ours.table[column.split(".", 1)[1]][1:n + 1], theirs[column]
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * _scale(a), err_msg=column)
    assert np.abs(theirs["disturbance.d_x"]).max() > 0.9  # on from the archive's t_on = 0.05 s
    # The whole run: fmpy.ssp stops in the same step, the plant logging the same state.
    capfd.readouterr()
    with pytest.raises(FMICallException, match="discard"):
        simulate_ssp(str(ssp), stop_time=case.stop_time, step_size=H)
    plant_message = ours.message.split(": ", 1)[1]  # after "plant failed in the step ...: "
    assert plant_message.startswith("QuadrotorPlant: stopped: t = 0.106 s")
    assert plant_message in "".join(capfd.readouterr())


def test_fmpy_ssp_and_libcosim_run_a_baked_string_parameter(figure8_ssp):
    """The trajectory's shape is a String: no importer sets it, every one runs it."""
    reference = make_reference("figure8", speed=1.5)
    theirs = simulate_ssp(str(figure8_ssp), stop_time=0.1, step_size=H)
    expected = np.array([reference.evaluate(t + H)[:2] for t in theirs["time"]])
    np.testing.assert_allclose(np.column_stack([theirs["reference.xd"], theirs["reference.yd"]]),
                               expected, rtol=0, atol=1e-12)
    cosim = run_ssp(figure8_ssp, FIGURE8.stop_time, H, H)
    assert cosim.status == "ok"
    ours = run_experiment(FIGURE8).table
    np.testing.assert_allclose(cosim.table["xd"], ours["xd"][1:], rtol=0, atol=1e-11)
    np.testing.assert_allclose(cosim.table["y"], ours["y"][1:], rtol=0, atol=1e-10)


# fmu-manipulation-toolbox's container: parallel (its default) is Jacobi, sequential is
# Gauss-Seidel in the SSD's order, which is our master's (harness.interop.container_run).
@pytest.mark.parametrize("sequential, algorithm", [(False, "jacobi"), (True, "gauss-seidel")])
def test_the_container_runs_the_archive_like_our_master(letter_ssp, tmp_path, sequential,
                                                        algorithm):
    reason = container_run.missing_requirement()
    if reason is not None:
        pytest.skip(reason)
    container = container_run.build_container(letter_ssp, tmp_path, H, sequential=sequential)
    theirs = container_run.run_container(container, CASE.stop_time, H)
    ours = run_experiment(dataclasses.replace(CASE, algorithm=algorithm))
    assert ours.status == "ok"
    assert len(theirs) == len(ours.table) == 501
    np.testing.assert_array_equal(theirs["time"], ours.table["time"])
    # Every Real output of plant, controller, reference and disturbance, bit for bit.
    compared = theirs.dtype.names[1:]
    assert len(compared) == 18 + 5 + 11 + 12 + 6
    for name in compared:
        np.testing.assert_array_equal(theirs[name], ours.table[name], err_msg=name)
    assert np.abs(theirs["d_x"]).max() > 0.9  # the archive's t_on, not the FMU's 25 s
