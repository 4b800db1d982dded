"""``mrise gains``: linearised poles, damping and the letter's gain conditions for a preset."""

from __future__ import annotations

import argparse

from harness.cli import args as argtypes
from harness.studies.gains_report import report
from mrise_fmu.controllers import PRESETS, Gains
from mrise_fmu.experiment import LETTER


def cmd_gains(args: argparse.Namespace) -> int:
    text, warnings = report(Gains.preset(args.preset), args.magnitude, args.unc)
    print(f"preset: {args.preset}")
    print(text)
    for w in warnings:
        print(f"warning: {w}")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("gains", help="poles, damping and gain conditions of a preset",
                              description=__doc__)
    p.add_argument("--preset", choices=sorted(PRESETS), default=LETTER.preset)
    p.add_argument("--magnitude", type=argtypes.magnitude, default=LETTER.magnitude,
                   help="disturbance magnitude i")
    p.add_argument("--unc", type=argtypes.unc, default=LETTER.unc, help="parametric uncertainty")
    p.set_defaults(func=cmd_gains)
