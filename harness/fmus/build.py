"""``mrise build``: the FMUs from fmu_src/, with the core bundled inside each.

Module names in one process. Every pythonfmu FMU in a process runs in the
same interpreter and imports its code by module name, so two FMUs bundling a
package of the same name share whichever copy was imported first: in a Python
host that may even be the host's own ``mrise_fmu``, not the one the FMU was
built from, and once the FMU that provided it is freed and its folder
deleted, a later import from that package fails. So the build renames what it
bundles, per FMU: for the script ``mrise_quadrotor_plant.py`` the core goes in
as ``mrise_quadrotor_plant_core`` and the slave base as
``mrise_quadrotor_plant_base``, with the import statements rewritten. No two
FMUs share a module, and no FMU can pick up the host's ``mrise_fmu``.

On Linux the FMU's binary is a small C adapter in front of pythonfmu's
library (harness/fmus/adapter/__init__.py), and the FMU carries the Python the
adapter starts outside a Python process (harness/fmus/runtime.py; ``--runtime
host`` names the build's instead), so that any host loads it with nothing set
up. pythonfmu's Windows library is left out: it was never run, and it would
need a Python installed on the host; the FMUs are Linux x86-64 only.
``mrise env`` prints the environment for an FMU built without a C compiler.
"""

from __future__ import annotations

import ast
import importlib
import re
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from importlib import resources
from pathlib import Path

from harness.fmus import adapter, archive, documentation, elf, runtime, workdirs
from harness.fmus.model_description import CAPABILITIES, patch_model_description
from harness.fmus.model_description3 import patch_model_description3
from harness.fmus.versions import (
    BASE_MODULE,
    BINDING_MODULE,
    DEFAULT,
    FMI3,
    FmiVersion,
    bundle_names,
)
from mrise_fmu import interface

# The sources an FMU is made from are package data, found the same way in a source tree
# and in an installed (non-editable) package; they sit side by side under ROOT.
FMU_SRC = Path(str(resources.files("fmu_src")))
CORE_PACKAGE = Path(str(resources.files("mrise_fmu")))
ROOT = FMU_SRC.parent

# An FMI 3.0 FMU's entry script: pythonfmu3 finds the slave class by a regular expression
# on the script's text (a class whose bases name Fmi3Slave), not by its type, so the slave
# of the FMI 2.0 script is named here once more with pythonfmu3's class among its bases.
FMI3_ENTRY_SCRIPT = '''"""{fmu} FMU, FMI 3.0: the slave of {script} on pythonfmu3."""

from __future__ import annotations

from {binding} import Fmi3Slave
from {module} import {fmu} as _Slave


class {fmu}(_Slave, Fmi3Slave):
    pass
'''

# A controller FMU's script: the same ControllerSlave for every law of the registry.
CONTROLLER_SCRIPT = '''"""{fmu} FMU: {description}."""

from __future__ import annotations

import mrise_slave_base as base

# Module imports only, no class names: pythonfmu 0.7.0 re-runs this script at
# every fmi2Instantiate and leaks a little for each class it finds in it
# (see mrise_slave_base.first_definition).
base.pin_module_globals(globals())  # works around pythonfmu 0.7.0, see mrise_slave_base


class {fmu}(base.ControllerSlave):
    component_name = "{fmu}"
    law = "{law}"


{fmu} = base.first_definition(globals(), {fmu})  # see mrise_slave_base
'''


def fmu_names() -> list[str]:
    """The FMUs `mrise build` makes, in the registry's order (mrise_fmu.interface.fmus)."""
    return list(interface.fmus())


def script_source(name: str) -> tuple[str, str]:
    """(file name, source) of the slave script of FMU `name`."""
    fmu = interface.fmus()[name]
    if fmu.generated:
        return fmu.script, CONTROLLER_SCRIPT.format(fmu=name, law=fmu.law,
                                                    description=fmu.component.description)
    return fmu.script, (FMU_SRC / fmu.script).read_text()


def write_script(name: str, folder: Path) -> Path:
    """Write the (unrenamed) slave script of FMU `name` into `folder`; its path."""
    script, source = script_source(name)
    path = Path(folder) / script
    path.write_text(source)
    return path


def source_files() -> list[Path]:
    """Everything a built FMU is made from (the staleness key of harness.fmus.cache)."""
    files = sorted(FMU_SRC.glob("*.py")) + sorted(CORE_PACKAGE.rglob("*.py"))
    here = Path(__file__).resolve().parent
    return files + [here / name for name in ("build.py", "model_description.py",
                                             "adapter/__init__.py", "runtime.py", "elf.py",
                                             "model_description3.py", "versions.py",
                                             "documentation.py")
                    ] + adapter.SOURCES


def rewrite_imports(source: str, names: dict[str, str]) -> str:
    """Rename the top-level packages of import statements (``from a.b import`` / ``import a``)."""
    alternatives = "|".join(re.escape(n) for n in names)
    pattern = re.compile(rf"^(\s*(?:from|import)\s+)({alternatives})\b", re.MULTILINE)
    return pattern.sub(lambda m: m.group(1) + names[m.group(2)], source)


def check_no_dev_imports(path: Path, names: dict[str, str]) -> None:
    """Fail if a bundled file still imports a dev-tree name (also ``importlib`` strings)."""
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        modules: list[str] = []
        if isinstance(node, ast.Import):
            modules = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            modules = [node.module]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            modules = [node.value] if re.fullmatch(r"[\w.]+", node.value) else []
        for module in modules:
            if module.split(".")[0] in names:
                raise RuntimeError(f"{path}: still refers to {module!r} after renaming; "
                                   "use relative imports inside mrise_fmu")


def stage(name: str, stage_dir: Path,
          fmi: FmiVersion = DEFAULT) -> tuple[Path, list[Path]]:
    """Write the FMU's script, renamed base, binding (of ``fmi``) and core into ``stage_dir``;
    the script to build from and the project files."""
    script, source = script_source(name)
    names = bundle_names(script, fmi)
    staged_script = stage_dir / f"{Path(script).stem}{fmi.module_suffix}.py"
    staged_base = stage_dir / f"{names[BASE_MODULE]}.py"
    staged_binding = stage_dir / f"{names[BINDING_MODULE]}.py"
    staged_core = stage_dir / names["mrise_fmu"]
    staged_script.write_text(rewrite_imports(source, names))
    staged_base.write_text(rewrite_imports((FMU_SRC / f"{BASE_MODULE}.py").read_text(), names))
    staged_binding.write_text((FMU_SRC / f"{fmi.binding}.py").read_text())
    # Without the compiled engine (mrise_fmu/compiled: numba's), which an FMU never runs.
    shutil.copytree(CORE_PACKAGE, staged_core,
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "compiled"))
    for path in [staged_script, staged_base, *staged_core.rglob("*.py")]:
        path.write_text(rewrite_imports(path.read_text(), names))
        check_no_dev_imports(path, names)
    project = [staged_base, staged_binding, staged_core]
    if fmi is not FMI3:
        return staged_script, project
    entry = stage_dir / f"{name}_fmi3.py"
    entry.write_text(FMI3_ENTRY_SCRIPT.format(fmu=name, script=script, module=staged_script.stem,
                                              binding=names[BINDING_MODULE]))
    return entry, [staged_script, *project]


def build_fmu(name: str, out_dir: Path, runtime_kind: str = runtime.DEFAULT_KIND,
              fmi: FmiVersion = DEFAULT) -> Path:
    """Build ``<name>.fmu`` for ``fmi`` into its folder of ``out_dir`` (versions.FmiVersion)
    and patch its modelDescription.xml from the contract."""
    builder = importlib.import_module(fmi.builder).FmuBuilder
    out_dir = fmi.folder(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{name}.fmu"
    with tempfile.TemporaryDirectory(prefix=f"mrise_stage_{name}_") as tmp:
        script, project_files = stage(name, Path(tmp), fmi)
        options = {k: v == "true" for k, v in CAPABILITIES.items()}
        built = Path(builder.build_FMU(script, dest=Path(tmp) / "out",
                                       project_files=project_files, **options))
        if built.stem != name:
            raise RuntimeError(f"{script} built {built.name}, expected {name}.fmu")
        reason = _rewrite_zip(built, target, interface.COMPONENTS[name], runtime_kind, fmi)
    if reason is not None:
        print(f"{name}: built without the native adapter ({reason}); non-Python hosts "
              "need the environment of `mrise env`", file=sys.stderr)
    return target


def _rewrite_zip(source: Path, target: Path, component: interface.Component,
                 runtime_kind: str, fmi: FmiVersion = DEFAULT) -> str | None:
    """Patch the modelDescription, add the native adapter and the runtime; why not, if the
    adapter could not be built."""
    files = archive.read_all(source, lambda name: not name.startswith(fmi.windows))
    guid = ET.fromstring(files["modelDescription.xml"]).get(fmi.token)
    adapted = adapter.adapt_binaries(files, component.name, guid, runtime_kind, fmi)
    if isinstance(adapted, runtime.Runtime):
        reason, outside = None, adapted.description
        needs_tool = adapted.kind == "host"
    else:
        reason, needs_tool = adapted, True
        outside = "Outside a Python process it needs libpython preloaded (`mrise env`)"
    floor = elf.archive_floor(files)
    glibc = f" (glibc {floor['GLIBC']} or newer)" if "GLIBC" in floor else ""
    requires = (f"Linux x86-64 only{glibc}. {outside}; in a Python host it runs on the "
                "host's Python, standard library only. A parameter outside its range is "
                f"refused at its set call. Documentation: {documentation.PATH}")
    patch = patch_model_description3 if fmi is FMI3 else patch_model_description
    files["modelDescription.xml"] = patch(files["modelDescription.xml"], component, requires,
                                          needs_execution_tool=needs_tool)
    files[documentation.PATH] = documentation.index_html(component.name, fmi, floor,
                                                         outside).encode()
    partial = target.with_suffix(".fmu.part")
    with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as zout:
        for filename, data in files.items():
            zout.writestr(filename, data)
    partial.replace(target)  # readers never see a half-written FMU
    return reason


def build_all(out_dir: Path, names: list[str] | None = None,
              runtime_kind: str = runtime.DEFAULT_KIND,
              fmi: FmiVersion = DEFAULT) -> dict[str, Path]:
    """Build the FMUs `names` (default all). Every temporary file of the build (the staged
    sources, pythonfmu's build folders, the compiler's output) is in this process's scratch
    folder (harness.fmus.workdirs), which a kill leaves to the next command to remove; a
    ``.fmu.part`` a killed build left in the output folder is removed here."""
    folder = fmi.folder(out_dir)
    for part in folder.glob("*.fmu.part") if folder.is_dir() else ():
        part.unlink(missing_ok=True)
    with workdirs.temporary_files():
        return {name: build_fmu(name, out_dir, runtime_kind, fmi)
                for name in (names or fmu_names())}


# -- mrise env ------------------------------------------------------------------

def host_environment() -> dict[str, str]:
    """Environment for a non-Python host to run an FMU built without the native adapter.

    pythonfmu's library does not link libpython, so it is preloaded; the
    embedded interpreter then needs its home (the standard library), which a
    host executable cannot derive from its own path. The slaves import only the
    standard library.
    """
    home = sys.base_prefix if sys.base_prefix == sys.base_exec_prefix else \
        f"{sys.base_prefix}:{sys.base_exec_prefix}"
    return {"LD_PRELOAD": str(runtime.libpython()), "PYTHONHOME": home}


def environment_needed(path: Path) -> tuple[bool, str]:
    """Whether a non-Python host needs ``host_environment()`` for the FMU at ``path``, and why
    (or why not), from what the archive holds: the adapter next to pythonfmu's library, and
    the runtime under resources/runtime/."""
    names = {i.filename for i in archive.members(path)}  # the one bounded reader
    md = ET.fromstring(archive.read(path, "modelDescription.xml"))
    model = next((e.get("modelIdentifier") for e in md if e.tag == "CoSimulation"), None)
    adapted = any(n.endswith(f"/{adapter.inner_name(model)}") for n in names)
    if not adapted:
        return True, "built without the native adapter: pythonfmu's library needs libpython " \
                     "preloaded and the Python's home"
    if any(n.startswith(runtime.RUNTIME_DIR + "/") for n in names):
        return False, "carries its Python (resources/runtime): nothing to set up"
    return False, "runs on the Python it was built with (--runtime host), which its adapter " \
                  "loads by path: nothing to set up while that Python is installed"
