"""The study of docs/RESULTS.md, "Attributions" (harness.studies.accelerometer).

    nice -n 10 .venv/bin/python scripts/accelerometer_study.py --out out/accelerometer
        [--seeds 0,1,2] [--steps 0.00025,0.000125] [--workers 2]
        [--sensors ideal,consumer,tactical,noiseless]

Writes OUT/runs.json (one row per run, rewritten as each finishes) and prints the RMS of
X1..X4 after t_on per law and sensor.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from harness.studies import accelerometer


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--steps", default="0.00025,0.000125")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--sensors", default=",".join(accelerometer.SENSORS),
                   help=f"of ideal, consumer, tactical, {accelerometer.NOISELESS}")
    p.add_argument("--table", nargs="+", type=Path, metavar="RUNS_JSON",
                   help="only print the Markdown table of these runs.json files")
    args = p.parse_args()
    if args.table:
        rows = [r for path in args.table for r in json.loads(path.read_text())]
        print(accelerometer.format_table(rows))
        return 0
    seeds = [int(s) for s in args.seeds.split(",")]
    steps = [float(s) for s in args.steps.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    sensors = args.sensors.split(",")
    rows = []
    for r in accelerometer.run_all(accelerometer.runs(seeds, steps, sensors), args.workers):
        rows.append(r)
        (args.out / "runs.json").write_text(json.dumps(rows, indent=1))  # as they finish
        figures = " ".join(f"{r.get(f'X{k}', float('nan')):.5g}" for k in range(1, 5))
        print(f"{r['step'] * 1e3:g} ms {r['law']:5} {r['preset']:9} {r['sensor']:8} "
              f"seed {r['seed']} {r['status']:8} {r['diverged_at'] or ''} {figures}",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
