"""The FMI versions an FMU is built for: what differs between an FMI 2.0 and an FMI 3.0 build.

Both are built from the same slaves (fmu_src/) and the same contract
(mrise_fmu.interface); only the library that wraps the slave in the FMI's C API
(pythonfmu or pythonfmu3), the binding the slave base is staged with
(fmu_src/mrise_binding.py or mrise_binding3.py), the archive's layout and the
modelDescription's schema differ. FMI 2.0 stays the default; FMI 3.0 FMUs go
into the subfolder ``fmi3`` of a build folder, under the same file names.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class FmiVersion:
    """One FMI version's build: its builder, binding, archive layout and token attribute."""

    name: str          # "2" or "3", as `mrise build --fmi` takes it
    fmi: str           # the modelDescription's fmiVersion
    builder: str       # the package with FmuBuilder
    binding: str       # the fmu_src module staged as mrise_binding
    binaries: str      # the Linux x86-64 binaries' folder in the archive
    windows: str       # pythonfmu's Windows binaries' folder (left out: never run)
    token: str         # the modelDescription attribute the binary checks
    subdir: str        # where in a build folder its FMUs go
    module_suffix: str  # of the modules an FMU bundles (bundle_names)

    def folder(self, out_dir: Path) -> Path:
        return Path(out_dir) / self.subdir if self.subdir else Path(out_dir)


FMI2 = FmiVersion("2", "2.0", "pythonfmu", "mrise_binding", "binaries/linux64/",
                  "binaries/win64/", "guid", "", "")
FMI3 = FmiVersion("3", "3.0", "pythonfmu3", "mrise_binding3", "binaries/x86_64-linux/",
                  "binaries/x86_64-windows/", "instantiationToken", "fmi3", "_fmi3")
VERSIONS = {v.name: v for v in (FMI2, FMI3)}
DEFAULT = FMI2


# The dev tree's modules an FMU bundles under names of its own (harness/fmus/build.py).
BASE_MODULE = "mrise_slave_base"
BINDING_MODULE = "mrise_binding"


def bundle_names(script: str, fmi: FmiVersion = DEFAULT) -> dict[str, str]:
    """Dev-tree module name -> name inside the FMU of ``script`` for ``fmi``: an FMI 3.0
    FMU's carry the suffix ``_fmi3``, so that an FMU and its FMI 2.0 twin can share a
    process (the same module name would hand one the other's binding)."""
    stem = Path(script).stem + fmi.module_suffix
    return {"mrise_fmu": f"{stem}_core", BASE_MODULE: f"{stem}_base",
            BINDING_MODULE: f"{stem}_binding"}


def version(name: str) -> FmiVersion:
    """The version of ``name`` ("2", "3", "2.0" or "3.0")."""
    key = name.split(".")[0].strip()
    if key not in VERSIONS:
        raise ValueError(f"FMI version {name!r}: this project builds FMI 2 and 3")
    return VERSIONS[key]


def parse_list(text: str) -> list[FmiVersion]:
    """``"2"``, ``"3"`` or ``"2,3"`` (any order, no repeats) as versions."""
    names = [part for part in text.split(",") if part.strip()]
    if not names:
        raise ValueError("no FMI version given (2, 3 or 2,3)")
    found = [version(n) for n in names]
    if len(set(found)) != len(found):
        raise ValueError(f"FMI version list {text!r} repeats a version")
    return found
