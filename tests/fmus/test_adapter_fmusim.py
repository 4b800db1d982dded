"""fmusim, the reference importer, after a discarded step: its own end and an output file.

When a step returns fmi2Discard, fmusim asks fmi2GetRealStatus(fmi2LastSuccessfulTime) and
fmi2GetBooleanStatus(fmi2Terminated) (FMI2CSSimulation.c); the adapter once left the latter
unresolved and fmusim jumped to address 0 (SIGSEGV, no output). Both the ways a user meets
it are run on the plant, FMI 2.0 and 3.0, with a desktop tool's environment: a NaN in ``U1``
from ``--input-file``, and an input that makes the plant diverge (a roll torque that flips
it at 51 ms). A NaN at t = 0 is refused earlier, at initialisation. FMI 2.0: fmi2Terminated
is true after the discard, fmusim terminates the instance and exits 0. FMI 3.0: fmusim ends
its loop on the fmi3Discard and exits with that status (2). Either way the rows up to the
last completed step are written, and the FMU's logged reason is printed.
"""

from __future__ import annotations

import pytest

from harness.interop import fmusim_run
from mrise_fmu import interface
from tests.helpers.fmu_fixtures import built_fmus, built_fmus3, fmusim

pytestmark = pytest.mark.slow  # builds and runs FMUs

__all__ = ["built_fmus", "built_fmus3", "fmusim"]

H = 1e-3
INPUTS = [p.name for p in interface.QUADROTOR_PLANT.inputs]
HOVER = 2.0 * 9.81  # U1 that holds the nominal plant (m = 2 kg) at rest
# fmusim's exit status after the discard: FMI 2.0's loop terminates cleanly (fmi2Terminated),
# FMI 3.0's ends on the step's own status (FMI3CSSimulation.c: CALL(FMI3DoStep(...))).
EXIT = {"2": 0, "3": 2}



def _inputs(path, n: int, row) -> object:
    times = [k * H for k in range(n + 1)]
    return fmusim_run.write_inputs(path, INPUTS, times, [row(k) for k in range(n + 1)])


@pytest.mark.parametrize("v", ["2", "3"])
def test_a_nan_input_ends_fmusim_with_its_message_and_an_output_file(fmusim, built_fmus,
                                                                     built_fmus3, tmp_path, v):
    plant = (built_fmus if v == "2" else built_fmus3)["QuadrotorPlant"]
    nan_from = 10  # U1 is NaN in the input file from t = 10 ms: fmusim interpolates to NaN
    inputs = _inputs(tmp_path / "nan.csv", 20, lambda k: [
        HOVER if k < nan_from else float("nan")] + [0.0] * (len(INPUTS) - 1))
    result = fmusim_run.run(fmusim, plant, tmp_path, 20 * H, H, input_file=inputs)
    assert result.returncode == EXIT[v], result.log
    assert "input 'U1' is not finite (nan) at t = 0.009 s; step refused" in result.log
    assert result.table is not None, result.log
    assert result.table["time"][-1] == pytest.approx((nan_from - 1) * H, abs=1e-12)
    assert len(result.table) >= nan_from


@pytest.mark.parametrize("v", ["2", "3"])
def test_a_nan_input_at_the_start_is_refused_at_initialisation(fmusim, built_fmus, built_fmus3,
                                                               tmp_path, v):
    """A NaN in the input file's second row: fmusim's linear interpolation gives U1 = NaN at
    t = 0, set before fmi2ExitInitializationMode, which computes the first outputs from it.
    The FMU refuses to initialise, naming the input (Error: fmusim stops, exit 3), instead
    of answering NaN accelerations."""
    plant = (built_fmus if v == "2" else built_fmus3)["QuadrotorPlant"]
    inputs = _inputs(tmp_path / "nan.csv", 20, lambda k: [
        float("nan") if k == 1 else HOVER] + [0.0] * (len(INPUTS) - 1))
    result = fmusim_run.run(fmusim, plant, tmp_path, 20 * H, H, input_file=inputs)
    assert result.returncode == 3, result.log
    assert "initialisation failed: input 'U1' is not finite (nan); nothing initialised" in \
        result.log
    assert result.table is None or len(result.table) == 0, result.table


@pytest.mark.parametrize("v", ["2", "3"])
def test_a_diverging_input_ends_fmusim_with_its_message_and_an_output_file(fmusim, built_fmus,
                                                                           built_fmus3,
                                                                           tmp_path, v):
    plant = (built_fmus if v == "2" else built_fmus3)["QuadrotorPlant"]
    inputs = _inputs(tmp_path / "flip.csv", 200, lambda k: [HOVER, 500.0] +
                     [0.0] * (len(INPUTS) - 2))  # U2_phi = 500 N: a roll that flips it
    result = fmusim_run.run(fmusim, plant, tmp_path, 200 * H, H, input_file=inputs)
    assert result.returncode == EXIT[v], result.log
    assert "roll or pitch reached pi/2" in result.log and "(diverged)" in result.log
    assert result.table is not None, result.log
    assert 0.04 < result.table["time"][-1] < 0.06  # the last step before it flipped
    assert abs(result.table["phi"][-1]) > 1.0
