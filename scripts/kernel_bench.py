"""Plain-Python speed of the core, this tree against a base revision, side by side in one run.

The base revision's ``mrise_fmu`` (default ``main``) is extracted with ``git archive`` into a
temporary folder and imported under another package name (the core uses relative imports
only), so both versions run in the same process, interleaved, on the same inputs. Times are
the best (smallest) CPU time per call over the interleaved repeats, the figure least disturbed
by other load on shared cores; ratios are this tree / base (below 1 is faster). With numba
installed it also times ``mrise_fmu.compiled`` on the letter's case.

``--fmu`` also builds the base revision's five FMUs (its own fmu_src, mrise_fmu and build)
and runs the letter's case (5 s at 1 ms, Gauss-Seidel) on this tree's master over both FMU
sets, interleaved: the FMU path before and after, per communication step.

    .venv/bin/python scripts/kernel_bench.py [--base main] [--repeats 7] [--fmu]
"""

from __future__ import annotations

import argparse
import importlib
import io
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BASE_NAME = "mrise_fmu_base"


def extract(rev: str, into: Path, *paths: str) -> None:
    data = subprocess.run(["git", "archive", rev, *paths], cwd=ROOT, check=True,
                          capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(into, filter="data")


def import_base(rev: str, into: Path):
    """``mrise_fmu`` at ``rev`` as the package ``BASE_NAME``."""
    extract(rev, into, "mrise_fmu")
    (into / "mrise_fmu").rename(into / BASE_NAME)
    sys.path.insert(0, str(into))
    return importlib.import_module(BASE_NAME)


def cpu_per_call(fn, calls: int, repeats: int) -> float:
    """Best CPU time of one call over ``repeats``, in microseconds."""
    samples = []
    for _ in range(repeats):
        start = time.process_time()
        fn(calls)
        samples.append((time.process_time() - start) / calls * 1e6)
    return min(samples)


def workloads(pkg_name: str) -> dict:
    """name -> (fn(n) running n calls); each builds its objects once."""
    dyn = importlib.import_module(f"{pkg_name}.dynamics")
    ctl = importlib.import_module(f"{pkg_name}.controllers")
    refs = importlib.import_module(f"{pkg_name}.references")
    dist = importlib.import_module(f"{pkg_name}.disturbances")
    sim = importlib.import_module(f"{pkg_name}.simulate")
    # A snapshot from before the one experiment type (issue 21) names it Scenario.
    experiment = getattr(sim, "Experiment", None) or sim.Scenario
    params = importlib.import_module(f"{pkg_name}.params")
    P = params.QuadrotorParams().with_uncertainty(0.2)
    U, d = [23.5, 0.0, 0.0, 0.001], [1.0, -0.5, 0.2, 0.0, 0.0, 0.0]

    def plant(n):
        p = dyn.QuadrotorDynamics(P)
        for _ in range(n):
            p.step(1e-3, U, d)

    def controller(kind):
        def run(n):
            c = ctl.make_controller(kind)
            y = [0.1] * 18
            r = [0.05] * 12
            for k in range(n):
                c.update(k * 1e-3, 1e-3, y, r)
        return run

    def reference(n):
        ev = refs.make_reference("helix").evaluate
        for k in range(n):
            ev(k * 1e-3)

    def disturbance(n):
        ev = dist.make_disturbance("sinusoid", 10.0, 0.0).evaluate
        for k in range(n):
            ev(k * 1e-3)

    def closed_loop(kind):
        def run(n):
            sim.simulate(experiment(controller=kind, stop_time=n * 1e-3, step=1e-3))
        return run

    return {"plant step": (plant, 20000), "mrise update": (controller("mrise"), 20000),
            "rise update": (controller("rise"), 20000), "helix": (reference, 50000),
            "sinusoid": (disturbance, 50000),
            "simulate mrise (per step)": (closed_loop("mrise"), 10000),
            "simulate rise (per step)": (closed_loop("rise"), 10000)}


def compiled_per_step(repeats: int) -> float | None:
    try:
        from mrise_fmu.compiled import simulate_compiled
    except ImportError:
        return None
    from mrise_fmu.experiment import Experiment

    simulate_compiled(Experiment(stop_time=0.01, step=1e-3))  # compile or load the cache
    samples = []
    for _ in range(repeats):
        start = time.process_time()
        simulate_compiled(Experiment(stop_time=50.0, step=1e-3, output_every=10))
        samples.append((time.process_time() - start) / 50000 * 1e6)
    return min(samples)


def fmu_worker(fmu_dir: Path, repeats: int) -> float:
    """Best CPU time per step of the letter's case on the FMUs in ``fmu_dir``, in this process.

    One FMU set per process: FMUs built from different trees bundle modules of the same
    names, and a process imports each name once.
    """
    from harness.cosim.experiment import letter_system
    from harness.cosim.master import Master
    from harness.cosim.wiring import default_locator, resolve
    from mrise_fmu.experiment import LETTER

    system = letter_system(LETTER.with_changes(stop_time=5.0, step=1e-3, output_interval=1e-3,
                                      algorithm="gauss-seidel"))
    master = Master(resolve(system, default_locator(fmu_dir)))
    samples = []
    for _ in range(repeats):
        start = time.process_time()
        result = master.run()
        samples.append((time.process_time() - start) / 5000 * 1e6)
        assert result.status == "ok", result.message
    return min(samples)


def fmu_per_step(rev: str, repeats: int) -> tuple[float, float]:
    """Best CPU time per step on the FMUs of ``rev`` and of this tree, one process per
    FMU set and measurement, alternating."""
    from harness.cosim.wiring import DEFAULT_FMU_DIR
    from harness.fmus.cache import ensure_fmus

    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "src"
        extract(rev, src, "mrise_fmu", "fmu_src", "harness")
        # The base tree's own builder (run from its folder, so its packages are imported).
        subprocess.run([sys.executable, "-m", "harness.fmus.cache", str(src / "fmus")],
                       cwd=src, check=True, stdout=subprocess.DEVNULL)
        ensure_fmus(DEFAULT_FMU_DIR)
        samples: list[list[float]] = [[], []]
        for _ in range(repeats):
            for k, fmu_dir in enumerate((src / "fmus", DEFAULT_FMU_DIR)):
                out = subprocess.run([sys.executable, __file__, "--fmu-worker", str(fmu_dir)],
                                     cwd=ROOT, check=True, capture_output=True, text=True)
                samples[k].append(float(out.stdout))
        return min(samples[0]), min(samples[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="main")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--fmu", action="store_true", help="also time the FMU co-simulation")
    ap.add_argument("--fmu-worker", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.fmu_worker:
        print(fmu_worker(args.fmu_worker, 3))
        return
    with tempfile.TemporaryDirectory() as tmp:
        import_base(args.base, Path(tmp))
        base, here = workloads(BASE_NAME), workloads("mrise_fmu")
        print(f"{'us per call (CPU, best)':28s} {args.base:>10s} {'this tree':>10s} "
              f"{'ratio':>7s}")
        for name, (fn, calls) in here.items():
            base_fn = base[name][0]
            b_samples, h_samples = [], []
            for _ in range(args.repeats):  # interleaved: both see the same machine load
                b_samples.append(cpu_per_call(base_fn, calls, 1))
                h_samples.append(cpu_per_call(fn, calls, 1))
            b, h = min(b_samples), min(h_samples)
            print(f"{name:28s} {b:10.3f} {h:10.3f} {h / b:7.3f}")
        if args.fmu:
            b, h = fmu_per_step(args.base, args.repeats)
            print(f"{'FMUs, Gauss-Seidel (per step)':28s} {b:10.3f} {h:10.3f} {h / b:7.3f}")
        compiled = compiled_per_step(args.repeats)
        if compiled is not None:
            print(f"{'compiled closed loop (per step)':28s} {'':10s} {compiled:10.3f}   "
                  f"(x{1e3 / compiled:.0f} real time at 1 ms)")


if __name__ == "__main__":
    main()
