"""Memory soak of the FMU co-simulation: does the process grow with the number of runs?

Two soaks, each in its own fresh process (so one does not inherit the other's memory):

- ``reused``: N runs through one ExperimentRunner, cycling ok / error / diverged cases
  (a valid run; a plant parameter the FMU refuses at initialisation; a disturbance large
  enough to leave the model's domain within a few steps), as a sweep worker sees them;
- ``fresh``: N calls of ``run_experiment``, each building a new runner (what a script that
  loops over ``run_experiment`` does).

Runs are short (``--stop-time``, default 0.2 s of simulated time) so that the soak takes
minutes; memory per run does not depend on the horizon here (the table is kept only for
the run's metrics). The resident set size (VmRSS) is printed every tenth of the soak, and
the growth per run is the slope over the second half (the first half includes the
allocator's warm-up).

    .venv/bin/python scripts/soak.py                # 10,000 reused and 1,000 fresh
    .venv/bin/python scripts/soak.py --reused 2000 --fresh 200
    .venv/bin/python scripts/soak.py --fresh 0 --cases ok,diverged   # without the errors
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CASES = (
    ("ok", {}),
    ("error", {"plant": {"m": -1.0}}),
    ("diverged", {"disturbance": {"magnitude": 1e5, "t_on": 0.0}}),
)


def rss_kb() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def soak(kind: str, n: int, stop_time: float, cases: tuple[str, ...] = ("ok", "error",
                                                                          "diverged")) -> dict:
    """Run the soak in this process and return its RSS samples and status counts; the
    reused runner cycles through `cases` (names of CASES)."""
    cycle = [c for c in CASES if c[0] in cases]
    from harness.cosim.experiment import ExperimentRunner, letter_system, run_experiment
    from mrise_fmu.experiment import LETTER

    samples: list[tuple[int, int]] = []
    counts: dict[str, int] = {}
    unexpected: list[str] = []
    every = max(1, n // 10)
    t0 = time.perf_counter()
    if kind == "reused":
        with ExperimentRunner(letter_system(LETTER)) as runner:
            for k in range(n):
                expected, overrides = cycle[k % len(cycle)]
                result = runner.run(overrides=overrides, stop_time=stop_time)
                counts[result.status] = counts.get(result.status, 0) + 1
                if result.status != expected and len(unexpected) < 5:
                    unexpected.append(f"run {k}: {result.status}, expected {expected}: "
                                      f"{result.message}")
                if k % every == 0 or k == n - 1:
                    samples.append((k + 1, rss_kb()))
    else:
        case = LETTER.with_changes(stop_time=stop_time)
        for k in range(n):
            result = run_experiment(case)
            counts[result.status] = counts.get(result.status, 0) + 1
            if k % every == 0 or k == n - 1:
                samples.append((k + 1, rss_kb()))
    return {"kind": kind, "runs": n, "samples": samples, "counts": counts,
            "unexpected": unexpected, "wall_s": time.perf_counter() - t0}


def report(result: dict) -> None:
    samples = result["samples"]
    print(f"\n{result['kind']}: {result['runs']} runs in {result['wall_s']:.0f} s, "
          f"statuses {result['counts']}")
    for line in result["unexpected"]:
        print(f"  unexpected: {line}")
    print("  runs      RSS [MB]")
    for k, kb in samples:
        print(f"  {k:>6}  {kb / 1024:10.1f}")
    half = [s for s in samples if s[0] >= result["runs"] // 2]
    (k0, r0), (k1, r1) = half[0], half[-1]
    slope = (r1 - r0) / max(1, k1 - k0)
    print(f"  growth over the second half: {slope:.2f} KB per run "
          f"({r1 - r0:+d} KB over {k1 - k0} runs)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reused", type=int, default=10_000, help="runs through one runner")
    parser.add_argument("--fresh", type=int, default=1_000, help="run_experiment calls")
    parser.add_argument("--stop-time", type=float, default=0.2, help="simulated s per run")
    parser.add_argument("--cases", default="ok,error,diverged",
                        help="the reused soak's cycle, a comma-separated subset of "
                             f"{','.join(c[0] for c in CASES)} (default: all three)")
    parser.add_argument("--child", choices=("reused", "fresh"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    cases = tuple(args.cases.split(","))
    unknown = sorted(set(cases) - {c[0] for c in CASES})
    if unknown:
        parser.error(f"--cases: unknown {', '.join(unknown)}")
    if args.child:
        n = args.reused if args.child == "reused" else args.fresh
        print(json.dumps(soak(args.child, n, args.stop_time, cases)))
        return 0
    for kind, n in (("reused", args.reused), ("fresh", args.fresh)):
        if n <= 0:
            continue
        done = subprocess.run([sys.executable, __file__, "--child", kind, "--reused",
                               str(args.reused), "--fresh", str(args.fresh), "--stop-time",
                               str(args.stop_time), "--cases", args.cases], cwd=ROOT,
                              capture_output=True, text=True)
        if done.returncode != 0:
            print(f"\n{kind}: the soak process ended with code {done.returncode}\n"
                  f"{done.stderr[-2000:]}")
            continue
        report(json.loads(done.stdout.strip().splitlines()[-1]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
