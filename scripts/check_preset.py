"""Run a gain preset over the letter's whole grid in-process and print one row per run.

    python scripts/check_preset.py [--preset tuned] [--set k_s1=8 --set k_s2=100]

This is the sweep step of the method that chose the ``tuned`` preset (see
docs/RESULTS.md, "The tuned gains"): every (controller, unc, i) of the letter's
grid, helix, disturbance on at 25 s, 50 s, 1 ms. It uses the in-process loop,
which the co-simulation reproduces.
"""

from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

from mrise_fmu.controllers import Gains
from mrise_fmu.experiment import Experiment
from mrise_fmu.metrics import compute_metrics
from mrise_fmu.simulate import simulate


def run(case: tuple[Gains, str, float, float]) -> tuple:
    gains, controller, unc, magnitude = case
    r = simulate(Experiment(controller=controller, gains=gains, unc=unc, magnitude=magnitude))
    m = compute_metrics(r.table, 25.0)
    after = m["rms_after_disturbance"] or {}
    return (controller, unc, magnitude, r.status, r.diverged_at, after.get("X1"), after.get("X3"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="tuned")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args()
    gains = replace(Gains.preset(args.preset),
                    **{k: float(v) for k, v in (s.split("=") for s in args.set)})
    cases = [(gains, c, u / 100, float(i)) for c in ("mrise", "rise")
             for u in range(0, 31, 5) for i in range(1, 11)]
    failures = 0
    with ProcessPoolExecutor(os.cpu_count()) as pool:
        for row in pool.map(run, cases):
            failures += row[3] != "ok"
            print(*row, sep="\t", flush=True)
    print(f"{len(cases) - failures} ok, {failures} not ok")


if __name__ == "__main__":
    main()
