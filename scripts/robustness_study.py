"""The study of docs/RESULTS.md, "Robustness against the set-up".

    .venv/bin/python scripts/robustness_study.py --out out/robustness [--draws 3000]
        [--configs NAME,...] [--steps 0.00025,0.000125] [--threads 2]

Runs (or resumes) each configuration of harness.studies.robustness (all of CONFIGS, or the
named ones, e.g. w40-letter-filter) at each step (the first step for every configuration
first), and writes the paired failure table (a verdict where both steps of robustness.STEPS ran)
to OUT/table-N<draws>.md. Outcomes are kept per configuration and step in
OUT/<name>-h<step>ms.csv; a larger --draws extends them.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from harness.studies import robustness

CONFIGS = ([robustness.Config(w, "letter") for w in (40.0, 20.0, 50.0, 80.0, 100.0, 30.0,
                                                      60.0)]
           + [robustness.Config(w, s) for s in ("on-reference", "ramp")
              for w in (40.0, 20.0, 80.0)]
           + [robustness.Config(40.0, s, "analytic") for s in robustness.STARTS])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--draws", type=int, default=3000)
    p.add_argument("--configs", default="", metavar="NAMES")
    p.add_argument("--steps", default=",".join(f"{s:g}" for s in robustness.STEPS))
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--margins", action="store_true",
                   help="also print how narrowly the other law misses the flip on each "
                        "configuration's discordant draws (at the first step)")
    args = p.parse_args()
    names = set(filter(None, args.configs.split(",")))
    unknown = names - {c.name for c in CONFIGS}
    if unknown:
        p.error(f"--configs: no configuration {sorted(unknown)[0]!r}")
    configs = [c for c in CONFIGS if not names or c.name in names]
    steps = [float(s) for s in args.steps.split(",")]
    results: dict[tuple[str, float], robustness.Paired] = {}
    for step in steps:
        for config in configs:
            started = time.perf_counter()
            rows = robustness.run_config(config, step, args.draws, args.out, args.threads)
            results[(config.name, step)] = robustness.paired(rows)
            print(f"{config.name} at {step * 1e3:g} ms: {results[(config.name, step)]} "
                  f"({time.perf_counter() - started:.0f} s)", flush=True)
    coarse_ms, fine_ms = (s * 1e3 for s in robustness.STEPS)
    lines = [f"First {robustness.HORIZON:g} s, +/-{robustness.UNC:.0%} independent, draws "
             f"0..{args.draws - 1}, steps {coarse_ms:g} and {fine_ms:g} ms", "",
             robustness.TABLE_HEADER]
    for config in configs:
        coarse, fine = (results.get((config.name, s)) for s in robustness.STEPS)
        if coarse is not None:
            lines.append(robustness.table_row(config, coarse, fine))
    if args.margins:
        lines += ["", "Discordant draws at the first step: pi/2 minus the other law's "
                  "largest tilt [rad]", ""]
        for config in configs:
            rows = robustness.run_config(config, steps[0], args.draws, args.out)
            for law in robustness.LAWS:
                other = next(x for x in robustness.LAWS if x != law)
                margins = sorted(robustness.tilt_margin(config, other, d, steps[0])
                                 for d in robustness.discordant(rows, law))
                if margins:
                    lines.append(f"- {config.name}, {len(margins)} {law}-only draws: "
                                 f"{other} misses pi/2 by {margins[0]:.2g} .. "
                                 f"{margins[-1]:.2g} (median {margins[len(margins) // 2]:.2g})")
    (args.out / f"table-N{args.draws}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
