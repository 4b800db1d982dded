"""TrajectoryGenerator FMU: X1d, psi_d and derivatives (eq. 46 and others), stateless.

Outputs are the reference at the start time after initialisation and at t + h
after do_step(t, h).
"""

from __future__ import annotations

import typing

import mrise_slave_base as base

from mrise_fmu import components

# Module imports only, no class names: pythonfmu 0.7.0 re-runs this script at
# every fmi2Instantiate and leaks a little for each class it finds in it
# (see mrise_slave_base.first_definition).
base.pin_module_globals(globals())  # works around pythonfmu 0.7.0, see mrise_slave_base


class TrajectoryGenerator(base.CoreSlave):
    component_name = "TrajectoryGenerator"

    def build_core(self, p: dict[str, typing.Any]) -> typing.Any:
        return components.build_reference(p)

    def initial_outputs(self) -> tuple[float, ...]:
        return self._core.evaluate(self._start_time)

    def step_core(self, t: float, h: float, inputs: list[float]) -> tuple[float, ...]:
        return self._core.evaluate(t + h)


TrajectoryGenerator = base.first_definition(globals(), TrajectoryGenerator)  # see mrise_slave_base
