"""The FMU's Linux binary: pythonfmu's library behind a small C adapter (this folder's C files).

pythonfmu 0.7.0's library leaves libpython to the host: a Python host has it,
any other host (fmusim, ecos, Dymola, a C++ master) fails to load the FMU
(``undefined symbol: _Py_NoneStruct``) or crashes, unless libpython is
preloaded for the whole tool, and then the interpreter finds its standard
library from the host's PATH. The adapter, compiled per FMU, becomes
``binaries/linux64/<model>.so`` and loads pythonfmu's library (renamed
``<model>_pythonfmu.so``, next to it) after starting the FMU's own Python,
isolated, from the runtime it is compiled with (harness/fmus/runtime.py); see
fmi2.c for what else it adds (refusals no host can turn into a crash,
GUID check, full resource-URI decoding, fmi2Error for refused calls, a clean
process exit).

The adapter is compiled from a version-neutral core (core.c) and the
layer of the FMU's FMI version (fmi2.c for FMI 2.0, fmi3.c for
FMI 3.0, in front of pythonfmu3's library, ``binaries/x86_64-linux/``).

Without a C compiler, or without the Python headers, the FMU keeps
pythonfmu's library as its binary (as before this adapter) and ``mrise build``
says so.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
import tempfile
from importlib import metadata
from pathlib import Path

from harness.fmus import runtime
from harness.fmus.runtime import Runtime
from harness.fmus.versions import BASE_MODULE, DEFAULT, FMI2, FMI3, FmiVersion, bundle_names
from mrise_fmu import interface

HERE = Path(__file__).parent
SOURCE = HERE / "fmi2.c"  # the FMI 2.0 layer
CORE = HERE / "core.c"
DIRECT = HERE / "direct.c"  # the direct value path, compiled with the core
# What the adapter is compiled from, per FMI version: the shared core and the version's layer.
LAYERS = {FMI2.name: SOURCE, FMI3.name: HERE / "fmi3.c"}
SOURCES = [CORE, DIRECT, HERE / "core.h", *LAYERS.values()]
LINUX_BINARIES = FMI2.binaries


def compiler() -> str | None:
    """The C compiler (``$CC``, else cc or gcc on the PATH), or None."""
    for name in (os.environ.get("CC"), "cc", "gcc"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def inner_name(model_identifier: str) -> str:
    """File name of pythonfmu's library inside an FMU that has the adapter."""
    return f"{model_identifier}_pythonfmu.so"


def _c_string(text: str) -> str:
    """``text`` as a C string literal (a -D value: one line, escapes for the rest)."""
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


# The contract's types and kinds as the letters of MRISE_VARIABLES (core.c).
TYPE_LETTERS = {"Real": "R", "Integer": "I", "Boolean": "B", "String": "S"}
KIND_LETTERS = {("parameter", "fixed"): "p", ("parameter", "tunable"): "t",
                ("input", "continuous"): "i", ("input", "discrete"): "i",
                ("output", "continuous"): "o", ("output", "discrete"): "o"}
# The types whose calls the FMI 3.0 layer passes on to pythonfmu3 (fmi3.c, FORWARDED).
FMI3_FORWARDED = {"Real", "Integer", "String"}
# FMI 3.0's independent variable, after the contract's ports (model_description3.py).
TIME = ("R", "x", "time")


def variable_table(component: interface.Component, fmi: FmiVersion = DEFAULT) -> tuple[str, str]:
    """MRISE_VARIABLES and MRISE_VARIABLE_NAMES of ``component`` for ``fmi``: two letters per
    value reference (its type and kind) and the names, one a line; FMI 3.0's ``time`` last,
    as the modelDescription.xml numbers them."""
    rows = []
    for port in component.ports:
        kind = KIND_LETTERS.get((port.causality, port.variability))
        if kind is None or port.type not in TYPE_LETTERS or (
                fmi is FMI3 and port.type not in FMI3_FORWARDED):
            raise ValueError(f"{component.name}.{port.name}: {port.type} {port.causality} "
                             f"{port.variability} has no place in the adapter's table")
        rows.append((TYPE_LETTERS[port.type], kind, port.name))
    if fmi is FMI3:
        rows.append(TIME)
    return "".join(t + k for t, k, _ in rows), "\n".join(name for _, _, name in rows)


def base_module(model_identifier: str, fmi: FmiVersion = DEFAULT) -> str:
    """The name of the slave base module inside FMU ``model_identifier`` (direct.c takes each
    new slave's values from its ADAPTER_HANDOFF)."""
    return bundle_names(interface.fmus()[model_identifier].script, fmi)[BASE_MODULE]


def missing_tools() -> str | None:
    """Why the adapter cannot be built here (no compiler, no Python headers), or None."""
    if compiler() is None:
        return "no C compiler (cc, gcc or $CC)"
    include = Path(sysconfig.get_paths()["include"])
    if not (include / "Python.h").exists():
        return f"no Python headers ({include}/Python.h)"
    return None


def fmi_headers(fmi: FmiVersion) -> list[Path]:
    """Header folders a layer needs beyond Python's: FMI 3.0's, as pythonfmu3 ships them (the
    FMI 2.0 layer declares its few types itself)."""
    if fmi is not FMI3:
        return []
    # The installed distribution's files, not `import pythonfmu3`: once an FMI 3.0 FMU has
    # run in this process, that import finds the copy the FMU carries in its resources.
    package = Path(str(metadata.distribution("pythonfmu3").locate_file("pythonfmu3")))
    return [package / "pythonfmu-export" / "src" / "fmi"]


def compile_adapter(model_identifier: str, guid: str, runtime: Runtime, out: Path,
                    fmi: FmiVersion = DEFAULT) -> str | None:
    """Compile the ``fmi`` adapter for one FMU into ``out``; the reason when it cannot be."""
    reason = missing_tools()
    if reason is not None:
        return reason
    cc = str(compiler())
    include = Path(sysconfig.get_paths()["include"])
    types, names = variable_table(interface.COMPONENTS[model_identifier], fmi)
    defines = {"MRISE_GUID": guid, "MRISE_MODEL": model_identifier,
               "MRISE_INNER": inner_name(model_identifier), "MRISE_RUNTIME": runtime.spec,
               "MRISE_VARIABLES": types, "MRISE_VARIABLE_NAMES": names,
               "MRISE_BASE": base_module(model_identifier, fmi)}
    command = [cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-Wall", "-Wextra",
               "-Wno-unused-parameter", f"-I{include}", *(f"-I{h}" for h in fmi_headers(fmi)),
               *(f"-D{k}={_c_string(v)}" for k, v in defines.items()),
               "-o", str(out), str(CORE), str(DIRECT), str(LAYERS[fmi.name]),
               "-ldl", "-lpthread", "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        return f"{Path(cc).name} failed: {done.stderr.strip()[:500]}"
    return None


def adapt_binaries(files: dict[str, bytes], model_identifier: str, guid: str,
                   runtime_kind: str, fmi: FmiVersion = DEFAULT) -> Runtime | str:
    """Put the adapter, and the runtime of ``runtime_kind`` it starts, into an FMU's ``files``.

    ``files`` maps archive names to contents and is changed in place. Returns
    the runtime when done, else why not (the FMU then stays as pythonfmu built it).
    """
    binary = f"{fmi.binaries}{model_identifier}.so"
    if binary not in files:
        return f"no {binary} in the FMU"
    reason = missing_tools()
    if reason is not None:
        return reason
    try:
        rt = runtime.runtime(runtime_kind)
    except RuntimeError as exc:
        return str(exc)
    with tempfile.TemporaryDirectory(prefix="mrise_shim_") as tmp:
        out = Path(tmp) / f"{model_identifier}.so"
        reason = compile_adapter(model_identifier, guid, rt, out, fmi)
        if reason is not None:
            return reason
        files[fmi.binaries + inner_name(model_identifier)] = files[binary]
        files[binary] = out.read_bytes()
    files.update(rt.files)
    return rt
