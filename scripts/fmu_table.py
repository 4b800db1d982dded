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

# Every FMU of either version is run by each of these (the commands: docs/HOSTS.md).
HOSTS_TESTED = "fmpy, our master, fmusim (Python visible and hidden), ecos"


def first_instantiation(fmusim: Path, fmu: Path, repeats: int = 5) -> float:
    times = []
    with tempfile.TemporaryDirectory(prefix="mrise_table_") as tmp:
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run(fmusim_run.command(fmusim, fmu, Path(tmp) / "out.csv", 0.0, 1e-3),
                           cwd=tmp, env=fmusim_run.HOST_ENV, check=True, capture_output=True)
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def row(fmu: Path, fmi: str, fmusim: Path | None, reason: str) -> str:
    with zipfile.ZipFile(fmu) as z:
        unpacked = sum(i.file_size for i in z.infolist())
        runtime = "bundled" if any(n.startswith("resources/runtime/") for n in z.namelist()) \
            else "host"
    floor = ", ".join(f"{k} {v}" for k, v in sorted(elf.fmu_floor(fmu).items()))
    took = f"{first_instantiation(fmusim, fmu):.2f} s" if fmusim else f"n/a ({reason})"
    return (f"| {fmu.stem} | {fmi} | {fmu.stat().st_size / 1e6:.1f} MB | {unpacked / 1e6:.1f} MB "
            f"| {runtime} | {floor} | {took} | {HOSTS_TESTED} |")


def main() -> int:
    given = Path(sys.argv[1]) if len(sys.argv) > 1 else None
    sets = {}
    for fmi in (FMI2, FMI3):
        if given is None:
            sets[fmi] = ensure_fmus(DEFAULT_DIR, fmi)
        else:
            sets[fmi] = {p.stem: p for p in sorted(fmi.folder(given).glob("*.fmu"))}
    fmusim, reason = fmusim_run.fmusim_binary()
    print("| FMU | FMI | file | unpacked | runtime | floor (symbol versions) "
          "| first instantiation | hosts tested |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in fmu_names():
        for fmi, fmus in sets.items():
            if name in fmus:
                print(row(fmus[name], fmi.fmi, fmusim, reason))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
