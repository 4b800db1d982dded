"""TrajectoryGenerator FMU: X1d, psi_d and derivatives (eq. 46 and others), stateless.

Outputs are the reference at the start time after initialisation and at t + h
after do_step(t, h).
"""

from __future__ import annotations

from typing import Any

from mrise_slave_base import CoreSlave, pin_module_globals

from mrise_fmu.references import make_reference

pin_module_globals(globals())  # works around pythonfmu 0.7.0, see mrise_slave_base


class TrajectoryGenerator(CoreSlave):
    component_name = "TrajectoryGenerator"

    def build_core(self, p: dict[str, Any]) -> Any:
        return make_reference(p["trajectory"], speed=p["speed"], radius=p["radius"],
                              climb_rate=p["climb_rate"],
                              target=(p["x_target"], p["y_target"], p["z_target"]))

    def initial_outputs(self) -> tuple[float, ...]:
        return self._core.evaluate(self._start_time)

    def step_core(self, t: float, h: float, inputs: list[float]) -> tuple[float, ...]:
        return self._core.evaluate(t + h)
