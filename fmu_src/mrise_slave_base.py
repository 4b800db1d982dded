"""The one FMI adapter shared by every slave: ports from the contract, core in, core out.

A slave subclass names its component (``component_name``, a key of
``interface.COMPONENTS``) and writes three small methods:

- ``build_core(p)``: the core object from the parameter values ``p`` (a dict);
  called in exit_initialization_mode, so parameters set in initialisation apply;
- ``initial_outputs()``: the outputs at the start time;
- ``step_core(t, h, inputs)``: advance the core over [t, t+h] with the inputs
  (values at t, contract order) and return the outputs (contract order).

Everything FMI-specific lives here once: registration, error reporting, FMU
state, the calls FMI forbids (``refuse``), and the hot path of
fmi2GetReal/fmi2SetReal/fmi2DoStep (see ``CoreSlave.get_real``). In a built
FMU this module and ``mrise_fmu`` are bundled under names unique to that FMU
(see harness/fmus/build.py), so several FMUs in one process never share or shadow
each other's code.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import weakref
from typing import Any, ClassVar

# pythonfmu (FMI 2.0) or pythonfmu3 (FMI 3.0), whichever the build staged (mrise_binding).
from mrise_binding import (
    CALL_PREFIX,
    CALL_TYPES,
    STATE,
    TIME_VARIABLE,
    VARIABLE_TYPES,
    Causality,
    Initial,
    Slave,
    Status,
    Variability,
)

from mrise_fmu import __version__, components, interface
from mrise_fmu.errors import DomainError, ParameterError

# Log category of a call the slave refuses and leaves without effect. pythonfmu
# can only answer a Python call with fmi2OK, fmi2Discard (do_step returns
# False) or fmi2Fatal (an exception, which also releases the slave); the
# FMU's native adapter (harness/fmus/adapter/fmi2.c) turns a call that logged this
# category into fmi2Error. Without the adapter (an FMU built with no C
# compiler, the Windows binary) such a doStep returns fmi2Discard and such a
# set call fmi2OK, with the same logged error and the same (absent) effect.
REFUSED = "mrise.refused"

# How far a doStep's currentCommunicationPoint may be from the FMU's time:
# round-off of a master's time sum, never a skipped or repeated step.
TIME_ROUND_OFF = 1e-9
_INF = math.inf
isfinite = math.isfinite  # one global look-up on the hot path, not two

# Start values baked into a copy of the FMU (harness/interop/fmu_copy.py, used by
# `mrise ssp`): applied at instantiation, so that an importer that applies no
# parameter file still runs the copy's experiment.
START_VALUES = "start_values.json"

_CASTS = {"Real": float, "Integer": int, "String": str, "Boolean": bool}
_ZEROS = {"Real": 0.0, "Integer": 0, "Boolean": False, "String": ""}  # what a bad reference reads

# pythonfmu 0.7.0's instantiation (findClass) re-runs the slave script in the
# script module's namespace and then releases that namespace, a borrowed
# reference, once per fmi2Instantiate. Unbalanced, the module's dict is freed
# after a few instances ("module has no attribute ..." or a crash). Each slave
# script calls pin_module_globals(globals()) at its top level, which runs at
# every instantiation too and adds the reference that is taken away.
_PINNED_NAMESPACES: list[dict] = []

# The native adapter's direct value path (harness/fmus/adapter/direct.c): each new slave
# leaves a weak reference to itself here under its thread's id, and the adapter takes it on
# that thread as soon as pythonfmu's instantiation or reset returns, to read and write the
# slave's value list itself in step mode. Without the adapter an entry stays per thread,
# replaced by the next slave made there; a weak reference keeps no slave alive.
ADAPTER_HANDOFF: dict[int, weakref.ref] = {}


def pin_module_globals(namespace: dict) -> None:
    """Hold one reference to a slave script's namespace per run of the script."""
    _PINNED_NAMESPACES.append(namespace)


def first_definition(namespace: dict, cls: type) -> type:
    """The slave class of the script's first run, for every later run.

    Those re-runs (see _PINNED_NAMESPACES) define the class again, and
    pythonfmu 0.7.0 keeps a list of each new class's MRO that it never
    releases: without this, every fmi2Instantiate leaves a class object with
    its methods behind (~2.5 KiB). Binding the name to the first class leaves
    the new one unreferenced, so the garbage collector frees it.
    """
    return namespace.setdefault(f"_first_{cls.__name__}", cls)


def _non_finite(kind: str, names: tuple[str, ...], values) -> str | None:
    """"input 'U1' is not finite (nan)": the first of ``values`` that is NaN or infinite,
    named, or None."""
    bad = next((k for k, v in enumerate(values) if not math.isfinite(v)), None)
    return None if bad is None else f"{kind} {names[bad]!r} is not finite ({values[bad]!r})"


def _span(component: interface.Component, causality: str) -> slice:
    """The value references of one causality, which the contract registers as one block."""
    refs = [i for i, p in enumerate(component.ports) if p.causality == causality]
    if not refs:
        return slice(0, 0)
    if refs != list(range(refs[0], refs[-1] + 1)):
        raise TypeError(f"{component.name}: the {causality}s are not contiguous in "
                        "interface.py; the slave reads them as one slice")
    return slice(refs[0], refs[-1] + 1)


class _Layout:
    """What every instance of one component shares, made once per component: its ports,
    the input names, the value reference of each name, the input and output blocks (slices
    of the value list) and the references the fast paths serve: any Real for fmi2GetReal,
    Real inputs for fmi2SetReal (parameters go through the setter, which refuses them
    after initialisation), and all inputs (outputs) in contract order, as a master exchanges
    them.

    Kept off the instance on purpose: pythonfmu's base class gives an instance 13 to 16
    attributes, and an instance of more than 30 loses CPython 3.11's specialised attribute
    and method look-ups (its dictionary stops sharing keys), which made every slave call
    on the hot path several times dearer."""

    __slots__ = ("ports", "inputs", "outputs", "index", "in_", "out", "n_out", "reals",
                 "real_inputs", "in_vrs", "out_vrs")

    def __init__(self, component: interface.Component) -> None:
        self.ports = component.ports
        self.inputs = tuple(p.name for p in component.inputs)
        self.outputs = tuple(p.name for p in component.outputs)
        self.index = {port.name: vr for vr, port in enumerate(component.ports)}
        self.in_ = _span(component, "input")
        self.out = _span(component, "output")
        self.n_out = self.out.stop - self.out.start
        self.reals = frozenset(i for i, p in enumerate(component.ports) if p.type == "Real")
        self.real_inputs = frozenset(i for i, p in enumerate(component.ports)
                                     if p.type == "Real" and p.causality == "input")
        in_vrs = list(range(self.in_.start, self.in_.stop))
        out_vrs = list(range(self.out.start, self.out.stop))
        self.in_vrs = in_vrs if self.real_inputs.issuperset(in_vrs) else None
        self.out_vrs = out_vrs if self.reals.issuperset(out_vrs) else None


_LAYOUTS: dict[str, _Layout] = {}


def _layout_of(name: str) -> _Layout:
    layout = _LAYOUTS.get(name)
    if layout is None:
        layout = _LAYOUTS[name] = _Layout(interface.COMPONENTS[name])
    return layout


class CoreSlave(Slave):
    """Base class of the mrise slaves; not an FMU by itself."""

    component_name: ClassVar[str] = ""
    author = "mrise-fmu"
    license = "MIT"
    version = __version__

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        # pythonfmu 0.7.0 puts the resources folder on sys.path at every
        # fmi2Instantiate and never takes it off: keep one entry.
        while self.resources and sys.path.count(self.resources) > 1:
            sys.path.remove(self.resources)
        component = interface.COMPONENTS[self.component_name]
        self.description = component.description
        self._layout = _layout_of(self.component_name)
        # Every variable's value, indexed by value reference (= registration order):
        # the FMI calls read and write this one list, no per-variable callbacks.
        self._values: list[float | int | str] = [
            _CASTS[port.type](port.start if port.start is not None else 0)
            for port in component.ports]
        for port in component.ports:
            self.register_variable(self._variable(port))
        self._apply_baked_start_values()
        # The instance's own state; everything shared by the component is self._layout.
        self._core: Any = None
        self._start_time = 0.0
        self._move_to(0.0)  # the FMU's time: where the next doStep must start
        self._initialized = False
        self._failure: str | None = None  # why the instance cannot step any more
        self._init_failure = ""  # why the last fmi2ExitInitializationMode was refused
        ADAPTER_HANDOFF[threading.get_ident()] = weakref.ref(self)

    # -- registration --------------------------------------------------------

    def _apply_baked_start_values(self) -> None:
        path = os.path.join(self.resources or "", START_VALUES)
        if not self.resources or not os.path.isfile(path):
            return
        with open(path, encoding="utf-8") as fh:
            for name, value in json.load(fh).items():
                vr = self._layout.index[name]
                self._values[vr] = _CASTS[self._layout.ports[vr].type](value)

    def _variable(self, port: interface.Port) -> Any:
        values, vr = self._values, self._layout.index[port.name]
        kwargs: dict[str, Any] = {
            "causality": getattr(Causality, port.causality),
            "variability": getattr(Variability, port.variability),
            "description": port.description,
            "getter": lambda: values[vr],
            # The FMI calls never reach it (CoreSlave.set_* serve them); it keeps any
            # other caller on the same checks.
            "setter": lambda value: self._checked_set([vr], [value], port.type),
        }
        if port.causality == "parameter":
            kwargs["initial"] = Initial.exact
        elif port.causality == "output":
            kwargs["initial"] = Initial.calculated
        return VARIABLE_TYPES[port.type](port.name, **kwargs)

    def parameters(self) -> dict[str, float | int | str]:
        """Current parameter values by name."""
        return {p.name: self._values[i] for i, p in enumerate(self._layout.ports)
                if p.causality == "parameter"}

    # -- fmi2Get* / fmi2Set* ----------------------------------------------------
    # pythonfmu's C wrapper calls these once per FMI call with lists of value
    # references. Its own versions call a getter or setter lambda and an
    # isinstance check per variable (87 values per step in the letter's loop,
    # 40 % of the co-simulation's wall time), and raise on a bad reference, which
    # pythonfmu 0.7.0 turns into fmi2Fatal and a released instance. So the common
    # cases are served from the value list, and everything else takes the slow
    # path of _checked_get / _checked_set, which refuses a host's error (logged,
    # nothing changed, a list of the right length) and never raises.

    def get_real(self, vrs: list[int]) -> list[float]:
        if not self._initialized:  # in initialisation: the outputs for the values set so far
            self._preview_outputs()
        layout = self._layout
        if vrs == layout.out_vrs:  # a master reading all outputs in order: one slice
            return self._values[layout.out]
        if layout.reals.issuperset(vrs):
            values = self._values
            return [values[vr] for vr in vrs]  # the C side needs a list
        return self._checked_get(vrs, "Real")

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        layout = self._layout
        if vrs == layout.in_vrs and len(values) == len(vrs):  # all inputs in order
            self._values[layout.in_] = values
        elif layout.real_inputs.issuperset(vrs) and len(values) == len(vrs):
            own = self._values
            for vr, value in zip(vrs, values):  # floats made from C doubles: no cast
                own[vr] = value
        else:
            self._checked_set(vrs, values, "Real")

    def get_integer(self, vrs: list[int]) -> list[int]:
        return self._checked_get(vrs, "Integer")

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._checked_get(vrs, "Boolean")

    def get_string(self, vrs: list[int]) -> list[str]:
        return self._checked_get(vrs, "String")

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._checked_set(vrs, values, "Integer")

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._checked_set(vrs, values, "Boolean")

    def set_string(self, vrs: list[int], values: list[str]) -> None:
        self._checked_set(vrs, values, "String")

    def _port_of(self, vr: object, type_: str) -> tuple[interface.Port | None, str]:
        """The port of value reference ``vr`` if it has type ``type_``; else why not."""
        ports = self._layout.ports
        if not isinstance(vr, int) or not 0 <= vr < len(ports):
            return None, f"value reference {vr!r} is not a variable of this FMU"
        port = ports[vr]
        if port.type != type_:
            return None, f"variable {port.name!r} (value reference {vr}) is of type " \
                f"{port.type}, not {type_}"
        return port, ""

    def _checked_get(self, vrs: list[int], type_: str) -> list[Any]:
        """The values of ``vrs``; a bad reference reads as zero of its type, refused."""
        zero = _ZEROS[type_]
        out: list[Any] = []
        problems: list[str] = []
        time = len(self._layout.ports) if TIME_VARIABLE and type_ == "Real" else None
        for vr in vrs:
            if vr == time:  # FMI 3.0's independent variable: where the next step starts
                out.append(float(self._time))
                continue
            port, reason = self._port_of(vr, type_)
            if port is None:
                problems.append(reason)
                out.append(zero)
            else:
                out.append(self._values[vr])
        if problems:
            self.refuse(f"{CALL_PREFIX}Get{CALL_TYPES[type_]}: {'; '.join(problems)}")
        return out

    def _checked_set(self, vrs: list[int], values: list[Any], type_: str) -> None:
        """Set ``vrs`` to ``values`` if every one may be set to its value; else none is."""
        if len(values) != len(vrs):
            self.refuse(f"{CALL_PREFIX}Set{CALL_TYPES[type_]}: {len(vrs)} value references, "
                        f"{len(values)} values; nothing set")
            return
        problems: list[str] = []
        for vr, value in zip(vrs, values):
            port, reason = self._port_of(vr, type_)
            if port is not None:
                reason = self._set_refusal(port, value)
            if reason:
                problems.append(reason)
        if problems:
            self.refuse(f"{CALL_PREFIX}Set{CALL_TYPES[type_]}: {'; '.join(problems)}; nothing set")
            return
        cast = _CASTS[type_]
        for vr, value in zip(vrs, values):
            self._values[vr] = cast(value)

    def _set_refusal(self, port: interface.Port, value: Any) -> str:
        """Why ``port`` may not be set to ``value`` now ('' if it may)."""
        if port.causality == "output":
            # FMI 2.0.4, 2.2.7: fmi2Set* is not allowed on a calculated output.
            return f"variable {port.name!r} is an output, it cannot be set"
        if self._initialized and port.causality == "parameter":
            # FMI 2.0.4, 4.2.4 (state machine of Co-Simulation): after
            # fmi2ExitInitializationMode, fmi2Set* is allowed for inputs and tunable
            # parameters only; every parameter here is fixed (2.2.7). The core was built
            # with the old value, so the FMU keeps reporting that one.
            return f"parameter {port.name!r} is fixed after initialisation; {value!r} ignored"
        if port.causality == "parameter":
            return port.refusal(value) or ""
        return ""

    # -- to be provided by each slave ---------------------------------------

    def build_core(self, p: dict[str, Any]) -> Any:
        raise NotImplementedError

    def initial_outputs(self) -> tuple[float, ...]:
        raise NotImplementedError

    def step_core(self, t: float, h: float, inputs: list[float]) -> tuple[float, ...]:
        raise NotImplementedError

    # -- FMI life cycle -----------------------------------------------------

    def refuse(self, reason: str) -> None:
        """Log why a call is refused (the adapter then returns fmi2Error); change nothing."""
        self.log(f"{self.component_name}: {reason}", Status.error, REFUSED)

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        self._start_time = float(start_time)
        self._move_to(self._start_time)

    def _preview_outputs(self) -> None:
        """Outputs at the start time from the parameters and inputs set so far.

        FMI 2.0 (3.2.3, 4.2.4) lets a master read calculated outputs in
        initialisation mode, which is how it propagates start values between
        FMUs before any of them leaves it. A parameter set that cannot build a
        core keeps the previous values here; exit_initialization_mode reports it.
        """
        try:
            self._core = self.build_core(self.parameters())
            outputs = self.initial_outputs()
            if self._numbers_refusal(outputs) is None:  # else: exit_initialization_mode says
                self._write(outputs)
        except Exception:  # noqa: BLE001, S110 - reported by exit_initialization_mode
            pass

    def exit_initialization_mode(self) -> None:
        """Build the core from the parameters; refused (nothing initialised) if it cannot.

        A value the core refuses (its ParameterError names the parameter) is
        refused with the reason: the adapter answers fmi2Error, which leaves the
        instance in the error state (FMI 2.0.4, 2.1.3): a state saved before, or a
        reset, lets the host set a valid value and try again. Raising would give
        fmi2Fatal instead.
        """
        try:
            self._core = self.build_core(self.parameters())
            outputs = self.initial_outputs()
            reason = self._numbers_refusal(outputs)
            if reason is None:
                self._write(outputs)
        except Exception as exc:  # noqa: BLE001 - every failure must reach the importer's log
            reason = str(exc) if isinstance(exc, ParameterError) else repr(exc)
        if reason is not None:
            self._core = None
            self._init_failure = f"initialisation failed: {reason}"
            self.refuse(f"{self._init_failure}; nothing initialised")
            return
        self._init_failure = ""
        self._initialized = True

    def do_step(self, current_time: float, step_size: float) -> bool:
        """One communication step; False (fmi2Discard) with a logged reason on failure.

        Returning False rather than raising keeps the instance alive and its
        state untouched, so a master can report, restore a saved state, or stop.
        The rules a step must pass (:meth:`_step_refusal`) are one condition here, so that
        a step that passes them costs a few comparisons; one that does not is refused by
        the rule it breaks.
        """
        if not (self._failure is None and self._initialized and 0.0 < step_size < _INF
                and -self._slack <= current_time - self._time <= self._slack):
            refusal = self._step_refusal(current_time, step_size)
            if refusal is not None:
                refusal()
                return False
        values, layout = self._values, self._layout
        inputs = values[layout.in_]  # a fresh list: the core may keep it
        # One sum catches any NaN or inf; only then look for the culprit (a sum
        # of huge finite inputs can overflow, so that is checked as well).
        if not isfinite(sum(inputs)) and not self._inputs_finite(inputs, current_time):
            return False
        try:
            outputs = self.step_core(current_time, step_size, inputs)
        except DomainError as exc:
            self._failure = f"{self.component_name}: stopped: {exc}"
            self.log(self._failure, Status.error)
            return False
        except Exception as exc:  # noqa: BLE001 - raising would report fmi2Fatal and free the slave
            self._failure = f"{self.component_name}: stopped at t = {current_time:.6g} s: {exc!r}"
            self.log(self._failure, Status.error)
            return False
        # The same sum for the outputs: a step never hands on a NaN or an infinity (huge
        # finite inputs can give one); the core went there, so the FMU stops.
        if not isfinite(sum(outputs)) and (refusal := self._numbers_refusal(outputs)):
            self._failure = f"{self.component_name}: stopped at t = {current_time:.6g} s: {refusal}"
            self.log(self._failure, Status.error)
            return False
        if len(outputs) != layout.n_out:  # as _write, inlined on the hot path
            self._write(outputs)
        values[layout.out] = outputs
        self._move_to(current_time + step_size)
        return True

    def _step_refusal(self, current_time: float, step_size: float):
        """The first rule of a doStep that (current_time, step_size) breaks, as the call
        that logs it, or None: stopped by an earlier failure, before initialisation, a step
        size that is not a finite number > 0, a communication point that is not a finite
        number or not where the FMU is (within TIME_ROUND_OFF)."""
        if self._failure is not None:
            return lambda: self.log(self._failure, Status.error)
        if not self._initialized:
            return lambda: self.refuse(
                "doStep before initialisation"
                + (f" ({self._init_failure})" if self._init_failure else ""))
        if not (math.isfinite(step_size) and step_size > 0.0):
            return lambda: self.refuse(f"doStep with communicationStepSize = {step_size!r}: it "
                                       "must be a finite number > 0; nothing advanced")
        if not math.isfinite(current_time):
            return lambda: self.refuse(f"doStep from currentCommunicationPoint = "
                                       f"{current_time!r}: it must be a finite number; "
                                       "nothing advanced")
        if abs(current_time - self._time) > TIME_ROUND_OFF * max(1.0, abs(self._time)):
            return lambda: self.refuse(f"doStep from currentCommunicationPoint = "
                                       f"{current_time!r} s, but the FMU is at t = "
                                       f"{self._time!r} s; nothing advanced")
        return None

    def _move_to(self, time: float) -> None:
        """The FMU's time, and the slack a doStep's communication point may have from it:
        TIME_ROUND_OFF * max(1, |time|), computed once here, not at every step's check."""
        self._time = time
        self._slack = TIME_ROUND_OFF * (time if time > 1.0 else -time if time < -1.0 else 1.0)

    def _inputs_finite(self, inputs: list[float], current_time: float) -> bool:
        """False, with the culprit logged, if an input is NaN or infinite (the step is then
        refused); True if they only summed to an overflow."""
        reason = _non_finite("input", self._layout.inputs, inputs)
        if reason is None:
            return True
        self.log(f"{self.component_name}: {reason} at t = {current_time:.6g} s; step refused",
                 Status.error)
        return False

    def _numbers_refusal(self, outputs: tuple[float, ...]) -> str | None:
        """Why the inputs set or the outputs computed from them may not be used (the first
        input, else the first output, that is NaN or infinite), or None. The one rule of
        initialisation and of every step: an FMU never answers with a non-finite output."""
        layout = self._layout
        reason = _non_finite("input", layout.inputs, self._values[layout.in_])
        if reason is None:
            reason = _non_finite("output", layout.outputs, outputs)
            if reason is not None:
                reason += " from the inputs set"
        return reason

    def _write(self, outputs: tuple[float, ...]) -> None:
        # The cores return Python floats (docs/CORE-API.md): one slice assignment.
        layout = self._layout
        if len(outputs) != layout.n_out:  # a slice assignment would resize the list
            raise ValueError(f"{self.component_name}: {len(outputs)} outputs, "
                             f"expected {layout.n_out}")
        self._values[layout.out] = outputs

    # -- FMU state ------------------------------------------------------------

    def core_state(self) -> list[float]:
        """The core's hidden state (empty for stateless cores)."""
        get = getattr(self._core, "get_state", None)
        return list(get()) if get is not None else []

    @staticmethod
    def _fmu_state_from_bytes(state: bytes) -> Any:
        """pythonfmu's decoding of a serialised state, which raises (fmi2Fatal) on bytes that
        are not JSON: None instead, which _set_fmu_state refuses. The adapter checks the bytes
        (its header and checksum) before they get here; this is for bytes made to pass it,
        and for an FMU without the adapter."""
        try:
            return json.loads(state.decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            return None

    def _get_fmu_state(self) -> dict[str, Any]:
        """Every variable plus the core's hidden state; plain JSON types, copied."""
        return {
            "values": dict(zip(self._layout.index, self._values)),
            "core": self.core_state() if self._core is not None else None,
            "start_time": self._start_time,
            "time": self._time,
            "initialized": self._initialized,
            "failure": self._failure,
        }

    def _set_fmu_state(self, state: dict[str, Any]) -> None:
        """Restore a state of ``_get_fmu_state``; a state that is not one is refused."""
        try:
            index, ports = self._layout.index, self._layout.ports
            values = {index[name]: _CASTS[ports[index[name]].type](value)
                      for name, value in state["values"].items()}
            restored = (float(state["start_time"]), float(state["time"]),
                        bool(state["initialized"]), state["failure"], state["core"])
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            self.refuse(f"{CALL_PREFIX}Set{STATE}: not a state of this FMU ({exc!r}); "
                        "nothing changed")
            return
        self._restore(values, *restored)

    def _restore(self, values: dict[int, Any], start_time: float, time: float,
                 initialized: bool, failure: str | None, core: list[float] | None) -> None:
        for vr, value in values.items():
            self._values[vr] = value
        self._start_time = start_time
        self._move_to(time)
        self._initialized, self._failure = initialized, failure
        if core is None:
            self._core = None
            return
        # Rebuild from the saved parameters: the state may come from another
        # instance (deserialised), and the core's constants derive from them.
        self._core = self.build_core(self.parameters())
        if core:
            self._core.set_state(core)


class ControllerSlave(CoreSlave):
    """Every controller: gains, nominal body and T_s in, (commands, diagnostics) out.

    The outputs are discrete, sampled on the controller's own grid t0 + n T_s
    (mrise_fmu.sampling): do_step(t, h) takes each instant in [t, t + h) with the plant
    outputs and the reference set at t, and outputs the command held from the last; a
    step that holds no instant keeps the outputs. Before the first step they hold the
    core's hover command.
    """

    law: ClassVar[str] = ""
    _N_MEASUREMENT: ClassVar[int] = len(interface.PLANT_STATE)

    def build_core(self, p: dict[str, Any]) -> Any:
        return components.build_controller(self.law, p)

    def initial_outputs(self) -> tuple[float, ...]:
        return self._core.initial_output()

    def step_core(self, t: float, h: float, inputs: list[float]) -> tuple[float, ...]:
        n = self._N_MEASUREMENT
        return self._core.update(t, h, inputs[:n], inputs[n:])
