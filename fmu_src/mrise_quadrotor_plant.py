"""QuadrotorPlant FMU: eq. (1)-(2) of the MRISE letter, RK4 with inputs held over the step.

Parameters are the nominal Table I values; the true plant is nominal*(1+unc).
After initialisation the outputs are the start state with the accelerations
of eq. (1)-(2) for the inputs set then (held over the first step); after
do_step(t, h) they are the state at t + h.
"""

from __future__ import annotations

from typing import Any

from mrise_slave_base import CoreSlave, pin_module_globals

from mrise_fmu.dynamics import QuadrotorDynamics
from mrise_fmu.params import QuadrotorParams

pin_module_globals(globals())  # works around pythonfmu 0.7.0, see mrise_slave_base


class QuadrotorPlant(CoreSlave):
    component_name = "QuadrotorPlant"

    def build_core(self, p: dict[str, Any]) -> QuadrotorDynamics:
        nominal = QuadrotorParams.from_mapping({k: p[k] for k in QuadrotorParams.FLAT_NAMES})
        plant = QuadrotorDynamics(nominal.with_uncertainty(p["unc"]), substeps=p["substeps"],
                                  initial=(p["x_0"], p["y_0"], p["z_0"], p["psi_0"]))
        plant.time = self._start_time  # so that a DomainError reports the simulation time
        return plant

    def initial_outputs(self) -> tuple[float, ...]:
        inputs = self._values[self._in]
        self._core.hold(inputs[:4], inputs[4:])
        return self._core.outputs()

    def step_core(self, t: float, h: float, inputs: list[float]) -> tuple[float, ...]:
        self._core.step(h, inputs[:4], inputs[4:])  # (U1, U2_*), (d_*) in contract order
        return self._core.outputs()
