"""RSS growth per fmi2Instantiate/fmi2FreeInstance cycle, per FMU (issue 12's leak check).

Each FMU runs in its own child process: extract once, then cycles of
instantiate, initialise, 5 steps, terminate, free. The growth per cycle is
measured between cycle WARMUP and cycle WARMUP + CYCLES (allocator warm-up
excluded). Usage: python scripts/leak_cycles.py [CYCLES] [--trace]
(--trace prints tracemalloc's top growth sites for each FMU).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

WARMUP = 100
CHILD = r"""
import json, os, sys, tracemalloc
sys.path[:0] = [{root!r}]  # the checkout: its tests package holds the fixtures
from fmpy import extract, read_model_description
from tests.helpers.fmu_fixtures import Fmu
from harness.fmus.cache import ensure_fmus
from tests.fmus.test_fmu_contract import input_sequence

name, cycles, warmup, trace = {name!r}, {cycles}, {warmup}, {trace}
path = ensure_fmus()[name]
folder, md = extract(str(path), {tmp!r} + "/" + name), read_model_description(str(path))
inputs = input_sequence(name, 5)

def rss():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

def cycle(k):
    fmu = Fmu(folder, md, "cycle")
    fmu.initialize()
    for i, u in enumerate(inputs):
        if u:
            fmu.set_inputs(u)
        fmu.step(i * 1e-3, 1e-3)
    fmu.fmu.terminate()
    fmu.free()

for k in range(warmup):
    cycle(k)
if trace:
    tracemalloc.start(5)
    before = tracemalloc.take_snapshot()
start = rss()
for k in range(cycles):
    cycle(k)
growth = (rss() - start) / cycles
sites = []
if trace:
    stats = tracemalloc.take_snapshot().compare_to(before, "traceback")[:3]
    sites = ["%.0f B/cycle: " % (s.size_diff / cycles) + " <- ".join(
        "%s:%d" % (f.filename.rsplit("/", 1)[-1], f.lineno) for f in s.traceback)
        for s in stats]
print(json.dumps({{"name": name, "bytes_per_cycle": growth, "sites": sites}}))
"""


def measure(name: str, cycles: int, trace: bool) -> dict:
    with tempfile.TemporaryDirectory(prefix="mrise_leak_") as tmp:
        code = CHILD.format(root=str(ROOT), tests=str(ROOT / "tests"), name=name, cycles=cycles,
                            warmup=WARMUP, trace=trace, tmp=tmp)
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              cwd=ROOT, env={**os.environ, "PYTHONWARNINGS": "ignore"})
        if done.returncode != 0:
            raise SystemExit(f"{name}: child failed ({done.returncode}): {done.stderr[-2000:]}")
        return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    from harness.fmus.build import fmu_names

    cycles = int(next((a for a in sys.argv[1:] if a.isdigit()), 1000))
    trace = "--trace" in sys.argv
    print(f"RSS growth per instantiate/initialise/5 steps/free cycle, {cycles} cycles "
          f"after {WARMUP} warm-up cycles:")
    for name in fmu_names():
        result = measure(name, cycles, trace)
        print(f"  {name:22s} {result['bytes_per_cycle'] / 1024:7.2f} KiB/cycle")
        for site in result["sites"]:
            print(f"      {site}")


if __name__ == "__main__":
    main()
