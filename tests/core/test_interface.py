"""The port contract agrees with the core it describes."""

import math

import pytest

from mrise_fmu import components, interface
from mrise_fmu.accelerometer import SpecificForceParams
from mrise_fmu.actuation import RotorParams
from mrise_fmu.controllers import CONTROLLERS, SE3_FROM_CASCADE, Gains, SE3Gains
from mrise_fmu.params import QuadrotorParams
from mrise_fmu.sensors import ImuParams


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


def test_se3_defaults_are_the_gains_matched_to_the_tuned_cascade():
    defaults = {p.name: p.start for p in interface.SE3_GAIN_PARAMETERS}
    assert defaults == SE3_FROM_CASCADE.to_mapping() == SE3Gains().to_mapping()
    assert SE3Gains.from_cascade(Gains.preset("tuned")) == SE3_FROM_CASCADE


def test_imu_and_rotor_defaults_are_the_cores():
    imu = {p.name: p.start for p in interface.IMU_PARAMETERS}
    assert components.build_imu(imu).params == ImuParams()  # the euler model by default
    sf = components.build_imu({**imu, **SpecificForceParams().to_mapping()})
    assert sf.params == SpecificForceParams()
    assert ImuParams.from_mapping({"accel_bias_y": 0.5}).accel_bias == (0.0, 0.5, 0.0)
    plant = {p.name: p.start for p in interface.PLANT_PARAMETERS}
    assert (plant["T_max"], plant["tau_motor"]) == (RotorParams().T_max, RotorParams().tau_motor)
    assert plant["mixer"] == "none"  # the letter's ideal actuation unless asked for


def test_controller_inputs_are_plant_state_and_reference():
    plant_out = [p.name for p in interface.QUADROTOR_PLANT.outputs]
    state = [n for n, _, _ in interface.PLANT_STATE]
    assert plant_out == state + [n for n, _, _ in interface.ACTUATION]
    ref_out = [p.name for p in interface.COMPONENTS[interface.TRAJECTORY_GENERATOR].outputs]
    outputs = [p.name for p in interface.COMPONENTS["MriseController"].outputs]
    for ctrl in (interface.COMPONENTS[c.fmu] for c in CONTROLLERS.values()):
        assert [p.name for p in ctrl.inputs] == state + ref_out
        assert [p.name for p in ctrl.outputs] == outputs
        assert all(p.variability == "discrete" for p in ctrl.outputs)


def test_imu_sensor_drops_in_between_plant_and_controller():
    imu = interface.IMU_SENSOR
    state = [n for n, _, _ in interface.PLANT_STATE]
    assert [p.name for p in imu.outputs] == state  # what the controllers read
    assert [p.name for p in imu.inputs] == [f"{n}_true" for n in state]
    units = [interface.QUADROTOR_PLANT.port(n).unit for n in state]
    assert [p.unit for p in imu.outputs] == [p.unit for p in imu.inputs] == units
    assert all(p.variability == "discrete" for p in imu.outputs)


# -- the declared ranges are the core's ----------------------------------------------------

def _core_builder(name: str):
    """What the FMU of `name` builds from its parameter values (fmu_src/'s build_core)."""
    from mrise_fmu import components

    if name in components.BUILDERS:
        return components.BUILDERS[name]
    return lambda p: components.build_controller(interface.fmus()[name].law, p)


def _probes(port: interface.Port) -> list[object]:
    """Values at, just inside and just outside each declared bound, and non-finite ones."""
    if port.type == "String":
        return [*port.allowed, "", port.allowed[0].upper(), "spiral"]
    values: list[object] = [port.start, math.nan, math.inf, -math.inf]
    for bound in (port.valid.min, port.valid.max):
        if bound is not None:
            if port.type == "Integer":
                values += [int(bound) - 1, int(bound), int(bound) + 1]
            else:
                values += [bound, math.nextafter(bound, -math.inf),
                           math.nextafter(bound, math.inf)]
    return values


# The core checks the rotor's parameters only with the rotor model on; the FMU always.
CONTEXT = {"T_max": {"mixer": "x"}, "tau_motor": {"mixer": "x"}}

RANGED = [(c.name, p) for c in interface.COMPONENTS.values() for p in c.parameters
          if p.allowed or p.valid is not interface.ANY]


@pytest.mark.parametrize(("fmu", "port"), RANGED, ids=[f"{c}.{p.name}" for c, p in RANGED])
def test_a_declared_range_admits_exactly_what_the_core_accepts(fmu, port):
    """One source of truth: the FMUs refuse at the set call what the core's constructor
    would refuse at initialisation (ParameterError naming the parameter), nothing more."""
    from mrise_fmu.components import parameter_values
    from mrise_fmu.errors import ParameterError

    build = _core_builder(fmu)
    for value in _probes(port):
        if port.type == "Integer" and not isinstance(value, int):
            continue  # an fmi2Integer is always an integer
        values = parameter_values(fmu, CONTEXT.get(port.name, {}) | {port.name: value})
        try:
            build(values)
            accepted = True
        except ParameterError as exc:
            accepted = False
            assert port.name in str(exc) or exc.name in ("J", "K1", "K2", "target"), exc
        assert (port.refusal(value) is None) == accepted, (port.name, value)


def test_every_parameter_of_the_core_that_has_a_rule_declares_it():
    """A parameter the core checks beyond finiteness must not be left as ANY."""
    from mrise_fmu.components import parameter_values
    from mrise_fmu.errors import ParameterError

    for component in interface.COMPONENTS.values():
        build = _core_builder(component.name)
        for port in component.parameters:
            if port.type != "Real" or port.valid is not interface.ANY:
                continue
            for value in (-1e3, -1.0, 0.0, 1.0, 1e3):
                try:
                    build(parameter_values(component.name, {port.name: value}))
                except ParameterError as exc:
                    pytest.fail(f"{component.name}.{port.name} = {value}: {exc}; declare it")


def test_string_parameters_list_the_cores_choices():
    from mrise_fmu.accelerometer import GRADES, MODEL
    from mrise_fmu.actuation import MIXERS
    from mrise_fmu.disturbances import KINDS
    from mrise_fmu.references import TRAJECTORIES
    from mrise_fmu.sensors import ANG_ACCEL_MODES

    choices = {"mixer": ("none", *MIXERS), "kind": KINDS, "trajectory": TRAJECTORIES,
               "ang_accel": ANG_ACCEL_MODES, "model": ("euler", MODEL), "grade": tuple(GRADES)}
    strings = {p.name: p for c in interface.COMPONENTS.values() for p in c.parameters
               if p.type == "String"}
    assert set(strings) == set(choices)
    for name, port in strings.items():
        assert set(port.allowed) == set(choices[name]) and port.start in port.allowed
        assert f"one of: {', '.join(port.allowed)}" in port.description
