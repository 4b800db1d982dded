"""RiseController FMU: the traditional RISE baseline (Xian et al. 2004), same gains as MRISE."""

from __future__ import annotations

from mrise_slave_base import ControllerSlave


class RiseController(ControllerSlave):
    component_name = "RiseController"
    law = "rise"
