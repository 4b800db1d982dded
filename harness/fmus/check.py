"""`mrise check FILE.fmu ...`: the project's contract checks on any FMU file, FMI 2.0 or 3.0.

One implementation, used by the command (harness/cli/check.py) and by the FMU
tests (tests/fmus), so that a user can run on the FMU they were given what the
project tests on the FMUs it builds. Each check is a :class:`Check` of :data:`CHECKS`:
a function of an ``FmuFile`` that raises ``CheckFailedError`` with a short reason, run by
:func:`check_files` in its own sandboxed child process (harness.fmus.sandbox), which
reports the verdict; this process, which never loads the FMU, makes the table
(:func:`reading`: a child that exits, dies or hangs before it reports fails the check).
The tests call the functions directly, in their own process.

- ``description``: fmpy's validate_fmu and the XSD of the FMU's FMI version that
  fmpy ships;
- ``ports``: the port contract of its model (mrise_fmu.interface): names,
  causality, variability, units, types, min/max, start values, descriptions
  (FMI 3.0: in its type names, with the independent variable ``time`` last);
- ``refusals``: what the FMI state machine forbids is refused with
  fmi2Error / fmi3Error and changes nothing (bad steps, fixed parameters, a
  wrong GUID or instantiationToken), and a non-finite input is refused at the
  initialisation or the step that would use it;
- ``host-errors``: a host's errors (bad value references, wrong types, a set
  on an output, a value outside a declared range, a parameter the core refuses
  only at exitInitializationMode) give an error, logged, and the instance goes on
  from a state saved before;
- ``state``: Get/SetFMUstate and its serialisation continue bit for bit
  (skipped where the FMU declares it cannot);
- ``run``: a short run equals the core objects' run bit for bit;
- ``c-host``: the cases of harness/fmus/c_host.py for the FMU's version, each in
  a child process (skipped without a C compiler);
- ``compliance``: the FMU Compliance Checker where it is found (harness/fmus/compliance.py;
  FMI 2.0 only);
- ``sequences``: random call sequences of the fuzzer (harness/fmus/sequences.py; skipped
  without a C compiler).

The FMI calls go through harness.fmus.driver, which names them in the contract's
terms; a check names a version only where the standard differs (the XSD, FMI 3.0's
``time`` variable and capability names).
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from harness.fmus import archive, c_host, compliance, core_runs, sandbox, sequences, workdirs
from harness.fmus.driver import TYPE_NAMES, FMICallException, Fmu
from harness.fmus.model_description import (
    CAPABILITIES,
    DEFAULT_EXPERIMENT,
    bounds,
    initial_dependencies,
    initial_of,
)
from harness.fmus.model_description3 import CAPABILITY_NAMES, TIME
from mrise_fmu import interface
from mrise_fmu.controllers import CONTROLLERS
from mrise_fmu.errors import shown

H = DEFAULT_EXPERIMENT["stepSize"]
ERROR = 3  # fmi2Error, fmi3Error
DISCARD = 2  # fmi2Discard, fmi3Discard
CASTS: dict[str, Callable[[Any], Any]] = {"Real": float, "Integer": int, "String": str}
START_VALUES = "start_values.json"  # in resources/: applied by the slave at instantiation

# Parameters that differ from the defaults and make every output move within a short
# run, per model. The plant's runs its rotor model (T_max below the largest rotor
# command of core_runs.input_sequence, so that clipping and the lag are exercised);
# the IMU's has noise, bias walks, filters and a sample rate that is not the step's.
_FIXED_EXERCISE: dict[str, dict[str, Any]] = {
    "QuadrotorPlant": {"unc": 0.2, "y_0": 1.0, "mixer": "x", "T_max": 5.42, "tau_motor": 0.01},
    "TrajectoryGenerator": {"speed": 2.0, "trajectory": "figure8"},
    "DisturbanceGenerator": {"t_on": 0.0, "magnitude": 3.0},
    "ImuSensor": {"accel_noise": 0.3, "gyro_noise": 0.01, "gyro_bias_walk": 0.02,
                  "accel_bias_z": 0.1, "accel_tau": 0.005, "ang_accel_tau": 0.01,
                  "sample_rate": 400.0, "pos_noise": 0.01, "seed": 7},
}


def _controller_exercise(entry: Any) -> dict[str, Any]:
    """Every gain of a registered law's FMU at 0.8 times its tuned value, another mass."""
    tuned = entry.presets["tuned"]
    gains = interface.GAIN_PORTS[entry.gains.__name__]
    return {**{g.name: 0.8 * getattr(tuned, g.name) for g in gains}, "m": 2.2}


# A controller's comes from the registry: every registered law's FMU is exercised.
EXERCISE: dict[str, dict[str, Any]] = {
    **_FIXED_EXERCISE,
    **{c.fmu: _controller_exercise(c) for c in CONTROLLERS.values()}}


class CheckFailedError(AssertionError):
    """A check found the FMU not to keep its contract; the message says where."""


class NotAnFmuError(ValueError):
    """The file cannot be checked at all (missing, not an FMU, not of this project)."""


class CheckSkippedError(Exception):
    """The check cannot run here (e.g. no C compiler); the message says why."""


class CheckNotApplicableError(CheckSkippedError):
    """The check does not apply to this FMU (the Compliance Checker and FMI 3.0): status
    ``n/a``, which, unlike a skip, leaves the command's exit status alone."""


@dataclass
class FmuFile:
    """An FMU file as the checks see it: unpacked once (harness.fmus.archive), its model
    description, and the command's options (``mrise check --sequences N`` and the like: a
    check reads what concerns it)."""

    path: Path
    folder: Path
    twin: Path | None = None  # a second unpacked copy (made on demand by second_copy)
    md: Any = None
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.md.modelName

    @property
    def component(self) -> interface.Component:
        return interface.COMPONENTS[self.name]

    @property
    def fmi3(self) -> bool:
        return self.md.fmiVersion == "3.0"

    def instance(self, instance_name: str = "instance") -> Fmu:
        return Fmu(self.folder, self.md, instance_name)

    def second_copy(self) -> Path:
        """Another unpacked copy in another folder (the C host's two_threads case loads the
        FMU twice): copied from the first into the temporary folder (a check's scratch)."""
        if self.twin is None:
            self.twin = Path(shutil.copytree(self.folder, Path(tempfile.mkdtemp(
                prefix="twin-")) / self.folder.name, symlinks=True))
        return self.twin


def describe(path: Path) -> Any:
    """The model description of FMU file `path` once it is an FMU this command checks
    (an archive harness.fmus.archive accepts, a Co-Simulation FMU of this project, FMI 2.0
    or 3.0); NotAnFmuError otherwise. Nothing is unpacked or loaded."""
    path = Path(path)
    name = shown(path)
    if not path.is_file():
        raise NotAnFmuError(f"{name}: no such file")
    if not zipfile.is_zipfile(path):
        raise NotAnFmuError(f"{name}: not an FMU (not a zip archive)")
    try:
        if archive.DESCRIPTION not in {i.filename for i in archive.members(path)}:
            raise NotAnFmuError(f"{name}: not an FMU (no modelDescription.xml)")
        md = archive.read_description(path)
    except archive.ArchiveError as exc:
        raise NotAnFmuError(str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - any unreadable description is the file's fault
        why = _shared_in_text(path) or f"{type(exc).__name__}: {shown(exc, 200)}"
        raise NotAnFmuError(f"{name}: unreadable modelDescription.xml ({why})") from None
    if md.modelName not in interface.COMPONENTS:
        raise NotAnFmuError(f"{name}: model {shown(repr(md.modelName), 100)} is not one of "
                            f"this project's ({', '.join(interface.COMPONENTS)})")
    if md.fmiVersion not in TYPE_NAMES:
        raise NotAnFmuError(f"{name}: an FMI {shown(md.fmiVersion, 20)} FMU; mrise check "
                            "checks FMI 2.0 and 3.0 FMUs")
    if md.coSimulation is None:
        raise NotAnFmuError(f"{name}: not a Co-Simulation FMU")
    return md


@contextmanager
def opened(path: Path, options: dict[str, Any] | None = None) -> Iterator[FmuFile]:
    """The FMU at ``path`` unpacked once into this process's scratch folder
    (harness.fmus.workdirs: removed at the end, or by the next command after a kill);
    NotAnFmuError if it is none of ours or its archive is refused."""
    path = Path(path)
    md = describe(path)
    root = workdirs.new_dir("check")
    try:
        try:
            folder = archive.extract(path, root / "fmu")
        except (archive.ArchiveError, archive.UnpackError) as exc:
            raise NotAnFmuError(str(exc)) from None
        yield FmuFile(path, folder, None, md, dict(options or {}))
    finally:
        shutil.rmtree(root, ignore_errors=True)


def _expect(condition: bool, reason: str) -> None:
    if not condition:
        raise CheckFailedError(reason)


# -- the description ----------------------------------------------------------------

def check_description(f: FmuFile) -> None:
    """fmpy's validate_fmu, and the modelDescription.xml against its version's XSD."""
    from fmpy import __file__ as fmpy_init
    from lxml import etree

    problems = validate_fmu(str(f.folder))  # the unpacked copy: the checks never read the zip
    _expect(not problems, f"validate_fmu: {'; '.join(problems[:3])}")
    major = f.md.fmiVersion.split(".")[0]
    schema = etree.XMLSchema(file=str(Path(fmpy_init).parent / "schema" / f"fmi{major}"
                                      / f"fmi{major}ModelDescription.xsd"))
    document = etree.parse(str(f.folder / "modelDescription.xml"))
    if not schema.validate(document):
        first = schema.error_log[0]
        raise CheckFailedError(f"FMI {f.md.fmiVersion} XSD, line {first.line}: "
                               f"{first.message}")


def _declared(f: FmuFile) -> dict[str, tuple[ET.Element, ET.Element]]:
    """Variable name -> (the element with ``initial``, the one with min/max/start) as the file
    writes them: FMI 2.0's ``<ScalarVariable><Real .../>``, FMI 3.0's one ``<Float64 .../>``."""
    root = ET.parse(f.folder / "modelDescription.xml").getroot()
    if f.fmi3:
        return {v.get("name"): (v, v) for v in root.find("ModelVariables")}
    return {v.get("name"): (v, v[0]) for v in root.iter("ScalarVariable")}


def _contract_type(f: FmuFile, fmi_type: str) -> str:
    names = {name: contract for contract, name in TYPE_NAMES[f.md.fmiVersion].items()}
    return names.get(fmi_type, fmi_type)


def check_ports(f: FmuFile) -> None:
    """Every variable as the contract declares it, in the contract's order."""
    md, component = f.md, f.component
    description = md.description or ""
    _expect(description.startswith(component.description),
            f"description {description[:60]!r}... is not the contract's")
    names = [v.name for v in md.modelVariables]
    for vr, users in _shared_value_references(md).items():
        raise CheckFailedError(f"value reference {vr} is used by {', '.join(users[:4])}: "
                               "each variable of the contract has its own")
    # FMI 3.0 requires the independent variable; the build puts it after the ports.
    expected = [p.name for p in component.ports] + ([TIME] if f.fmi3 else [])
    if names != expected:
        missing = [n for n in expected if n not in names]
        extra = [n for n in names if n not in expected]
        raise CheckFailedError(f"variables differ from the contract: missing {missing[:3]}, "
                          f"unexpected {extra[:3]}" if missing or extra else
                          "variables are not in the contract's order")
    units = {u.name for u in md.unitDefinitions}
    raw = _declared(f)
    for v, port in zip(md.modelVariables, component.ports):
        got = (_contract_type(f, v.type), v.causality, v.variability, v.description)
        want = (port.type, port.causality, port.variability, port.description)
        _expect(got == want, f"{port.name}: (type, causality, variability, description) "
                             f"{got}, expected {want}")
        # fmpy fills in FMI defaults; the contract is about what the file says.
        element, typed = raw[port.name]
        _expect(element.get("initial") == initial_of(port),
                f"{port.name}: initial={element.get('initial')!r}, "
                f"expected {initial_of(port)!r}")
        declared = {k: typed.get(k) for k in ("min", "max") if typed.get(k) is not None}
        _expect(declared == bounds(port), f"{port.name}: min/max {declared}, "
                                          f"expected {bounds(port)}")
        if port.type == "Real":
            _expect(v.unit == port.unit and port.unit in units,
                    f"{port.name}: unit {v.unit!r}, expected {port.unit!r}")
        if port.causality in ("parameter", "input"):
            _expect(v.start is not None and CASTS[port.type](v.start) == port.start,
                    f"{port.name}: start {v.start!r}, expected {port.start!r}")
    index = {v: i for i, v in enumerate(md.modelVariables)}
    _expect([u.variable.name for u in md.outputs] == [p.name for p in component.outputs]
            and all(u.dependencies == [] for u in md.outputs),
            "<Outputs> is not every output with dependencies=\"\"")
    order = [p.name for p in component.ports]
    expected_deps = initial_dependencies(component)
    for u in md.initialUnknowns:
        deps = [d.name for d in sorted(u.dependencies, key=index.get)]
        want = sorted(expected_deps[u.variable.name], key=order.index)
        _expect(deps == want, f"<InitialUnknowns> {u.variable.name}: {deps}, expected {want}")
    experiment = md.defaultExperiment
    _expect(experiment is not None and (experiment.startTime, experiment.stopTime,
                                        experiment.stepSize)
            == tuple(str(DEFAULT_EXPERIMENT[k]) for k in ("startTime", "stopTime", "stepSize")),
            "<DefaultExperiment> is not the letter's")
    # fmpy reads FMI 3.0's capability names into FMI 2.0's attributes.
    flags = {flag: CAPABILITY_NAMES[flag] for flag in CAPABILITY_NAMES} if f.fmi3 else \
        {flag: flag for flag in CAPABILITIES}
    for flag, written in flags.items():
        value = CAPABILITIES[flag]
        _expect(getattr(md.coSimulation, flag) is (value == "true"),
                f"{written} is not {value}")


def _shared_in_text(path: Path) -> str:
    """"value reference N is used by a, b" where the description's text gives two variables
    one value reference (fmpy cannot read an FMI 3.0 description that does), else ""."""
    try:
        root = ET.fromstring(archive.read(path, archive.DESCRIPTION))
    except Exception:  # noqa: BLE001 - then fmpy's reason is the one to give
        return ""
    users: dict[str, list[str]] = {}
    for element in root.iter():
        if element.get("valueReference") is not None and element.get("name") is not None:
            users.setdefault(element.get("valueReference"), []).append(
                shown(element.get("name"), 60))
    shared = next(((vr, names) for vr, names in users.items() if len(names) > 1), None)
    return "" if shared is None else \
        f"value reference {shown(shared[0], 20)} is used by {', '.join(shared[1][:4])}"


def _shared_value_references(md: Any) -> dict[int, list[str]]:
    """Value reference -> the names of the variables that share it (more than one). FMI 2.0
    allows aliases of one type, FMI 3.0 none; the contract has no aliases, and a host that
    sets one of two variables with the same reference sets both."""
    users: dict[int, list[str]] = {}
    for v in md.modelVariables:
        users.setdefault(v.valueReference, []).append(shown(v.name, 60))
    return {vr: names for vr, names in users.items() if len(names) > 1}


# -- the FMI state machine and a host's errors ---------------------------------------

def _refused(call: Callable[[], Any], what: str, fmu: Fmu | None = None,
             reason: str = "", status: int = ERROR) -> None:
    """``call`` must fail with ``status`` (fmi2Error / fmi3Error) and (given ``fmu``) log a
    message with ``reason``; ``fmu`` is then back where it was, from an FMU state saved
    before the call (after an error, the standard lets an instance go on only from a saved
    state or a reset: FMI 2.0.4 sec. 2.1.3, FMI 3.0 sec. 2.2.4)."""
    logged = len(fmu.log) if fmu is not None else 0
    saved = fmu.get_state() if fmu is not None else None
    try:
        call()
    except FMICallException as exc:
        _expect(exc.status == status, f"{what}: status {exc.status}, expected {status}")
    else:
        raise CheckFailedError(f"{what}: accepted (OK), expected status {status}")
    if fmu is not None:
        new = [m for s, m in fmu.log[logged:] if s >= status]
        _expect(any(reason in m for m in new), f"{what}: refused without a logged reason"
                                               + (f" ({reason!r})" if reason else ""))
        fmu.set_state(saved)
        fmu.free_state(saved)


def check_refusals(f: FmuFile) -> None:
    """What the FMI state machine forbids: an error, logged, nothing changed."""
    fmu = f.instance()
    try:
        _refused(lambda: fmu.step(0.0, H), "doStep before initialisation", fmu,
                 "Step")  # the state it is allowed in: stepComplete, Step Mode
        fmu.enter_initialization(0.0)
        fmu.exit_initialization()
        fmu.step(0.0, H)
        before = fmu.outputs()
        for h in (-H, 0.0, math.nan, math.inf):
            _refused(lambda h=h: fmu.step(H, h), f"doStep with step size {h!r}", fmu,
                     "communicationStepSize")
        for t in (5.0, 0.0):
            _refused(lambda t=t: fmu.step(t, H), f"doStep from t = {t} s (the FMU is at {H})",
                     fmu, f"FMU is at t = {H!r}")
        parameter = next(p for p in f.component.parameters if p.type == "Real")
        vr = fmu.vars[parameter.name].valueReference
        value = fmu.get_values("Real", [vr])
        _refused(lambda: fmu.set({parameter.name: float(parameter.start) + 1.0}),
                 f"setting fixed parameter {parameter.name} after initialisation", fmu,
                 parameter.name)
        _expect(fmu.get_values("Real", [vr]) == value and fmu.outputs() == before,
                "a refused call changed the FMU")
        _check_non_finite_input(f, fmu)
        fmu.step(H + 1e-15, H)  # and it goes on from where it was (round-off is no error)
    finally:
        fmu.free()
    _check_non_finite_input_at_initialisation(f)
    _check_wrong_token(f)


def _check_non_finite_input(f: FmuFile, fmu: Fmu) -> None:
    """A NaN or inf input: the step that would use it is refused (Discard), nothing advanced;
    valid inputs again and the same step goes through."""
    if not f.component.inputs:
        return
    names = [p.name for p in f.component.inputs]
    good = fmu.get(names)
    before = fmu.outputs()
    for bad in (math.nan, math.inf):
        fmu.set_inputs([bad] + good[1:])
        _refused(lambda: fmu.step(H, H), f"doStep with input {names[0]} = {bad!r}", fmu,
                 names[0], status=DISCARD)
        _expect(fmu.outputs() == before, f"a refused step with {names[0]} = {bad!r} changed "
                                         "the outputs")
    fmu.set_inputs(good)


def _check_non_finite_input_at_initialisation(f: FmuFile) -> None:
    """A NaN input set in initialisation: exitInitializationMode, which computes the first
    outputs from it, is refused (Error) naming the input; no output is answered NaN."""
    if not f.component.inputs:
        return
    name = f.component.inputs[0].name
    fmu = f.instance()
    try:
        fmu.enter_initialization(0.0)
        fmu.set({name: math.nan})
        _expect(all(math.isfinite(v) for v in fmu.outputs()),
                f"an output read in initialisation with {name} = nan is not finite")
        logged = len(fmu.log)
        _refused(fmu.exit_initialization, f"exitInitializationMode with {name} = nan")
        _expect(any(f"input {name!r} is not finite" in m for _, m in fmu.log[logged:]),
                f"exitInitializationMode with {name} = nan refused without naming the input")
    finally:
        fmu.free()


def _check_wrong_token(f: FmuFile) -> None:
    """A wrong GUID (FMI 2.0) or instantiationToken (FMI 3.0): no instance, both named."""
    messages: list[str] = []
    word = "instantiationToken" if f.fmi3 else "GUID"

    class Probe(Fmu):  # keeps the log of an instance that never comes to be
        def _on_log(self, *args) -> None:
            super()._on_log(*args)
            messages.append(self.log[-1][1])

    md = read_model_description(str(f.folder), validate=False)
    md.guid = "{00000000-0000-0000-0000-000000000000}"
    try:
        Probe(f.folder, md).free()
    except Exception:  # noqa: BLE001, S110 - fmpy raises on a NULL instance, which is right
        _expect(any(f"{word} {md.guid} is not this FMU's ({f.md.guid})" in m
                    for m in messages), f"wrong {word} refused without naming both")
        return
    raise CheckFailedError(f"instantiated with a wrong {word}")


def check_host_errors(f: FmuFile) -> None:
    """A host's errors: an error with a logged reason, nothing changed; the instance goes on
    from a state saved before."""
    fmu = f.instance()
    try:
        component, vars_ = f.component, fmu.vars
        fmu.enter_initialization(0.0)
        for port in component.parameters:
            bad = _out_of_range(port)
            if bad is not None:
                vr = vars_[port.name].valueReference
                before = fmu.get_values(port.type, [vr])
                # The reason names the call the host made, in its version's name.
                _refused(lambda port=port, bad=bad: fmu.set({port.name: bad}),
                         f"{port.name} = {bad!r} (declared {_rule(port)})", fmu,
                         f"{fmu.call('Set', port.type)}: invalid parameter {port.name!r}")
                _expect(fmu.get_values(port.type, [vr]) == before,
                        f"{port.name}: a refused value was kept")
        fmu.exit_initialization()
        unknown = len(component.ports) + 7  # past every variable (FMI 3.0's time included)
        output = vars_[component.outputs[0].name].valueReference
        value = fmu.get_values("Real", [output])
        for attempt in (1, 2):
            _refused(lambda: fmu.get_values("Real", [unknown]),
                     f"get of Real at an unknown value reference ({attempt})", fmu)
            _refused(lambda: fmu.set_values("Real", [unknown], [1.0]),
                     f"set of Real at an unknown value reference ({attempt})", fmu)
        for other in ("Integer", "Boolean"):
            _refused(lambda other=other: fmu.get_values(other, [output]),
                     f"get of {other} at a Real", fmu)
        _refused(lambda: fmu.set_values("Real", [output], [value[0] + 1.0]), "set on an output",
                 fmu)
        _expect(fmu.get_values("Real", [output]) == value, "a refused set changed an output")
        fmu.step(0.0, H)  # still usable
    finally:
        fmu.free()
    _check_bad_start(f)


def _check_bad_start(f: FmuFile) -> None:
    """A parameter the core refuses that no set call brought (a start value baked into a
    copy): exitInitializationMode is an error with the reason; restored to initialisation
    (a saved state), a valid value and a second exit succeed, and it steps."""
    port = next(p for p in f.component.parameters if p.type == "Real" and p.valid.min is not None)
    bad = _out_of_range(port)
    with tempfile.TemporaryDirectory(prefix="mrise_check_start_") as scratch:
        folder = Path(shutil.copytree(f.folder, Path(scratch) / "fmu", symlinks=True))
        (folder / "resources" / START_VALUES).write_text(json.dumps({port.name: bad}))
        fmu = Fmu(folder, f.md, "bad_start")
        try:
            fmu.enter_initialization(0.0)
            _refused(fmu.exit_initialization, f"exitInitializationMode with {port.name} = "
                     f"{bad!r} as its start value", fmu, f"invalid parameter {port.name!r}")
            fmu.set({port.name: port.start})
            fmu.exit_initialization()
            fmu.step(0.0, H)
        finally:
            fmu.free()


def _out_of_range(port: interface.Port) -> Any:
    """A value the port's declaration refuses, or None."""
    if port.type == "String":
        return "not-a-choice" if port.allowed else None
    if port.valid.min is not None:
        return port.valid.min - 1 if port.type == "Integer" else \
            (port.valid.min if port.valid.min_open else math.nextafter(port.valid.min, -math.inf))
    return math.nan if port.type == "Real" else None


def _rule(port: interface.Port) -> str:
    return f"one of {port.allowed}" if port.allowed else str(port.valid)


# -- state and the core ---------------------------------------------------------------

def check_state(f: FmuFile, parameters: dict[str, Any] | None = None) -> None:
    """Get/SetFMUstate and (de)serialisation continue bit for bit, where the FMU declares them."""
    cosim = f.md.coSimulation
    if not (cosim.canGetAndSetFMUstate and cosim.canSerializeFMUstate):
        raise CheckSkippedError("the FMU declares no (serialisable) FMU state")
    steps = [H] * 10
    fmu, other = f.instance("saved"), None
    parameters = EXERCISE.get(f.name, {}) if parameters is None else parameters
    try:
        fmu.initialize(parameters)
        core_runs.run(fmu, steps, H)
        state = fmu.get_state()
        serialized = fmu.serialize_state(state)
        t_mid = sum(steps)
        reference = core_runs.run(fmu, steps, H, t0=t_mid, offset=10)
        fmu.set_state(state)
        again = core_runs.run(fmu, steps, H, t0=t_mid, offset=10)
        _expect(np.array_equal(again, reference), "SetFMUstate does not continue bit for bit")
        fmu.free_state(state)
        other = f.instance("restored")
        other.initialize()  # defaults: the deserialised state brings the parameters back
        restored = other.deserialize_state(serialized)
        other.set_state(restored)
        again = core_runs.run(other, steps, H, t0=t_mid, offset=10)
        _expect(np.array_equal(again, reference), "a deserialised state does not continue bit "
                                                  "for bit")
        other.free_state(restored)
    finally:
        fmu.free()
        if other is not None:
            other.free()


def check_run(f: FmuFile, parameters: dict[str, Any] | None = None,
              steps: list[float] | None = None) -> None:
    """A short run equals the core objects' (mrise_fmu) run for the same inputs, bit for bit."""
    steps = steps or [H] * 40
    parameters = EXERCISE.get(f.name, {}) if parameters is None else parameters
    fmu = f.instance()
    try:
        fmu.initialize(parameters)
        got = core_runs.run(fmu, steps, H)
    finally:
        fmu.free()
    expected = core_runs.core_run(f.name, parameters, steps, H)
    _expect(got.shape == expected.shape, f"{got.shape} outputs, the core {expected.shape}")
    differ = np.argwhere(got != expected)
    if len(differ):
        k, j = differ[0]
        raise CheckFailedError(f"{f.component.outputs[j].name} after step {k + 1}: {got[k, j]!r}, "
                          f"the core {expected[k, j]!r}")
    _expect(bool(np.all(np.isfinite(got))) and np.ptp(got, axis=0).max() > 0,
            "the outputs are not finite or never move")


def check_c_host(f: FmuFile) -> None:
    """Every case of harness.fmus.c_host in its own child process."""
    if c_host.executable(f.md.fmiVersion) is None:
        raise CheckSkippedError("no C compiler (cc, gcc or $CC)")
    failures = []
    for case in c_host.CASES:
        reason = c_host_case(f, case)
        if reason is not None:
            failures.append(f"{case}: {reason}")
    _expect(not failures, f"{len(failures)} of {len(c_host.CASES)} cases: "
                          + "; ".join(failures))


def c_host_case(f: FmuFile, case: str, repeat: int | None = None) -> str | None:
    target = c_host.Target(f.folder, f.second_copy(), f.md.coSimulation.modelIdentifier,
                           f.md.guid, f.md.fmiVersion, f.name)
    return c_host.run_case(target, case, repeat)


def check_compliance(f: FmuFile) -> None:
    """The FMU Compliance Checker where it is found (harness.fmus.compliance)."""
    try:
        compliance.check(f, EXERCISE.get(f.name, {}))
    except compliance.NotApplicableError as exc:
        raise CheckNotApplicableError(str(exc)) from None
    except compliance.NotCheckedError as exc:
        raise CheckSkippedError(str(exc)) from None
    except compliance.ComplianceError as exc:
        raise CheckFailedError(str(exc)) from None


def check_sequences(f: FmuFile) -> None:
    """Random FMI call sequences against the FMU (harness.fmus.sequences)."""
    skipped, failed = sequences.run(f.folder, f.twin, f.md, f.options.get("sequences"))
    if skipped:
        raise CheckSkippedError(skipped)
    _expect(failed is None, failed or "")


@dataclass(frozen=True)
class Check:
    """One check of ``mrise check``: ``run(f)`` runs in a sandboxed child
    (harness.fmus.sandbox) and raises CheckFailedError / CheckSkippedError; it passes by
    returning. ``wall_s``: the child's wall-clock limit (from the command's options, see
    FmuFile.options); ``default``: run when ``--checks`` is not given (a callable: asked
    when the command starts, e.g. whether a tool the check needs is found)."""

    run: Callable[[FmuFile], None]
    wall_s: float | Callable[[dict[str, Any]], float]
    default: bool | Callable[[], bool] = True

    def __call__(self, f: FmuFile) -> None:
        self.run(f)

    def limits(self, options: dict[str, Any], wall_s: float | None = None) -> sandbox.Limits:
        """The child's limits: ``wall_s`` (``--timeout``) or this check's own."""
        own = self.wall_s(options) if callable(self.wall_s) else self.wall_s
        return sandbox.Limits(wall_s=own if wall_s is None else wall_s)


# Every check, in the table's order. Another module adds its own here (CHECKS[name] =
# Check(...)) and the command, the table and the sandbox treat it as one of these.
# The wall-clock limits are a few times what each takes on a loaded 2-core machine.
CHECKS: dict[str, Check] = {
    "description": Check(check_description, 120.0),
    "ports": Check(check_ports, 120.0),
    "refusals": Check(check_refusals, 300.0),
    "host-errors": Check(check_host_errors, 300.0),
    "state": Check(check_state, 300.0),
    "run": Check(check_run, 300.0),
    "c-host": Check(check_c_host, 1800.0),
    "compliance": Check(check_compliance, 600.0,
                        default=lambda: compliance.find()[0] is not None),
    "sequences": Check(check_sequences, sequences.wall_s),
}


def default_checks() -> list[str]:
    return [name for name, c in CHECKS.items()
            if (c.default() if callable(c.default) else c.default)]


@dataclass(frozen=True)
class Result:
    fmu: str
    check: str
    status: str  # pass, fail, skip or n/a
    reason: str = ""


MAX_REASON = 400  # characters of a reason in the table


def verdict(check: Check, f: FmuFile) -> dict[str, str]:
    """Run `check` on `f` here (the child's side of sandboxed_check): its status and reason."""
    try:
        check(f)
        return {"status": "pass", "reason": ""}
    except CheckNotApplicableError as exc:
        return {"status": "n/a", "reason": shown(exc, MAX_REASON)}
    except CheckSkippedError as exc:
        return {"status": "skip", "reason": shown(exc, MAX_REASON)}
    except CheckFailedError as exc:
        return {"status": "fail", "reason": shown(exc, MAX_REASON)}
    except Exception as exc:  # noqa: BLE001 - an FMU that breaks a check fails it
        return {"status": "fail", "reason": shown(f"{type(exc).__name__}: {exc}", MAX_REASON)}


def reading(name: str, label: str, outcome: sandbox.Outcome, wall_s: float) -> Result:
    """The parent's Result for check `name` from what its child reported and how it ended:
    a child without a verdict, or one that did not end cleanly after it, fails, named."""
    value = outcome.value
    valid = (outcome.reported and isinstance(value, dict)
             and value.get("status") in ("pass", "fail", "skip", "n/a")
             and isinstance(value.get("reason"), str))
    if not valid and outcome.timed_out:
        return Result(label, name, "fail", f"no verdict within {wall_s:g} s: the "
                                           "check hung (its processes were killed)")
    if not valid:
        return Result(label, name, "fail", f"no verdict: the check's process ended "
                                           f"({outcome.ended or 'exit status 0'}) before "
                                           "it reported; the FMU's code ended it")
    reason = shown(value["reason"], MAX_REASON)
    if outcome.ended or outcome.timed_out:  # reported, then did not end cleanly
        return Result(label, name, "fail", f"reported {value['status']}"
                      + (f" ({reason})" if reason else "")
                      + ", then its process "
                      + (f"did not end within {wall_s:g} s" if outcome.timed_out
                         else f"ended with {outcome.ended}")
                      + " as the FMU's library unloaded or the process exited")
    return Result(label, name, value["status"], reason)


def check_files(paths: list[Path], names: list[str] | None = None,
                row_labels: list[str] | None = None, options: dict[str, Any] | None = None,
                wall_s: float | None = None, jobs: int = 1) -> list[Result]:
    """The checks ``names`` (default: the default ones) on FMU files `paths`, each check of
    each file in its own sandboxed child, at most `jobs` at a time (`wall_s`: every child's
    wall-clock limit instead of each check's own); the rows named `row_labels` (default
    :func:`labels`); NotAnFmuError if a file cannot be opened. Each file is unpacked once."""
    names = names or default_checks()
    row_labels = row_labels or labels(paths)
    with contextlib.ExitStack() as stack:
        files = [stack.enter_context(opened(p, options)) for p in paths]
        if "c-host" in names:  # compiled here once per version, not in every child
            for fmi in sorted({f.md.fmiVersion for f in files}):
                with contextlib.suppress(Exception):  # a failure: the check's to report
                    c_host.executable(fmi)
        planned = [(f, label, name, CHECKS[name].limits(f.options, wall_s))
                   for f, label in zip(files, row_labels) for name in names]
        scratches = [workdirs.new_dir("sandbox") for _ in planned]
        try:
            outcomes = sandbox.run_many(
                [(functools.partial(verdict, CHECKS[name], f), limits, scratch)
                 for (f, _, name, limits), scratch in zip(planned, scratches)], jobs)
        finally:
            for scratch in scratches:
                sandbox.remove(scratch)
        return [reading(name, label, outcome, limits.wall_s)
                for (_, label, name, limits), outcome in zip(planned, outcomes)]


def check_file(path: Path, names: list[str] | None = None, label: str | None = None,
               options: dict[str, Any] | None = None,
               wall_s: float | None = None) -> list[Result]:
    """:func:`check_files` of one file, its rows named ``label`` (default the file name)."""
    return check_files([Path(path)], names, [label or shown(Path(path).name)], options, wall_s)


def labels(paths: list[Path]) -> list[str]:
    """Each file's row name: its file name, or the path as given where two names are alike
    (an FMU and its FMI 3.0 twin share the file name)."""
    names = [p.name for p in paths]
    return [shown(p.name if names.count(p.name) == 1 else str(p)) for p in paths]


def table(results: list[Result]) -> str:
    """FMU x check: pass / fail / skip, with the reasons below."""
    fmus = list(dict.fromkeys(r.fmu for r in results))
    checks = list(dict.fromkeys(r.check for r in results))
    cell = {(r.fmu, r.check): r for r in results}
    first = max(len("FMU"), *(len(n) for n in fmus))
    widths = [max(len(c), 4) for c in checks]
    header = "  ".join(["FMU".ljust(first)] + [c.ljust(w) for c, w in zip(checks, widths)])
    lines = [header.rstrip()]
    for fmu in fmus:
        lines.append("  ".join([fmu.ljust(first)] + [
            (cell[fmu, c].status if (fmu, c) in cell else "").ljust(w)
            for c, w in zip(checks, widths)]).rstrip())
    notes = [f"{r.fmu} {r.check}: {r.reason}" for r in results if r.reason]
    return "\n".join(lines + ([""] + notes if notes else []))
