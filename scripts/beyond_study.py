"""The "Beyond the letter" study of docs/RESULTS.md: MRISE, RISE and SE(3) with an ideal
sensor, a consumer-grade IMU, rotor limits, and a feasible rotor-limit variant.

    .venv/bin/python scripts/beyond_study.py --out out/beyond [--workers N] [--verify]

Runs (or resumes) one core-engine sweep per setting into OUT/<setting>/ (mrise report
reads each), prints the Markdown tables and writes them to OUT/tables.md; --figures
writes docs/img/beyond_<setting>.png (mean RMS per uncertainty level); --verify reruns
the letter's case of every setting on the FMU engine and prints both values.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from harness.results.sweep_plots import fig4
from harness.studies import beyond
from harness.studies.runs_table import read_runs


def figures(dirs: dict[str, Path], out_dir: Path) -> list[Path]:
    """Fig. 4-style bars (mean RMS after t_on per unc level, cells all finished) per
    setting, as beyond_<setting>.png; settings where no cell finished for all are skipped."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    titles = {s.name: s.title for s in beyond.SETTINGS}
    for name, d in dirs.items():
        rows = read_runs(d)
        if not any(r["status"] == "ok" for r in rows):
            continue
        fig = fig4(rows, "rms_after_disturbance")
        fig.suptitle(f"{titles.get(name, name)}: mean RMS error after t_on per unc level")
        path = out_dir / f"beyond_{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        paths.append(path)
    return paths


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("out/beyond"))
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--settings", default=",".join(s.name for s in beyond.SETTINGS),
                   help="comma-separated subset of the settings")
    p.add_argument("--figures", type=Path, nargs="?", const=Path("docs/img"), default=None,
                   metavar="DIR", help="write the figures into DIR (docs/img)")
    p.add_argument("--verify", action="store_true",
                   help="the letter's case of every setting on the FMU engine too")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args()
    names = [n.strip() for n in args.settings.split(",") if n.strip()]
    by_name = {s.name: s for s in beyond.SETTINGS}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        p.error(f"unknown setting(s) {', '.join(unknown)} (choose from {', '.join(by_name)})")
    dirs = beyond.run(args.out, [by_name[n] for n in names], args.workers,
                      progress=not args.no_progress)
    text = beyond.tables(dirs)
    (args.out / "tables.md").write_text(text + "\n")
    print(text)
    if args.figures is not None:
        for path in figures(dirs, args.figures):
            print("figure:", path)
    if args.verify:
        print("\nFMU engine against the core engine, letter's case:")
        for name in dirs:
            for controller, key, core, fmu in beyond.verify(by_name[name], dirs):
                rel = abs(fmu - core) / abs(core) if core else abs(fmu - core)
                print(f"  {name:12s} {controller:6s} {key:28s} core {core:.6g}  "
                      f"fmu {fmu:.6g}  rel. diff {rel:.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
