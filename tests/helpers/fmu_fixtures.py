"""Built FMUs for the contract tests: one build per session, a small fmpy driver.

Import the fixtures into a test module
(``from tests.helpers.fmu_fixtures import built_fmus``).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)

from harness.fmus import DEFAULT_DIR
from harness.fmus.build import fmu_names
from harness.fmus.cache import ensure_fmus
from mrise_fmu import interface

NAMES = fmu_names()
WITH_INPUTS = [n for n in NAMES if interface.COMPONENTS[n].inputs]

__all__ = ["NAMES", "WITH_INPUTS", "FMICallException", "Fmu", "built_fmus", "unpacked"]


@pytest.fixture(scope="session")
def built_fmus() -> dict[str, Path]:
    """The FMUs, built once (reused across sessions while the sources are unchanged)."""
    return ensure_fmus(DEFAULT_DIR)


@pytest.fixture(scope="session")
def unpacked(built_fmus, tmp_path_factory) -> dict[str, tuple[Path, object]]:
    """Each FMU extracted once: name -> (folder, model description)."""
    root = tmp_path_factory.mktemp("unpacked")
    return {name: (Path(extract(str(path), str(root / name))),
                   read_model_description(str(path))) for name, path in built_fmus.items()}


class Fmu:
    """One instance of an extracted FMU, driven through fmpy, its log captured."""

    def __init__(self, folder: Path, md, instance_name: str = "instance") -> None:
        self.md = md
        self.component = interface.COMPONENTS[md.modelName]
        self.vars = {v.name: v for v in md.modelVariables}
        self.log: list[tuple[int, str]] = []
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder),
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self._callbacks = fmi2CallbackFunctions()
        # Kept on self: ctypes callbacks must outlive the instance.
        self._logger = fmi2CallbackLoggerTYPE(self._on_log)
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu.instantiate(loggingOn=True, callbacks=self._callbacks)

    def _on_log(self, env, name, status, category, message) -> None:
        self.log.append((int(status), ctypes.string_at(message).decode()
                         if isinstance(message, int) else message.decode()))

    def messages(self, min_status: int = 3) -> str:
        return "\n".join(m for s, m in self.log if s >= min_status)

    # values -------------------------------------------------------------------

    def set(self, values: dict[str, float | int | str]) -> None:
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [float(value)])
            elif v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [int(value)])
            else:
                self.fmu.setString([v.valueReference], [str(value)])

    def get(self, names) -> list[float]:
        return self.fmu.getReal([self.vars[n].valueReference for n in names])

    def outputs(self) -> list[float]:
        return self.get([p.name for p in self.component.outputs])

    def set_inputs(self, values) -> None:
        names = [p.name for p in self.component.inputs]
        self.fmu.setReal([self.vars[n].valueReference for n in names], [float(v) for v in values])

    # life cycle -----------------------------------------------------------------

    def initialize(self, parameters: dict | None = None, inputs=None, start: float = 0.0) -> None:
        self.fmu.setupExperiment(startTime=start)
        self.fmu.enterInitializationMode()
        if parameters:
            self.set(parameters)
        if inputs is not None:
            self.set_inputs(inputs)
        self.fmu.exitInitializationMode()

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def free(self) -> None:
        self.fmu.freeInstance()
