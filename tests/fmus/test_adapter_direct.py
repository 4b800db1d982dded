"""The adapter's direct path (harness/fmus/adapter/direct.c) serves step mode's Float64 gets,
sets and doSteps itself, and answers exactly as pythonfmu's path does."""

from __future__ import annotations

import math
import sys

import pytest

from harness.fmus.driver import FMICallException, Fmu
from harness.fmus.versions import BASE_MODULE, FMI2, FMI3, bundle_names
from mrise_fmu import interface
from tests.helpers.fmu_fixtures import built_fmus, built_fmus3, checked, unpacked

pytestmark = pytest.mark.slow  # runs FMUs

__all__ = ["built_fmus", "built_fmus3", "checked", "unpacked"]

# The slave's methods pythonfmu's library calls by name on the way the direct path bypasses.
SLAVE_CALLS = {FMI2: ("get_real", "set_real", "do_step"),
               FMI3: ("get_float64", "set_float64", "do_step")}


class _NoHandoff(dict):
    """An ADAPTER_HANDOFF that keeps nothing: the slaves made meanwhile take pythonfmu's path."""

    def __setitem__(self, key, value) -> None:
        pass


def _drive(fmu: Fmu, steps: int, in_step_mode: list[bool]) -> tuple[list, list, list]:
    """The plant from rest under varying inputs, the last one NaN (refused; after it the
    instance has left step mode, and ``in_step_mode`` says so): each step's outputs, each
    call's outcome, the messages logged."""
    outcomes, rows = [], []
    fmu.initialize(inputs=[25.0] + [0.1] * 9)
    in_step_mode[0] = True
    for k in range(steps):
        inputs = [25.0 + math.sin(0.3 * k)] + [0.1 * math.cos(0.2 * k + j) for j in range(9)]
        if k == steps - 1:
            inputs[3] = math.nan
            in_step_mode[0] = False
        fmu.set_inputs(inputs)
        try:
            fmu.step(k * 1e-3, 1e-3)
            outcomes.append("ok")
        except FMICallException as exc:
            outcomes.append(str(exc))
        rows.append(fmu.outputs())
    prefix = f"{fmu.fmu.instanceName}: "  # fmpy's, before each message
    return rows, outcomes, [m.removeprefix(prefix) for _, m in fmu.log]


@pytest.mark.parametrize("fmi", [FMI2, FMI3], ids=["fmi2", "fmi3"])
def test_the_direct_path_serves_step_mode_and_answers_as_pythonfmu(fmi, checked, monkeypatch):
    """Two instances of the plant side by side, one on the direct path and one whose slave was
    never handed over (made while the hand-over kept nothing, by a reset): the same outputs to
    the bit at every step, the same answers (a NaN input refused alike), the same messages;
    the slave's own get_real, set_real and do_step are called by name only on pythonfmu's
    path, and only there once in step mode."""
    name = "QuadrotorPlant"
    target = checked(name, fmi)
    direct = Fmu(target.folder, target.md, "direct")
    plain = Fmu(target.folder, target.md, "plain")
    base = sys.modules[bundle_names(interface.fmus()[name].script, fmi)[BASE_MODULE]]
    monkeypatch.setattr(base, "ADAPTER_HANDOFF", _NoHandoff())
    plain.fmu.reset()  # a new slave, not handed over
    monkeypatch.undo()

    in_step_mode = [False]
    calls: dict[str, list[str]] = {call: [] for call in SLAVE_CALLS[fmi]}

    def counting(call: str):
        original = getattr(base.CoreSlave, call)

        def counted(self, *args):
            if in_step_mode[0]:
                calls[call].append(self.instance_name)
            return original(self, *args)
        return counted

    try:
        # Counted only while the two run: a slave made at a free (the adapter pools its
        # instances, reset) must bind the class's own methods.
        with monkeypatch.context() as patch:
            for call in SLAVE_CALLS[fmi]:
                patch.setattr(base.CoreSlave, call, counting(call))
            seen_direct = _drive(direct, 30, in_step_mode)
            seen_plain = _drive(plain, 30, in_step_mode)
    finally:
        direct.free()
        plain.free()
    assert seen_direct == seen_plain
    rows, outcomes, messages = seen_direct
    assert outcomes[:-1] == ["ok"] * 29 and outcomes[-1] != "ok"
    assert any("not finite" in m for m in messages), messages
    assert rows[0] != rows[28]  # the plant moved: equal rows are no accident
    for call in SLAVE_CALLS[fmi]:
        assert "direct" not in calls[call], call
        assert "plain" in calls[call], call
