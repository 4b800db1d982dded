"""Wall time of the compiled engine on the studies it is for, measured in one run.

- one run of the letter's case (50 s at 1 ms), per step and as a real-time factor;
- the default grid: controllers x the letter's 7 uncertainty levels x 10 magnitudes
  (140 runs x 50 s at 1 ms, tuned preset), as one ``simulate_batch``;
- a Monte Carlo of ``--draws`` independent plants (each of the 12 parameters drawn in
  nominal*(1 +/- 0.2), the sweep's draws), 50 s at 1 ms, magnitude 10, MRISE.

The compilation cache is warmed first (the targets are for a warm cache). Wall times on
all cores (``--threads``, default numba's), CPU time of the process beside them.

    .venv/bin/python scripts/compiled_bench.py [--draws 10000] [--threads 2]
"""

from __future__ import annotations

import argparse
import time

from mrise_fmu.compiled import simulate_batch, simulate_compiled
from mrise_fmu.controllers import Gains
from mrise_fmu.experiment import Experiment
from mrise_fmu.params import QuadrotorParams
from mrise_fmu.uncertainty import true_plant

LETTER_UNC = tuple(round(0.05 * k, 2) for k in range(7))
MAGNITUDES = tuple(float(i) for i in range(1, 11))


def timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=10000)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--stop-time", type=float, default=50.0)
    args = ap.parse_args()
    T, tuned = args.stop_time, Gains.preset("tuned")
    steps = round(T / 1e-3)

    simulate_batch([Experiment(stop_time=0.01)] * 2, threads=args.threads)  # warm the cache
    simulate_compiled(Experiment(stop_time=0.01))
    single = min(timed(lambda: simulate_compiled(Experiment(stop_time=T)))[1] for _ in range(3))
    print(f"single run (table recorded): {single / steps * 1e6:.3f} us/step, "
          f"x{T / single:.0f} real time")

    grid = [Experiment(controller=c, gains=tuned, unc=u, magnitude=i, stop_time=T)
            for c in ("mrise", "rise") for u in LETTER_UNC for i in MAGNITUDES]
    results, wall, cpu = timed(lambda: simulate_batch(grid, threads=args.threads))
    ok = sum(r.status == "ok" for r in results)
    print(f"default grid: {len(grid)} runs x {T:g} s in {wall:.2f} s wall ({cpu:.2f} s CPU, "
          f"{wall / len(grid) * 1e3:.1f} ms wall per run, {cpu / len(grid) / steps * 1e6:.3f} "
          f"us CPU per step); {ok} ok")

    nominal = QuadrotorParams()
    draws = [Experiment(gains=tuned, plant=true_plant(nominal, 0.2, "independent", 0, k),
                      magnitude=10.0, stop_time=T) for k in range(args.draws)]
    results, wall, cpu = timed(lambda: simulate_batch(draws, threads=args.threads))
    ok = sum(r.status == "ok" for r in results)
    print(f"Monte Carlo: {len(draws)} draws x {T:g} s in {wall:.1f} s wall ({cpu:.1f} s CPU, "
          f"{cpu / len(draws) / steps * 1e6:.3f} us CPU per step); {ok} ok, "
          f"{len(draws) - ok} diverged")
    for k, r in enumerate(results):
        if r.status != "ok":
            print(f"  draw {k} (seed 0): {r.message}")


if __name__ == "__main__":
    main()
