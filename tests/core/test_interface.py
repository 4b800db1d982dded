"""The port contract agrees with the core it describes."""

import pytest

from mrise_fmu import interface
from mrise_fmu.controllers import CONTROLLERS, Gains
from mrise_fmu.params import QuadrotorParams


def test_controller_defaults_are_the_tuned_preset():
    tuned = Gains.preset("tuned").to_mapping()
    defaults = {p.name: p.start for p in interface.GAIN_PARAMETERS}
    assert defaults == tuned


def test_plant_defaults_are_table_one():
    defaults = {p.name: p.start for p in interface.NOMINAL_BODY + interface.DAMPING}
    assert defaults == QuadrotorParams().to_mapping()


@pytest.mark.parametrize("component", interface.COMPONENTS.values(), ids=interface.COMPONENTS)
def test_every_port_has_unit_description_and_unique_name(component):
    names = [p.name for p in component.ports]
    assert len(names) == len(set(names))
    for p in component.ports:
        assert p.description
        assert p.unit is not None
        if p.causality == "parameter":
            assert p.start is not None


def test_controller_inputs_are_plant_outputs_and_reference():
    plant_out = [p.name for p in interface.QUADROTOR_PLANT.outputs]
    ref_out = [p.name for p in interface.TRAJECTORY_GENERATOR.outputs]
    for ctrl in (interface.COMPONENTS[c.fmu] for c in CONTROLLERS.values()):
        assert [p.name for p in ctrl.inputs] == plant_out + ref_out
        assert all(p.variability == "discrete" for p in ctrl.outputs)
