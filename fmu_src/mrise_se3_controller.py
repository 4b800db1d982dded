"""SE3Controller FMU: geometric tracking control on SE(3) (Lee, Leok, McClamroch 2010).

Same inputs and outputs as the other controllers; the gains default to
SE3Gains.from_cascade of the tuned preset (mrise_fmu.controllers.se3).
"""

from __future__ import annotations

from typing import Any

from mrise_slave_base import ControllerSlave, pin_module_globals

from mrise_fmu import interface
from mrise_fmu.controllers import SE3Gains, make_controller
from mrise_fmu.params import QuadrotorParams

pin_module_globals(globals())  # works around pythonfmu 0.7.0, see mrise_slave_base


class SE3Controller(ControllerSlave):
    component_name = "SE3Controller"
    law = "se3"
    _GAIN_NAMES = tuple(p.name for p in interface.SE3_GAIN_PARAMETERS)

    def build_core(self, p: dict[str, Any]) -> Any:
        gains = SE3Gains(**{k: p[k] for k in self._GAIN_NAMES})
        nominal = QuadrotorParams.from_mapping({b.name: p[b.name]
                                                for b in interface.NOMINAL_BODY})
        return make_controller(self.law, gains, nominal)
