"""The FMI 2.0 binding of the slaves: pythonfmu under the names mrise_slave_base uses.

The slave base (mrise_slave_base) is written once against these names; an FMI
3.0 build stages mrise_binding3 under this module's name instead (see
harness/fmus/build.py), so that both versions run the same slave code.
"""

from __future__ import annotations

from pythonfmu import Fmi2Causality as Causality
from pythonfmu import Fmi2Initial as Initial
from pythonfmu import Fmi2Slave as Slave
from pythonfmu import Fmi2Variability as Variability
from pythonfmu import Integer, Real, String
from pythonfmu.enums import Fmi2Status as Status

FMI_VERSION = "2.0"
# FMI 3.0 requires an independent variable (time); FMI 2.0 has none.
TIME_VARIABLE = False

# The contract's port types (mrise_fmu.interface.PortType) as pythonfmu's variable classes.
VARIABLE_TYPES = {"Real": Real, "Integer": Integer, "String": String}

# How this version's C functions are named, so that a refusal names the call the host made:
# fmi2Get<type>, fmi2SetFMUstate.
CALL_PREFIX = "fmi2"
CALL_TYPES = {"Real": "Real", "Integer": "Integer", "String": "String", "Boolean": "Boolean"}
STATE = "FMUstate"

__all__ = ["CALL_PREFIX", "CALL_TYPES", "FMI_VERSION", "STATE", "TIME_VARIABLE",
           "VARIABLE_TYPES",
           "Causality", "Initial", "Slave", "Status",
           "Variability"]
