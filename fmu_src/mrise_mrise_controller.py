"""MriseController FMU: the modified RISE position and attitude laws, eq. (16) and (31).

Defaults are the tuned gains; set the gain parameters to the ``paper`` preset
(mrise_fmu.controllers.gains.PAPER) to run the letter's published set.
"""

from __future__ import annotations

import mrise_slave_base as base

# Module imports only, no class names: pythonfmu 0.7.0 re-runs this script at
# every fmi2Instantiate and leaks a little for each class it finds in it
# (see mrise_slave_base.first_definition).
base.pin_module_globals(globals())  # works around pythonfmu 0.7.0, see mrise_slave_base


class MriseController(base.ControllerSlave):
    component_name = "MriseController"
    law = "mrise"


MriseController = base.first_definition(globals(), MriseController)  # see mrise_slave_base
