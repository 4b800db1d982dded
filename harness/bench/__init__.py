"""The benchmark: the letter's closed loop timed in-process, on our master and on libcosim.

``settings`` says what runs, ``variants`` sets each up and times it, ``report``
turns the timings into ratios against the targets; ``mrise bench`` is in
harness.cli.bench.
"""

from __future__ import annotations

from harness.bench.compiled_variant import estimate_engines
from harness.bench.report import format_report, make_report
from harness.bench.settings import VARIANTS, BenchSettings, Timing
from harness.bench.variants import run_bench

__all__ = ["VARIANTS", "BenchSettings", "Timing", "estimate_engines", "format_report",
           "make_report", "run_bench"]
