"""RiseController FMU: the traditional RISE baseline (Xian et al. 2004), same gains as MRISE."""

from __future__ import annotations

import mrise_slave_base as base

# Module imports only, no class names: pythonfmu 0.7.0 re-runs this script at
# every fmi2Instantiate and leaks a little for each class it finds in it
# (see mrise_slave_base.first_definition).
base.pin_module_globals(globals())  # works around pythonfmu 0.7.0, see mrise_slave_base


class RiseController(base.ControllerSlave):
    component_name = "RiseController"
    law = "rise"


RiseController = base.first_definition(globals(), RiseController)  # see mrise_slave_base
