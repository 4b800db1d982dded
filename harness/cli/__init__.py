"""The ``mrise`` command: a thin dispatcher over the harness modules.

Each module in COMMAND_MODULES defines ``register(subparsers)``, which adds its
sub-command(s) and sets ``func(args) -> int`` as the parser default.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES = (
    "harness.cli.gains",
    "harness.cli.sweep",
    "harness.cli.build",
    "harness.cli.bench",
    "harness.cli.run",
    "harness.cli.convergence",
    "harness.cli.compare",
    "harness.cli.docs",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mrise",
        description="MRISE quadrotor controller as FMI 2.0 FMUs: build, run, sweep, report.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
