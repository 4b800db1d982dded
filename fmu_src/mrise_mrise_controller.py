"""MriseController FMU: the modified RISE position and attitude laws, eq. (16) and (31).

Defaults are the tuned gains; set the gain parameters to the ``paper`` preset
(mrise_fmu.controllers.gains.PAPER) to run the letter's published set.
"""

from __future__ import annotations

from mrise_slave_base import ControllerSlave, pin_module_globals

pin_module_globals(globals())  # works around pythonfmu 0.7.0, see mrise_slave_base


class MriseController(ControllerSlave):
    component_name = "MriseController"
    law = "mrise"
