"""The FMU's Linux binary: pythonfmu's library behind a small C adapter (native_shim.c).

pythonfmu 0.7.0's library leaves libpython to the host: a Python host has it,
any other host (fmusim, ecos, Dymola, a C++ master) fails to load the FMU
(``undefined symbol: _Py_NoneStruct``) or crashes, unless libpython is
preloaded for the whole tool. Listing libpython as a dependency of that
library does not help: it then loads privately, and Python's own extension
modules no longer find its symbols. The adapter, compiled per FMU, becomes
``binaries/linux64/<model>.so`` and loads pythonfmu's library (renamed
``<model>_pythonfmu.so``, next to it) only after opening libpython with
``RTLD_GLOBAL``; see native_shim.c for what else it adds (GUID check, full
resource-URI decoding, fmi2Error for refused calls).

What such an FMU depends on: the libpython it was built with, at the same
absolute path (``libpython()``), with its standard library and numpy. A
Python host uses its own interpreter instead, as before.

Without a C compiler the FMU keeps pythonfmu's library as its binary (as
before this adapter) and ``mrise build`` says so.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
import tempfile
from pathlib import Path

SOURCE = Path(__file__).with_name("native_shim.c")
LINUX_BINARIES = "binaries/linux64/"


def libpython() -> Path:
    """The shared libpython of this interpreter (what a non-Python host must load)."""
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    candidates = [libdir / str(sysconfig.get_config_var(v) or "")
                  for v in ("INSTSONAME", "LDLIBRARY")]
    found = next((p for p in candidates if p.suffix != "" and ".so" in p.name and p.exists()),
                 None)
    if found is None:
        raise RuntimeError(f"no shared libpython in {libdir}: this Python was built without "
                           "--enable-shared, so no host can load it")
    return found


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
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def compile_adapter(model_identifier: str, guid: str, out: Path) -> str | None:
    """Compile the adapter for one FMU into ``out``; the reason when it cannot be built."""
    cc = compiler()
    if cc is None:
        return "no C compiler (cc, gcc or $CC)"
    try:
        python = libpython()
    except RuntimeError as exc:
        return str(exc)
    defines = {"MRISE_GUID": guid, "MRISE_LIBPYTHON": str(python),
               "MRISE_INNER": inner_name(model_identifier)}
    command = [cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-Wall",
               *(f"-D{k}={_c_string(v)}" for k, v in defines.items()),
               "-o", str(out), str(SOURCE), "-ldl", "-lpthread"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        return f"{Path(cc).name} failed: {done.stderr.strip()[:500]}"
    return None


def adapt_binaries(files: dict[str, bytes], model_identifier: str, guid: str) -> str | None:
    """Put the adapter in front of pythonfmu's Linux library in an FMU's ``files``.

    ``files`` maps archive names to contents and is changed in place. Returns
    None when done, else why not (the FMU then stays as pythonfmu built it).
    """
    binary = f"{LINUX_BINARIES}{model_identifier}.so"
    if binary not in files:
        return f"no {binary} in the FMU"
    with tempfile.TemporaryDirectory(prefix="mrise_shim_") as tmp:
        out = Path(tmp) / f"{model_identifier}.so"
        reason = compile_adapter(model_identifier, guid, out)
        if reason is not None:
            return reason
        files[LINUX_BINARIES + inner_name(model_identifier)] = files[binary]
        files[binary] = out.read_bytes()
    return None
