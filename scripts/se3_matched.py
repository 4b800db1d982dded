"""SE(3) with its default preset and with ``tuned-pid`` beside MRISE, on the helix and the
hover reference (docs/RESULTS.md, "Attributions"), at each step given.

    nice -n 10 .venv/bin/python scripts/se3_matched.py [--steps 0.00025,0.000125]

Prints the RMS of X1 after t_on and the largest U1 of each run (core engine, the letter's
case otherwise: unc 0.2, i = 10 from 25 s, 50 s).
"""

from __future__ import annotations

import argparse

from mrise_fmu.controllers import CONTROLLERS
from mrise_fmu.experiment import LETTER, Experiment
from mrise_fmu.metrics import compute_metrics
from mrise_fmu.simulate import simulate

RUNS = (("se3", "tuned"), ("se3", "tuned-pid"), ("mrise", "tuned"))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", default="0.00025,0.000125")
    args = p.parse_args()
    for step in (float(s) for s in args.steps.split(",")):
        for trajectory in ("helix", "hover"):
            for law, preset in RUNS:
                sc = Experiment(controller=law, gains=CONTROLLERS[law].presets[preset],
                              trajectory=trajectory, step=step,
                              output_every=round(LETTER.output_interval / step))
                r = simulate(sc)
                m = compute_metrics(r.table, sc.t_on, sc.true_plant().m * sc.true_plant().g)
                x1 = (m["rms_after_disturbance"] or {}).get("X1")
                print(f"{step * 1e3:g} ms {trajectory:5} {law:5} {preset:9} {r.status:8} "
                      f"X1 after t_on {x1 if x1 is None else f'{x1:.5f}'} "
                      f"max U1 {r.table['U1'].max():.2f} N", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
