"""RiseController FMU: the traditional RISE baseline (Xian et al. 2004), same gains as MRISE."""

from __future__ import annotations

from mrise_slave_base import ControllerSlave, pin_module_globals

pin_module_globals(globals())  # works around pythonfmu 0.7.0, see mrise_slave_base


class RiseController(ControllerSlave):
    component_name = "RiseController"
    law = "rise"
