"""Our master over FMI 3.0 FMUs, and over a mix of 2.0 and 3.0: the letter's case bit for bit
as over the FMI 2.0 FMUs (the same slaves and kernels behind both)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from harness.cosim.experiment import ExperimentRunner, letter_system
from harness.cosim.fmi_api import FMI2_API, FMI3_API, api_of, contract_type
from harness.fmus import DEFAULT_DIR
from harness.fmus.cache import ensure_fmus
from harness.fmus.versions import FMI2, FMI3
from mrise_fmu.experiment import LETTER

# The letter's case (helix, unc 0.2, i = 10, tuned gains, MRISE) over 1.5 s with the
# disturbance switched on at 0.5 s, so that every FMU's outputs change.
CASE = LETTER.with_changes(t_on=0.5, stop_time=1.5)
STEP = 1e-3


def test_contract_types_and_apis() -> None:
    assert [contract_type(type("V", (), {"type": t})) for t in ("Float64", "Real", "Int32")] \
        == ["Real", "Real", "Integer"]
    assert api_of(type("M", (), {"fmiVersion": "3.0"})) is FMI3_API
    assert api_of(type("M", (), {"fmiVersion": "2.0"})) is FMI2_API
    with pytest.raises(ValueError, match="FMI 1.0"):
        api_of(type("M", (), {"fmiVersion": "1.0"}))
    assert FMI2_API.step_flags() == () and len(FMI3_API.step_flags()) == 4


def _run(system, fmi=FMI2):
    with ExperimentRunner(system, fmi=fmi) as runner:
        return runner.run(step=STEP)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["mrise", "rise"])
def test_letters_case_on_fmi3_fmus_is_bit_for_bit_the_fmi2_run(controller) -> None:
    system = letter_system(dataclasses.replace(CASE, controller=controller))
    fmi2, fmi3 = _run(system), _run(system, FMI3)
    assert fmi2.status == fmi3.status == "ok", (fmi2.message, fmi3.message)
    assert fmi3.table.dtype.names == fmi2.table.dtype.names
    assert len(fmi3.table) == len(fmi2.table) > 100  # every output interval of 1.5 s
    for name in fmi2.table.dtype.names:
        np.testing.assert_array_equal(fmi3.table[name], fmi2.table[name], err_msg=name)
    assert fmi3.metrics == fmi2.metrics
    assert np.ptp(fmi2.table["d_x"]) > 0  # the disturbance acted


@pytest.mark.slow
def test_a_mix_of_fmi2_and_fmi3_fmus_gives_the_same_numbers() -> None:
    """The plant and the disturbance as FMI 3.0, the controller and the reference as 2.0."""
    fmi2_dir, fmi3_dir = (FMI2.folder(DEFAULT_DIR), FMI3.folder(DEFAULT_DIR))
    ensure_fmus(DEFAULT_DIR), ensure_fmus(DEFAULT_DIR, FMI3)
    system = letter_system(CASE)
    fmi3_roles = {"plant", "disturbance"}
    mixed = dataclasses.replace(system, fmus=tuple(
        dataclasses.replace(f, source=str(((fmi3_dir if f.name in fmi3_roles else fmi2_dir)
                                           / f"{f.source}.fmu").resolve()))
        for f in system.fmus))
    reference, mix = _run(system), _run(mixed)
    with ExperimentRunner(mixed) as runner:
        versions = {s.name: s.api.version for s in runner.master.slaves.values()}
    assert versions == {f.name: "3.0" if f.name in fmi3_roles else "2.0" for f in system.fmus}
    assert mix.status == "ok", mix.message
    for name in reference.table.dtype.names:
        np.testing.assert_array_equal(mix.table[name], reference.table[name], err_msg=name)


@pytest.mark.slow
def test_the_letters_full_case_is_bit_for_bit_the_same_on_both_versions() -> None:
    """What `make demo` runs (`mrise run --compare`: MRISE and RISE, the default 50 s horizon
    at the default 0.25 ms step), over the FMI 3.0 FMUs and over the FMI 2.0 FMUs."""
    for controller in ("mrise", "rise"):
        system = letter_system(LETTER.with_changes(controller=controller))
        assert (system.experiment.stop, system.experiment.step) == (LETTER.stop_time,
                                                                    LETTER.step)
        with ExperimentRunner(system) as runner:
            fmi2 = runner.run()
        with ExperimentRunner(system, fmi=FMI3) as runner:
            fmi3 = runner.run()
        assert fmi2.status == fmi3.status == "ok", (fmi2.message, fmi3.message)
        assert fmi2.table["time"][-1] == pytest.approx(LETTER.stop_time)
        assert fmi3.table.dtype.names == fmi2.table.dtype.names
        for name in fmi2.table.dtype.names:
            np.testing.assert_array_equal(fmi3.table[name], fmi2.table[name],
                                          err_msg=f"{controller}: {name}")
        assert fmi3.metrics == fmi2.metrics
