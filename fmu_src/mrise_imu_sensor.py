"""ImuSensor FMU: the plant's outputs measured by a sampled, noisy, biased IMU.

Inputs are the plant's true outputs (named ``<output>_true``: an FMU's
variables need unique names), outputs the measured ones with the plant's
names, which the controllers read. The outputs are discrete: do_step(t, h)
reads the true values at t and sets the measurement held over [t, t+h] (a
sample is taken when one is due), so a controller stepping after the sensor
sees no extra delay. Before the first step the outputs are zero.
"""

from __future__ import annotations

from typing import Any

from mrise_slave_base import CoreSlave, pin_module_globals

from mrise_fmu.sensors import ImuParams
from mrise_fmu.sensors import ImuSensor as ImuCore

pin_module_globals(globals())  # works around pythonfmu 0.7.0, see mrise_slave_base


class ImuSensor(CoreSlave):
    component_name = "ImuSensor"

    def build_core(self, p: dict[str, Any]) -> ImuCore:
        return ImuCore(ImuParams.from_mapping(p))

    def initial_outputs(self) -> tuple[float, ...]:
        return self._core.initial_output()

    def step_core(self, t: float, h: float, inputs: list[float]) -> tuple[float, ...]:
        return self._core.update(t, h, inputs)
