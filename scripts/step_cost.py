"""CPU time per step of the compiled loop and of the in-process loop, MRISE and RISE.

    python scripts/step_cost.py [REPEATS]

The compiled loop: the letter's case, 50 s at 0.25 ms, best of REPEATS (default 5) runs;
the in-process loop (``mrise_fmu.simulate``, the FMUs' arithmetic): 2 s at 1 ms, best of 3.
Run it on two versions in turns (each with its own NUMBA_CACHE_DIR) to compare them.
"""

from __future__ import annotations

import sys
import time

from mrise_fmu.compiled import simulate_compiled
from mrise_fmu.experiment import Experiment
from mrise_fmu.simulate import simulate


def best_cpu(run, sc: Experiment, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        started = time.process_time()
        run(sc)
        best = min(best, time.process_time() - started)
    return best


def main(repeats: int) -> None:
    for controller in ("mrise", "rise"):
        compiled = Experiment(controller=controller, step=2.5e-4)
        simulate_compiled(Experiment(controller=controller, step=2.5e-4, stop_time=0.1))  # load
        core = Experiment(controller=controller, step=1e-3, stop_time=2.0)
        per_step = best_cpu(simulate_compiled, compiled, repeats) / 200_000 * 1e9
        core_step = best_cpu(simulate, core, 3) / 2_000 * 1e6
        print(f"{controller}: compiled {per_step:.0f} ns per step, in-process "
              f"{core_step:.1f} us per step")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
