"""The FMU table of docs/HOSTS.md: per FMU and FMI version, size, runtime, glibc floor and
first-instantiation time, the FMI 2.0 FMU and its FMI 3.0 twin side by side.

    python scripts/fmu_table.py [FMU_DIR]     (default build/fmus, built if missing; the
                                               FMI 3.0 twins in FMU_DIR/fmi3)

The first-instantiation time is fmusim's whole run of a 0 s experiment in a fresh
process with a desktop tool's PATH (unzip, load, the interpreter's start,
instantiate, initialise, free), the median of 5. The two versions of one FMU are
measured one after the other, so that both see the same load of the machine.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from harness.fmus import DEFAULT_DIR, elf
from harness.fmus.build import fmu_names
from harness.fmus.cache import ensure_fmus
from harness.fmus.versions import FMI2, FMI3
from harness.interop import fmusim_run


def first_instantiation(fmusim: Path, fmu: Path, repeats: int = 5) -> float:
    times = []
    with tempfile.TemporaryDirectory(prefix="mrise_table_") as tmp:
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run(fmusim_run.command(fmusim, fmu, Path(tmp) / "out.csv", 0.0, 1e-3),
                           cwd=tmp, env=fmusim_run.HOST_ENV, check=True, capture_output=True)
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def facts(fmu: Path, fmusim: Path | None, reason: str) -> dict[str, str]:
    """One FMU file's cells: file size, unpacked size, runtime, floor, first instantiation."""
    with zipfile.ZipFile(fmu) as z:
        unpacked = sum(i.file_size for i in z.infolist())
        runtime = "bundled" if any(n.startswith("resources/runtime/") for n in z.namelist()) \
            else "host"
    return {"file": f"{fmu.stat().st_size / 1e6:.1f} MB", "unpacked": f"{unpacked / 1e6:.1f} MB",
            "runtime": runtime,
            "floor": ", ".join(f"{k} {v}" for k, v in sorted(elf.fmu_floor(fmu).items())),
            "first": f"{first_instantiation(fmusim, fmu):.2f} s" if fmusim else "n/a"}


def main() -> int:
    given = Path(sys.argv[1]) if len(sys.argv) > 1 else None
    sets = {}
    for fmi in (FMI2, FMI3):
        if given is None:
            sets[fmi] = ensure_fmus(DEFAULT_DIR, fmi)
        else:
            sets[fmi] = {p.stem: p for p in sorted(fmi.folder(given).glob("*.fmu"))}
    fmusim, reason = fmusim_run.fmusim_binary()
    versions = [fmi for fmi in sets if sets[fmi]]
    both = " / ".join(fmi.fmi for fmi in versions)
    print(f"| FMU | file ({both}) | unpacked | runtime | first instantiation |")
    print("| --- | --- | --- | --- | --- |")
    floors: dict[str, set[str]] = {fmi.fmi: set() for fmi in versions}
    for name in fmu_names():
        cells = {fmi.fmi: facts(sets[fmi][name], fmusim, reason) for fmi in versions
                 if name in sets[fmi]}
        for fmi, c in cells.items():
            floors[fmi].add(c["floor"])

        def joined(key: str, cells: dict = cells) -> str:
            values = [c[key] for c in cells.values()]
            if len(set(values)) == 1:
                return values[0]
            units = {v.rpartition(" ")[2] for v in values}
            if len(units) == 1 and all(" " in v for v in values):  # "6.8 / 6.9 MB"
                return " / ".join(v.rpartition(" ")[0] for v in values) + " " + units.pop()
            return " / ".join(values)

        print(f"| {name} | {joined('file')} | {joined('unpacked')} | {joined('runtime')} "
              f"| {joined('first')} |")
    print()
    print("Floor (symbol versions): " + "; ".join(
        f"FMI {fmi}: {' or '.join(sorted(f))}" for fmi, f in floors.items())
          + ("" if fmusim else f". First instantiation: n/a ({reason})"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
