"""How many local workers a sweep starts when ``--workers`` is not given: as many as pay
for their start-up.

A pool of w workers runs N cases of t seconds each in about

    wall(w) = S(w) + ceil(N / w) * t

S(w) is the pool's start-up (spawning w processes, each importing the package and loading
its runner, on the same cores), t a case's run time: its steps times the engine's cost per
step. The pool gets the w of 1 .. the cores this process may use with the least wall(w)
(the fewer on a tie). On 2 cores with the compiled engine, S(1) = 1.9 s, S(2) = 2.65 s and
0.092 s per 50 s run at 0.25 ms: one worker up to 17 runs, two from 18.

Both S(w) and the cost per step are this machine's: every pool records its start-up (the
time to its first row, less that row's run) and its runs' wall time per step, per runner
factory, in ``<user cache>/mrise-fmu/sweep-costs.json`` (a running mean: the last
``WEIGHT`` of each new measurement). Until a machine has run a pool, the figures of the
2-core machine above stand in (``DEFAULT_STARTUP_S``, ``DEFAULT_STEP_S``).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

# S(w) = DEFAULT_STARTUP_S + (w - 1) * DEFAULT_EXTRA_WORKER_S until measured (2 cores,
# compiled engine; the FMU engine's start-up is larger, which only favours fewer workers
# until its own is measured).
DEFAULT_STARTUP_S = 1.9
DEFAULT_EXTRA_WORKER_S = 0.75
# s of wall per step of a run in a worker, per runner factory, until measured.
DEFAULT_STEP_S = {"CompiledRunnerFactory": 0.46e-6, "CoreRunnerFactory": 11e-6,
                  "FmuRunnerFactory": 35e-6}
UNKNOWN_STEP_S = 35e-6  # a factory of another kind: as dear as the FMUs
WEIGHT = 0.5


def costs_file() -> Path:
    import platformdirs

    return Path(platformdirs.user_cache_dir("mrise-fmu", appauthor=False)) / "sweep-costs.json"


def _load() -> dict[str, Any]:
    try:
        data = json.loads(costs_file().read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _entry(factory: str) -> dict[str, Any]:
    entry = _load().get(factory)
    return entry if isinstance(entry, dict) else {}


def _number(value: Any) -> float | None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    return float(value) if ok and math.isfinite(value) and value >= 0 else None


def startup_s(factory: str, workers: int) -> float:
    """S(workers) of `factory`'s pools on this machine (measured, else the default)."""
    table = _entry(factory).get("startup_s")
    measured = _number(table.get(str(workers))) if isinstance(table, dict) else None
    if measured is not None:
        return measured
    return DEFAULT_STARTUP_S + (workers - 1) * DEFAULT_EXTRA_WORKER_S


def step_s(factory: str) -> float:
    """The wall time of one step of a run in `factory`'s workers on this machine."""
    measured = _number(_entry(factory).get("step_s"))
    return measured if measured is not None else DEFAULT_STEP_S.get(factory, UNKNOWN_STEP_S)


def case_steps(case: Any) -> float:
    """A case's steps (its horizon over its step)."""
    experiment = case.experiment
    return max(1.0, (experiment.stop_time - experiment.start_time) / experiment.step)


def choose(cases: Sequence[Any], factory: str, cores: int) -> int:
    """The pool size of least estimated wall time for `cases` (see the module docstring)."""
    if not cases:
        return 1
    per_run = step_s(factory) * sum(case_steps(c) for c in cases) / len(cases)
    best, best_wall = 1, math.inf
    for w in range(1, max(1, min(cores, len(cases))) + 1):
        wall = startup_s(factory, w) + math.ceil(len(cases) / w) * per_run
        if wall < best_wall:
            best, best_wall = w, wall
    return best


def record(factory: str, workers: int, startup: float | None,
           runs: Sequence[tuple[float, float]]) -> None:
    """Fold a pool's measurements into the machine's figures: its start-up with `workers`
    and its runs as (wall time, steps). Best effort: a file that cannot be written is left."""
    data = _load()
    entry = data.setdefault(factory, {})
    if not isinstance(entry, dict):
        entry = data[factory] = {}
    if startup is not None and math.isfinite(startup) and startup >= 0:
        table = entry.setdefault("startup_s", {})
        if not isinstance(table, dict):
            table = entry["startup_s"] = {}
        old = _number(table.get(str(workers)))
        table[str(workers)] = startup if old is None else (1 - WEIGHT) * old + WEIGHT * startup
    timed = [(wall, steps) for wall, steps in runs if wall > 0 and steps > 0]
    if timed:
        per_step = sum(w for w, _ in timed) / sum(s for _, s in timed)
        old = _number(entry.get("step_s"))
        entry["step_s"] = per_step if old is None else (1 - WEIGHT) * old + WEIGHT * per_step
    path = costs_file()
    with contextlib.suppress(OSError):
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        temporary.write_text(json.dumps(data, indent=1, sort_keys=True))
        os.replace(temporary, path)
