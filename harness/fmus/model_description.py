"""Make a pythonfmu modelDescription.xml complete and honest, from interface.COMPONENTS.

pythonfmu 0.7.0 writes variables without units, no ``<UnitDefinitions>``, no
``<InitialUnknowns>`` and no output ``dependencies`` (which FMI 2.0 reads as
"every output depends on every input": a false algebraic loop for any
importer). ``patch_model_description`` rewrites every variable's attributes
from the contract and rebuilds ``<ModelStructure>``:

- ``<Outputs>``: ``dependencies=""`` for every output. Plant, reference and
  disturbance outputs change only inside doStep; controller outputs are
  computed in doStep from the inputs at the step start and then held. Setting
  an input never changes an output before the next doStep (no feedthrough).
- ``min``/``max``: the range each parameter declares in the contract (``Port.valid``).
- ``<InitialUnknowns>``: every output (initial="calculated") with the
  parameters and inputs it really depends on at initialisation
  (``initial_dependencies``): inputs only for the plant's accelerations.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from mrise_fmu import interface
from mrise_fmu.experiment import LETTER

# SI base-unit exponents of every unit in the contract (FMI 2.0, 2.2.2).
BASE_UNITS: dict[str, dict[str, int]] = {
    "1": {},
    "s": {"s": 1},
    "1/s": {"s": -1},
    "1/s2": {"s": -2},
    "1/s3": {"s": -3},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "m/s3": {"m": 1, "s": -3},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "rad/s2": {"rad": 1, "s": -2},
    "rad/s3": {"rad": 1, "s": -3},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m.s": {"kg": 1, "m": 2, "s": -1},
}

# The letter's scenario: 50 s (Section V), the co-simulation's 1 ms step.
DEFAULT_EXPERIMENT = {"startTime": 0.0, "stopTime": LETTER.stop_time, "stepSize": LETTER.step}

# What the FMUs really support (tested in tests/fmus/test_fmu_contract.py).
CAPABILITIES = {
    # false: the FMU carries its Python (harness/fmus/runtime.py); see patch_model_description
    "needsExecutionTool": "false",
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
}


def initial_dependencies(component: interface.Component) -> dict[str, tuple[str, ...]]:
    """For each output, the parameters its value at initialisation depends on."""
    params = tuple(p.name for p in component.parameters)
    if component.name == "QuadrotorPlant":
        # The plant starts at rest at (x_0, y_0, z_0) with yaw psi_0, level; its
        # accelerations are eq. (1)-(2) there for the inputs set in initialisation
        # (level: the thrust acts along z only; at rest: no damping force). With a
        # rotor model (mixer) the rotors' start thrusts (hover) act instead of the inputs.
        initial = {"x": ("x_0",), "y": ("y_0",), "z": ("z_0",), "psi": ("psi_0",)}
        rotors = ("mixer",)
        accel = {"ax": ("m", "unc", "d_x"), "ay": ("m", "unc", "d_y"),
                 "az": ("m", "g", "unc", "U1", "d_z", *rotors),
                 "phi_ddot": ("l", "J1", "unc", "U2_phi", "d_phi", *rotors),
                 "theta_ddot": ("l", "J2", "unc", "U2_theta", "d_theta", *rotors),
                 "psi_ddot": ("c", "J3", "unc", "U2_psi", "d_psi", *rotors)}
        # The rotor outputs: their start thrusts are the true vehicle's hover share.
        hover = ("m", "g", "unc", "mixer")
        actuation = {"saturated": (), "T1": hover, "T2": hover, "T3": hover, "T4": hover}
        return {p.name: initial.get(p.name, accel.get(p.name, actuation.get(p.name, ())))
                for p in component.outputs}
    if component.inputs:
        # Controllers: the hover command U1 = m g before the first step, the rest zero.
        return {p.name: ("m", "g") if p.name == "U1" else () for p in component.outputs}
    # Signal generators: the value at the start time, a function of all their parameters.
    return {p.name: params for p in component.outputs}


def initial_of(port: interface.Port) -> str | None:
    """The FMI ``initial`` attribute the contract implies for a port."""
    return {"parameter": "exact", "output": "calculated"}.get(port.causality)


def _format_start(port: interface.Port) -> str:
    if port.type == "Real":
        return repr(float(port.start))  # shortest repr round-trips exactly
    return str(port.start)


def patch_model_description(xml: bytes, component: interface.Component,
                            requires: str | None = None,
                            needs_execution_tool: bool = False) -> bytes:
    """Return ``xml`` rewritten from ``component``; raises if the ports do not match.

    ``requires``: what the FMU's binary needs at run time, appended to the description;
    ``needs_execution_tool``: it needs a Python installed on the host (an FMU without the
    adapter, or built with the build's runtime).
    """
    root = ET.fromstring(xml)
    root.set("description", component.description + (f". {requires}" if requires else ""))

    cosim = root.find("CoSimulation")
    for name, value in CAPABILITIES.items():
        cosim.set(name, value)
    cosim.set("needsExecutionTool", "true" if needs_execution_tool else "false")

    for tag in ("UnitDefinitions", "DefaultExperiment"):
        for old in root.findall(tag):
            root.remove(old)
    children = list(root)
    units = _unit_definitions(component)
    root.insert(children.index(cosim) + 1, units)
    experiment = ET.Element("DefaultExperiment",
                            {k: repr(v) for k, v in DEFAULT_EXPERIMENT.items()})
    root.insert(list(root).index(root.find("ModelVariables")), experiment)

    variables = root.find("ModelVariables").findall("ScalarVariable")
    names = [v.get("name") for v in variables]
    expected = [p.name for p in component.ports]
    if names != expected:
        raise ValueError(f"{component.name}: the slave registered {names}, "
                         f"the contract says {expected}")
    index = {p.name: i + 1 for i, p in enumerate(component.ports)}
    for element, port in zip(variables, component.ports):
        _patch_variable(element, port)

    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = ET.SubElement(structure, "Outputs")
    initial_unknowns = ET.SubElement(structure, "InitialUnknowns")
    depends = initial_dependencies(component)
    for port in component.outputs:
        ET.SubElement(outputs, "Unknown", {"index": str(index[port.name]), "dependencies": ""})
        deps = sorted(index[n] for n in depends[port.name])
        ET.SubElement(initial_unknowns, "Unknown", {"index": str(index[port.name]),
                                                    "dependencies": " ".join(map(str, deps))})

    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _patch_variable(element: ET.Element, port: interface.Port) -> None:
    for key in ("description", "causality", "variability", "initial"):
        element.attrib.pop(key, None)
    element.set("description", port.description)
    element.set("causality", port.causality)
    element.set("variability", port.variability)
    if initial_of(port) is not None:
        element.set("initial", initial_of(port))
    typed = element.find(port.type)
    if typed is None:
        raise ValueError(f"variable {port.name!r} is not of type {port.type}")
    typed.attrib.clear()
    if port.type == "Real":
        typed.set("unit", port.unit)
    if port.causality in ("parameter", "input"):
        typed.set("start", _format_start(port))
    for attribute, bound in bounds(port).items():
        typed.set(attribute, bound)


def bounds(port: interface.Port) -> dict[str, str]:
    """The ``min``/``max`` attributes of a port's declared range (FMI 2.0, 2.2.7: closed
    bounds; an open end is the closed one here, the description states it exactly)."""
    cast = int if port.type == "Integer" else float
    return {attribute: repr(cast(value)) for attribute, value in
            (("min", port.valid.min), ("max", port.valid.max)) if value is not None}


def _unit_definitions(component: interface.Component) -> ET.Element:
    units = ET.Element("UnitDefinitions")
    for name in sorted({p.unit for p in component.ports if p.type == "Real"}):
        unit = ET.SubElement(units, "Unit", {"name": name})
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[name].items()})
    return units


def ports_table(components: dict[str, interface.Component] | None = None) -> str:
    """The ports table of docs/PORTS.md (Markdown), one row per variable, from the contract."""
    components = components or interface.COMPONENTS
    lines = ["| FMU | variable | causality | variability | unit | start | description |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for component in components.values():
        for p in component.ports:
            start = "" if p.start is None else f"`{_format_start(p)}`"
            unit = p.unit if p.type == "Real" else f"({p.type})"
            lines.append(f"| {component.name} | `{p.name}` | {p.causality} | {p.variability} "
                         f"| {unit} | {start} | {p.description} |")
    return "\n".join(lines) + "\n"
