"""System description: which FMUs, their parameters, connections, inputs and the experiment.

A system is plain data (frozen dataclasses) loaded from a TOML file::

    [experiment]
    start = 0.0            # s
    stop = 50.0            # s
    step = 0.001           # s, the fixed communication step
    output_interval = 0.01 # s, a multiple of step
    algorithm = "gauss-seidel"   # or "jacobi"
    # order = ["controller", "plant", ...]  # optional explicit Gauss-Seidel order

    [[fmu]]
    name = "plant"                 # instance name, used in connections and overrides
    source = "QuadrotorPlant"      # a component of mrise_fmu.interface.COMPONENTS or a path
    parameters = { unc = 0.2 }
    start = { }                    # start values of other variables (e.g. inputs)
    unconnected = []               # inputs that keep their start value

    [[connection]]                 # optional: explicit connections
    from = "a.y"                   # replace the by-name default for input "b.u"
    to = "b.u"

    [[input]]                      # optional: external signals (CSV with a time column)
    fmu = "plant"
    file = "disturbance.csv"       # relative to the TOML file
    columns = ["d_x", "d_y"]       # optional: default = every column but time

By default every input of every FMU is connected to the output of the same
name of exactly one other FMU. An explicit connection or an external input
replaces the default for that input. Checking a system against the FMUs'
model descriptions is the job of :mod:`harness.cosim.wiring`; this module checks only
what it can without them (names, the time grid).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from mrise_fmu.errors import ParameterError
from mrise_fmu.scenario import check_grid

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

Algorithm = Literal["gauss-seidel", "jacobi"]
# A run that keeps its table holds every recorded row in memory (8 bytes per column: about
# 0.4 KB a row in the letter's system, so 2 GB at this bound); a longer recording is refused
# up front unless it is streamed (Master.run(sink=...), as `mrise run` runs).
MAX_RECORDED_ROWS = 5_000_000
Scalar = float | int | str | bool

ALGORITHMS: tuple[str, ...] = ("gauss-seidel", "jacobi")


class SystemDescriptionError(ValueError):
    """A system description is inconsistent; the message lists every problem found."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("invalid system description:\n  - " + "\n  - ".join(self.problems))

    def one_line(self) -> str:
        """Every problem on one line (what the command line prints)."""
        return "; ".join(self.problems)


@dataclass(frozen=True)
class Experiment:
    """The time grid t_n = start + n*step, n = 0..N, recorded every output_interval."""

    start: float = 0.0
    stop: float = 1.0
    step: float = 1e-3
    output_interval: float | None = None  # None: every step
    algorithm: Algorithm = "gauss-seidel"
    order: tuple[str, ...] | None = None  # explicit Gauss-Seidel order

    @property
    def n_steps(self) -> int:
        return int(round((self.stop - self.start) / self.step))

    @property
    def steps_per_output(self) -> int:
        interval = self.step if self.output_interval is None else self.output_interval
        return int(round(interval / self.step))

    def problems(self) -> list[str]:
        """What is wrong with the time grid (empty if nothing)."""
        out: list[str] = []
        values = {"start": self.start, "stop": self.stop, "step": self.step}
        if self.output_interval is not None:
            values["output_interval"] = self.output_interval
        for name, v in values.items():
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                out.append(f"experiment.{name} = {v!r} is not a finite number")
        if out:
            return out
        if self.step <= 0:
            out.append(f"experiment.step = {self.step} must be > 0")
        if self.stop <= self.start:
            out.append(f"experiment.stop = {self.stop} must be > start = {self.start}")
        if out:
            return out
        try:  # the core's rule, so a bad grid reads the same from any entry point
            check_grid(self.stop - self.start, self.step, self.output_interval)
        except ParameterError as exc:
            out.append(f"experiment.{exc.name}: {exc.reason}")
            return out
        if self.algorithm not in ALGORITHMS:
            out.append(f"experiment.algorithm = {self.algorithm!r} is not one of {ALGORITHMS}")
        return out

    @property
    def rows(self) -> int:
        """Rows a run records: every output interval, and the stop time."""
        every, n = self.steps_per_output, self.n_steps
        return n // every + (2 if n % every else 1)

    def memory_problems(self) -> list[str]:
        """Why the rows of a run of this grid cannot be held in memory (empty if they can):
        a run that keeps its table (no sink) is bounded, a streamed one is not."""
        rows = self.rows
        if rows <= MAX_RECORDED_ROWS:
            return []
        return [f"experiment records {rows:.4g} rows ({self.stop - self.start:g} s every "
                f"{self.step * self.steps_per_output:g} s), about {rows * 400 / 1e9:.3g} GB "
                f"held in memory; at most {MAX_RECORDED_ROWS:.0e} rows in memory: stream "
                "them to a sink (mrise run does), raise output_interval or shorten the "
                "horizon"]


@dataclass(frozen=True)
class FmuSpec:
    """One FMU instance of the system."""

    name: str
    source: str  # component name (interface.COMPONENTS) or path to a .fmu
    parameters: dict[str, Scalar] = field(default_factory=dict)
    start: dict[str, Scalar] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    """output src_fmu.src_var feeds input dst_fmu.dst_var."""

    src_fmu: str
    src_var: str
    dst_fmu: str
    dst_var: str

    def __str__(self) -> str:
        return f"{self.src_fmu}.{self.src_var} -> {self.dst_fmu}.{self.dst_var}"


@dataclass(frozen=True)
class InputSpec:
    """External signals for inputs of one FMU: a file (CSV) or an in-memory structured array.

    Columns are named after the FMU's inputs; the first column is time.
    """

    fmu: str
    file: Path | None = None
    signals: np.ndarray | None = field(default=None, compare=False)
    columns: tuple[str, ...] | None = None  # None: every column but time

    @property
    def label(self) -> str:
        return str(self.file) if self.file is not None else f"signals for {self.fmu}"


@dataclass(frozen=True)
class System:
    """FMUs, how they are wired and the experiment: everything a run needs."""

    fmus: tuple[FmuSpec, ...]
    experiment: Experiment = field(default_factory=Experiment)
    connections: tuple[Connection, ...] = ()
    inputs: tuple[InputSpec, ...] = ()
    unconnected: tuple[str, ...] = ()  # "fmu.input" that keep their start value
    base_dir: Path = field(default_factory=Path.cwd)  # relative paths resolve against it

    def fmu(self, name: str) -> FmuSpec:
        for f in self.fmus:
            if f.name == name:
                return f
        raise KeyError(f"system has no FMU named {name!r} (has {[f.name for f in self.fmus]})")

    def with_parameters(self, overrides: dict[str, dict[str, Scalar]]) -> System:
        """A copy with parameters overridden per FMU: ``{fmu_name: {param: value}}``."""
        names = {f.name for f in self.fmus}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise SystemDescriptionError(
                [f"override for unknown FMU {n!r} (system has {sorted(names)})" for n in unknown])
        fmus = tuple(replace(f, parameters={**f.parameters, **overrides.get(f.name, {})})
                     for f in self.fmus)
        return replace(self, fmus=fmus)

    def with_experiment(self, **changes: Any) -> System:
        """A copy with experiment fields changed (None values are ignored)."""
        changes = {k: v for k, v in changes.items() if v is not None}
        return replace(self, experiment=replace(self.experiment, **changes))

    def replace_fmu(self, name: str, **changes: Any) -> System:
        self.fmu(name)
        return replace(self, fmus=tuple(replace(f, **changes) if f.name == name else f
                                        for f in self.fmus))

    def without_fmu(self, name: str) -> System:
        self.fmu(name)
        return replace(self, fmus=tuple(f for f in self.fmus if f.name != name),
                       connections=tuple(c for c in self.connections
                                         if name not in (c.src_fmu, c.dst_fmu)),
                       inputs=tuple(i for i in self.inputs if i.fmu != name))

    def with_input(self, spec: InputSpec) -> System:
        return replace(self, inputs=self.inputs + (spec,))

    def problems(self) -> list[str]:
        """What is wrong without looking at the FMUs (empty if nothing)."""
        out = self.experiment.problems()
        names = [f.name for f in self.fmus]
        if not names:
            out.append("system has no FMU")
        for n in sorted({n for n in names if names.count(n) > 1}):
            out.append(f"FMU name {n!r} is used more than once")
        for n in names:
            if not n or "." in n:
                out.append(f"FMU name {n!r} must be non-empty and contain no '.'")
        known = set(names)
        for c in self.connections:
            for fmu in (c.src_fmu, c.dst_fmu):
                if fmu not in known:
                    out.append(f"connection {c}: unknown FMU {fmu!r}")
        for i in self.inputs:
            if i.fmu not in known:
                out.append(f"input {i.label}: unknown FMU {i.fmu!r}")
            if (i.file is None) == (i.signals is None):
                out.append(f"input for {i.fmu!r}: give exactly one of a file or signals")
        for u in self.unconnected:
            if u.split(".", 1)[0] not in known:
                out.append(f"unconnected {u!r}: unknown FMU")
        order = self.experiment.order
        if order is not None and sorted(order) != sorted(names):
            out.append(f"experiment.order {list(order)} must list every FMU exactly once "
                       f"({sorted(names)})")
        return out


# TOML loading ------------------------------------------------------------

def load_system(path: str | Path) -> System:
    """Read a system from a TOML file; raises SystemDescriptionError naming each problem."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except UnicodeDecodeError as exc:
        raise SystemDescriptionError([f"{path}: not UTF-8 text (byte {exc.start})"]) from None
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise SystemDescriptionError([f"{path}: {exc}"]) from None
    return system_from_mapping(data, base_dir=path.parent.resolve(), where=str(path))


_TOP_KEYS = {"experiment", "fmu", "connection", "input", "unconnected"}
_EXPERIMENT_KEYS = {"start", "stop", "step", "output_interval", "algorithm", "order"}
_FMU_KEYS = {"name", "source", "parameters", "start", "unconnected"}
_CONNECTION_KEYS = {"from", "to"}
_INPUT_KEYS = {"fmu", "file", "columns"}


def system_from_mapping(data: dict[str, Any], base_dir: Path, where: str = "system") -> System:
    """Build a System from the mapping of a TOML file (see the module docstring)."""
    problems: list[str] = []

    def unknown_keys(section: str, mapping: dict[str, Any], allowed: set[str]) -> None:
        for k in sorted(set(mapping) - allowed):
            problems.append(f"{where}: unknown key {k!r} in {section} "
                            f"(allowed: {sorted(allowed)})")

    unknown_keys("the top level", data, _TOP_KEYS)
    exp_data = data.get("experiment", {})
    unknown_keys("[experiment]", exp_data, _EXPERIMENT_KEYS)
    exp_fields = {k: v for k, v in exp_data.items() if k in _EXPERIMENT_KEYS}
    if "order" in exp_fields:
        exp_fields["order"] = tuple(exp_fields["order"])
    experiment = Experiment(**exp_fields)

    fmus, unconnected = [], list(data.get("unconnected", ()))
    for i, f in enumerate(data.get("fmu", [])):
        unknown_keys(f"[[fmu]] #{i + 1}", f, _FMU_KEYS)
        if "name" not in f or "source" not in f:
            problems.append(f"{where}: [[fmu]] #{i + 1} needs 'name' and 'source'")
            continue
        fmus.append(FmuSpec(f["name"], f["source"], dict(f.get("parameters", {})),
                            dict(f.get("start", {}))))
        unconnected += [f"{f['name']}.{v}" for v in f.get("unconnected", ())]

    connections = []
    for i, c in enumerate(data.get("connection", [])):
        unknown_keys(f"[[connection]] #{i + 1}", c, _CONNECTION_KEYS)
        try:
            src_fmu, src_var = _split(c["from"])
            dst_fmu, dst_var = _split(c["to"])
        except (KeyError, ValueError) as exc:
            problems.append(f"{where}: [[connection]] #{i + 1}: {exc}")
            continue
        connections.append(Connection(src_fmu, src_var, dst_fmu, dst_var))

    inputs = []
    for i, s in enumerate(data.get("input", [])):
        unknown_keys(f"[[input]] #{i + 1}", s, _INPUT_KEYS)
        if "fmu" not in s or "file" not in s:
            problems.append(f"{where}: [[input]] #{i + 1} needs 'fmu' and 'file'")
            continue
        cols = tuple(s["columns"]) if "columns" in s else None
        inputs.append(InputSpec(s["fmu"], base_dir / s["file"], columns=cols))

    if problems:
        raise SystemDescriptionError(problems)
    return System(tuple(fmus), experiment, tuple(connections), tuple(inputs),
                  tuple(unconnected), base_dir)


def _split(ref: str) -> tuple[str, str]:
    fmu, sep, var = str(ref).partition(".")
    if not sep or not fmu or not var:
        raise ValueError(f"{ref!r} is not of the form 'fmu.variable'")
    return fmu, var
