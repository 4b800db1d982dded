"""Run an SSP archive as fmu-manipulation-toolbox's FMU container, in fmpy.

fmu-manipulation-toolbox (PyPI, BSD-2) builds a *container*: one FMI 2.0
co-simulation FMU that embeds other FMUs and runs them with its own
fixed-step master, a C library shipped in the package for linux64, win64
and darwin64. `build_container` makes one from ``mrise ssp``'s archive
(the toolbox reads the SSD and takes the FMU copies); the container applies
no ``.ssv`` file, so the start values baked into the copies
(harness.interop.fmu_copy) are the experiment.

What the container's master does (version 2.0; its builder is Python, and
the tests check the result against ours bit for bit):

- initialisation: every embedded FMU is initialised once, in the topological
  order of the links, a loop being cut before its first FMU in the SSD (that
  FMU is initialised without what the loop gives its inputs); after
  initialisation every link carries its producer's outputs. ``mrise ssp``
  lists the controller first, so the cut falls where no start output depends
  on an input (harness.interop.ssp).
- each step, in the default (parallel) mode: every FMU's inputs from the
  links, then every doStep, then every output into the links: Jacobi. In the
  sequential mode, one FMU after the other in the SSD's order, each with the
  outputs just computed: Gauss-Seidel in our master's order. The time is
  ``t0 + n*h`` (no sum).

Two things of the toolbox's SSP reader are worked around here: it exposes no
port of the embedded FMUs (the archive has no system connectors, and it turns
the automatic outputs off), so every Real output of every component is
exposed, named ``<component>_<variable>`` (``plant.x`` is the container's own
name for the link from that output); and it ignores the sequential option, so
that is set on the parsed system.

The result has the row convention of harness.cosim.recorder and the column
names of our master's table (harness.cosim.recorder.column_names): a row
after initialisation at t0, then one per communication step.
"""

from __future__ import annotations

import importlib.util
import logging
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.cosim.fmi_api import contract_type
from harness.cosim.recorder import column_names

_BINARY = {"linux64": "container.so", "win64": "container.dll", "darwin64": "container.dylib"}


def missing_requirement() -> str | None:
    """Why the container cannot run here (no toolbox, no binary for this platform), or None."""
    spec = importlib.util.find_spec("fmu_manipulation_toolbox")
    if spec is None or spec.origin is None:
        return "fmu-manipulation-toolbox not installed (pip install fmu-manipulation-toolbox)"
    from fmpy import platform

    binary = _BINARY.get(platform)
    resources = Path(spec.origin).parent / "resources" / platform
    if binary is None or not (resources / binary).is_file():
        return (f"fmu-manipulation-toolbox ships no container binary for {platform} "
                f"(looked for {resources / str(binary)})")
    return None


@dataclass(frozen=True)
class Container:
    """A built container and what each of its outputs is: exposed name -> (component, output)."""

    path: Path
    outputs: dict[str, tuple[str, str]]


def build_container(ssp: Path, workdir: Path, step: float, sequential: bool = False,
                    fmi_version: int = 2) -> Container:
    """The container FMU of the archive `ssp`, built in `workdir` (which it fills), with an
    FMI ``fmi_version`` (2 or 3) interface; it embeds the archive's FMUs whatever theirs."""
    from fmpy import read_model_description
    from fmu_manipulation_toolbox.assembly import Assembly

    workdir.mkdir(parents=True, exist_ok=True)
    local = Path(shutil.copy(ssp, workdir / Path(ssp).name))
    # The toolbox logs its progress (and that its SSP reader is "alpha") as warnings.
    logging.getLogger("fmu_manipulation_toolbox").setLevel(logging.ERROR)
    assembly = Assembly(local.name, fmu_directory=workdir, default_step_size=step)
    system = assembly.root
    system.sequential = sequential
    outputs: dict[str, tuple[str, str]] = {}
    for fmu in system.fmu_names_list:
        component = Path(fmu).stem  # the SSD's component name: resources/<component>.fmu
        md = read_model_description(str(workdir / system.fmu_path(fmu)), validate=False)
        for v in md.modelVariables:
            if v.causality == "output" and contract_type(v) == "Real":
                exposed = f"{component}_{v.name}"
                system.add_output(fmu, v.name, exposed)
                outputs[exposed] = (component, v.name)
    assembly.make_fmu(fmi_version=fmi_version)
    return Container(workdir / system.name, outputs)


def run_container(container: Container, stop_time: float, step: float,
                  start_time: float = 0.0) -> np.ndarray:
    """Run the container in fmpy, one communication step of `step`; our master's columns."""
    from fmpy import simulate_fmu

    exposed = list(container.outputs)
    raw = simulate_fmu(str(container.path), start_time=start_time, stop_time=stop_time,
                       step_size=step, output_interval=step, output=exposed)
    names = ["time"] + column_names([container.outputs[e] for e in exposed])
    table = np.empty(len(raw), dtype=[(n, np.float64) for n in names])
    table["time"] = raw["time"]
    for name, column in zip(exposed, names[1:]):
        table[column] = raw[name]
    return table
