"""DisturbanceGenerator FMU: d_Lambda, d_Gamma of Section V (or a step, or none), stateless.

Outputs are the disturbance at the start time after initialisation and at
t + h after do_step(t, h).
"""

from __future__ import annotations

from typing import Any

from mrise_slave_base import CoreSlave, pin_module_globals

from mrise_fmu.disturbances import make_disturbance

pin_module_globals(globals())  # works around pythonfmu 0.7.0, see mrise_slave_base


class DisturbanceGenerator(CoreSlave):
    component_name = "DisturbanceGenerator"

    def build_core(self, p: dict[str, Any]) -> Any:
        return make_disturbance(p["kind"], magnitude=p["magnitude"], t_on=p["t_on"])

    def initial_outputs(self) -> tuple[float, ...]:
        return self._core.evaluate(self._start_time)

    def step_core(self, t: float, h: float, inputs: list[float]) -> tuple[float, ...]:
        return self._core.evaluate(t + h)
