"""One instance of an extracted FMU (FMI 2.0 or 3.0), driven through fmpy, its log captured.

What `mrise check` (harness.fmus.check) and the FMU tests drive FMUs with. The
calls are named in the contract's terms (``get("Real", vrs)``, ``enter_initialization``,
``get_state``) and mapped to the FMU's version: FMI 3.0's ``Float64`` is the contract's
``Real``, its ``Int32`` the ``Integer``, and ``fmi3EnterInitializationMode`` takes the start
time that FMI 2.0 gives ``fmi2SetupExperiment``.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any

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
from fmpy.fmi3 import FMU3Slave

from mrise_fmu import interface

__all__ = ["FMICallException", "Fmu", "TYPE_NAMES"]

# The contract's type -> the name in each version's get/set calls (fmpy's method suffix).
TYPE_NAMES = {"2.0": {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean",
                      "String": "String"},
              "3.0": {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean",
                      "String": "String"}}
CASTS = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


def _text(message: Any) -> str:
    return ctypes.string_at(message).decode() if isinstance(message, int) else message.decode()


class Fmu:
    """One instance of an extracted FMU of this project (its model is in the contract)."""

    def __init__(self, folder: Path, md, instance_name: str = "instance") -> None:
        self.md = md
        self.version = md.fmiVersion
        self.component = interface.COMPONENTS[md.modelName]
        self.vars = {v.name: v for v in md.modelVariables}
        self.types = {p.name: p.type for p in self.component.ports}
        self.log: list[tuple[int, str]] = []
        slave = FMU2Slave if self.version == "2.0" else FMU3Slave
        self.fmu = slave(guid=md.guid, unzipDirectory=str(folder),
                         modelIdentifier=md.coSimulation.modelIdentifier,
                         instanceName=instance_name)
        if self.version == "2.0":
            self._callbacks = fmi2CallbackFunctions()
            # Kept on self: ctypes callbacks must outlive the instance.
            self._logger = fmi2CallbackLoggerTYPE(self._on_log)
            self._callbacks.logger = self._logger
            self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self.fmu.instantiate(loggingOn=True, callbacks=self._callbacks)
        else:  # fmpy keeps the FMI 3.0 logger on the slave
            self.fmu.instantiate(loggingOn=True, logMessage=self._on_log3)

    def _on_log(self, env, name, status, category, message) -> None:
        self.log.append((int(status), _text(message)))

    def _on_log3(self, env, status, category, message) -> None:
        self._on_log(env, None, status, category, message)

    def messages(self, min_status: int = 3) -> str:
        return "\n".join(m for s, m in self.log if s >= min_status)

    # values -------------------------------------------------------------------

    def call(self, verb: str, type_: str) -> str:
        """The C function of ``verb`` ("Get", "Set") for the contract's ``type_``: fmi2SetReal,
        fmi3SetFloat64."""
        return f"fmi{self.version[0]}{verb}{TYPE_NAMES[self.version][type_]}"

    def get_values(self, type_: str, vrs: list[int]) -> list[Any]:
        """fmi2Get<type_> / fmi3Get<its FMI 3.0 name> of ``vrs`` (contract type names)."""
        return getattr(self.fmu, "get" + TYPE_NAMES[self.version][type_])(vrs)

    def set_values(self, type_: str, vrs: list[int], values: list[Any]) -> None:
        getattr(self.fmu, "set" + TYPE_NAMES[self.version][type_])(vrs, values)

    def set(self, values: dict[str, float | int | str]) -> None:
        for name, value in values.items():
            type_ = self.types[name]
            self.set_values(type_, [self.vars[name].valueReference], [CASTS[type_](value)])

    def get(self, names) -> list[float]:
        return self.get_values("Real", [self.vars[n].valueReference for n in names])

    def outputs(self) -> list[float]:
        return self.get([p.name for p in self.component.outputs])

    def set_inputs(self, values) -> None:
        names = [p.name for p in self.component.inputs]
        self.set_values("Real", [self.vars[n].valueReference for n in names],
                        [float(v) for v in values])

    # life cycle -----------------------------------------------------------------

    def enter_initialization(self, start: float = 0.0) -> None:
        if self.version == "2.0":
            self.fmu.setupExperiment(startTime=start)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=start)

    def exit_initialization(self) -> None:
        self.fmu.exitInitializationMode()

    def initialize(self, parameters: dict | None = None, inputs=None, start: float = 0.0) -> None:
        self.enter_initialization(start)
        if parameters:
            self.set(parameters)
        if inputs is not None:
            self.set_inputs(inputs)
        self.exit_initialization()

    def step(self, t: float, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def free(self) -> None:
        self.fmu.freeInstance()

    # FMU state (fmpy spells FMI 2.0's "FMUstate", FMI 3.0's "FMUState") ------------

    def _state_call(self, verb: str, *args: Any) -> Any:
        noun = "FMUstate" if self.version == "2.0" else "FMUState"
        return getattr(self.fmu, verb + noun)(*args)

    def get_state(self) -> Any:
        return self._state_call("get")

    def set_state(self, state: Any) -> None:
        self._state_call("set", state)

    def free_state(self, state: Any) -> None:
        self._state_call("free", state)

    def serialize_state(self, state: Any) -> bytes:
        return self._state_call("serialize", state)

    def deserialize_state(self, data: bytes) -> Any:
        return self._state_call("deSerialize" if self.version == "2.0" else "deserialize", data)
