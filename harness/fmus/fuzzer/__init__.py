"""The call-sequence fuzzer (fuzz.c): seeded random FMI call sequences against one FMU.

``run(target, sequences)`` compiles fuzz.c once per process (where a C compiler is),
writes the FMU's variables as its modelDescription.xml declares them, and runs the
sequences, each in a child process of the fuzzer (which loads the FMU once, as a non-Python
host does); a few run again in fresh processes that leave through ``exit()``. The result
says how many crashed, hung or answered a status the model of the standard's state machine
does not expect (fuzz.c's header says where the model comes from), with the details of the
first failures and the command that replays one.

A sequence is reproducible from (seed, number): ``replay(target, k)`` runs sequence k alone
with every call printed before it is made, so that a crash's last line names its call.
"""

from __future__ import annotations

import hashlib
import re
import subprocess
import tempfile
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from harness.fmus import adapter
from harness.fmus.versions import FMI3

SOURCE = Path(__file__).with_name("fuzz.c")
# The CI budget per FMU and version (docs/RELIABILITY.md): sequences of LENGTH calls. Each
# FMU of a version runs its own slice of the seed's sequences (``first``: the FMU's place
# times BUDGET), so the adapter, one C source for every FMU, meets 7 x BUDGET different
# sequences a version, and each FMU's own variable table BUDGET of them.
BUDGET = 500
LENGTH = 40
EXITS = 3  # of those, also in a fresh process that exits normally
BATCH = 10  # sequences per child process (a failed batch runs again one sequence per child)
TIMEOUT = 30.0  # s per sequence: longer is a hang

TYPES = {"Real": "R", "Float64": "R", "Integer": "I", "Int32": "I", "Boolean": "B",
         "String": "S"}
KINDS = {("parameter", "fixed"): "p", ("parameter", "tunable"): "t", ("input", None): "i",
         ("output", None): "o", ("independent", None): "x"}
# The fuzzer's line for a status its model did not expect.
MISMATCH = re.compile(r"^sequence \d+, call \d+: ")
# A String parameter's values, as its description lists them ("...; one of: a, b").
ONE_OF = re.compile(r"one of: ([^;]+)$")


@dataclass(frozen=True)
class Target:
    """An unpacked FMU to fuzz, and what the fuzzer may use beside it."""

    folder: Path
    md: Any  # fmpy's model description
    twin: Path | None = None  # another unpacked copy of the same FMU
    other: tuple[Path, Any] | None = None  # another FMU of the same FMI version

    @property
    def fmi(self) -> int:
        return 3 if self.md.fmiVersion.startswith("3") else 2


@dataclass
class Outcome:
    """What a run found: its summary line, the failed sequences and their details."""

    returncode: int
    summary: str
    failures: list[str] = field(default_factory=list)
    details: str = ""
    command: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return self.returncode == 0


@cache
def executable() -> Path | None:
    """fuzz.c compiled once per process (cached by its text); None without a C compiler."""
    cc = adapter.compiler()
    if cc is None:
        return None
    headers = [f"-I{h}" for h in adapter.fmi_headers(FMI3)]
    tag = hashlib.sha256(SOURCE.read_bytes()).hexdigest()[:12]
    out = Path(tempfile.mkdtemp(prefix="mrise_fuzz_")) / f"fuzz-{tag}"
    done = subprocess.run([cc, "-O1", "-Wall", *headers, "-o", str(out), str(SOURCE), "-ldl",
                           "-lm"], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {SOURCE.name} failed: {done.stderr.strip()[-800:]}")
    return out


def variable_lines(md: Any) -> str:
    """The FMU's variables for fuzz.c: vr, type, kind, min, max, start, allowed values."""
    lines = []
    for v in md.modelVariables:
        variability = v.variability if v.causality == "parameter" else None
        kind = KINDS.get((v.causality, variability))
        if kind is None or v.type not in TYPES:
            continue

        def text(value: Any) -> str:
            return "-" if value in (None, "") or " " in str(value) else str(value)

        allowed = ONE_OF.search(v.description or "")
        choices = ",".join(a.strip() for a in allowed.group(1).split(",")) if allowed else "-"
        lines.append(" ".join([str(v.valueReference), TYPES[v.type], kind, text(v.min),
                               text(v.max), text(v.start), choices or "-"]))
    return "\n".join(lines) + "\n"


def _token(md: Any) -> str:
    return md.instantiationToken if md.fmiVersion.startswith("3") else md.guid


def command(target: Target, variables: Path, sequences: int, seed: int = 1, first: int = 0,
            length: int = LENGTH, jobs: int = 2, exits: int = EXITS,
            timeout: float = TIMEOUT, trace: bool = False, batch: int = BATCH) -> list[str]:
    """The fuzzer's command line for ``target``."""
    binary = executable()
    if binary is None:
        raise RuntimeError("no C compiler (cc, gcc or $CC)")
    md = target.md
    args = [str(binary), str(target.fmi), str(target.folder),
            md.coSimulation.modelIdentifier, _token(md), str(variables)]
    if target.other is not None:
        folder, other = target.other
        args += ["--other", str(folder), other.coSimulation.modelIdentifier, _token(other)]
    if target.twin is not None:
        args += ["--twin", str(target.twin)]
    args += ["--seed", str(seed), "--sequences", str(sequences), "--first", str(first),
             "--length", str(length), "--jobs", str(jobs), "--exits", str(exits),
             "--timeout", repr(timeout), "--batch", str(batch)]
    return args + (["--trace"] if trace else [])


def run(target: Target, sequences: int = BUDGET, seed: int = 1, first: int = 0,
        length: int = LENGTH, jobs: int = 2, exits: int = EXITS,
        timeout: float = TIMEOUT, env: dict[str, str] | None = None) -> Outcome:
    """Run ``sequences`` sequences from number ``first`` against ``target``."""
    with tempfile.TemporaryDirectory(prefix="mrise_fuzz_vars_") as scratch:
        variables = Path(scratch) / "variables.txt"
        variables.write_text(variable_lines(target.md))
        args = command(target, variables, sequences, seed, first, length, jobs, exits, timeout)
        # The whole run's time is bounded by the per-sequence timeout the fuzzer enforces.
        done = subprocess.run(args, capture_output=True, text=True, env=env,
                              timeout=120 + timeout * (sequences / max(jobs, 1) + exits))
    lines = done.stdout.splitlines()
    summary = next((line for line in reversed(lines) if line.startswith("FMI ")),
                   lines[-1] if lines else f"no output (exit status {done.returncode})")
    failures = [line for line in lines if line.startswith("sequence ") or
                line.startswith("missing ") or line.startswith("cannot ")]
    return Outcome(done.returncode, summary, failures, done.stderr[-6000:], args)


def replay(target: Target, k: int, seed: int = 1, length: int = LENGTH,
           timeout: float = TIMEOUT) -> Outcome:
    """Sequence ``k`` alone, every call printed (to stderr) before it is made."""
    with tempfile.TemporaryDirectory(prefix="mrise_fuzz_vars_") as scratch:
        variables = Path(scratch) / "variables.txt"
        variables.write_text(variable_lines(target.md))
        args = command(target, variables, 1, seed, k, length, 1, 0, timeout, trace=True,
                       batch=1)
        done = subprocess.run(args, capture_output=True, text=True, timeout=timeout + 120)
    lines = done.stdout.splitlines()
    return Outcome(done.returncode, lines[-1] if lines else "", lines, done.stderr[-6000:],
                   args)


# The named regression cases of fuzz.c (--case): a crash or a wrong answer found once.
CASES = ("serialize_larger_buffer", "set_dead_states", "get_counts", "wrong_answers",
         "foreign_handles", "found_by_fuzzing", "status_after_discard", "life")


def case(target: Target, name: str, env: dict[str, str] | None = None,
         timeout: float = TIMEOUT) -> subprocess.CompletedProcess:
    """Run the named case ``name`` of fuzz.c against ``target`` in a process of its own, with
    the environment ``env`` (the whole of it; None: this process's). It prints each call's
    status and "done" (exit 0), or "failed" (exit 1); the FMU's log goes to stderr."""
    with tempfile.TemporaryDirectory(prefix="mrise_fuzz_vars_") as scratch:
        variables = Path(scratch) / "variables.txt"
        variables.write_text(variable_lines(target.md))
        args = command(target, variables, 0)
        return subprocess.run([*args, "--case", name], capture_output=True, text=True,
                              env=env, timeout=timeout + 60)


def describe(outcome: Outcome, limit: int = 3) -> str:
    """One paragraph for a failed run: the summary and the first failures (a sequence is
    replayed by its number: ``replay(target, k)``), and the first status the model did not
    expect."""
    first = "; ".join(outcome.failures[:limit])
    text = f"{outcome.summary}; {first}" if first else outcome.summary
    reason = next((line for line in outcome.details.splitlines()
                   if MISMATCH.match(line)), None)
    return f"{text}. First: {reason}" if reason else text


def last_call(target: Target, k: int, seed: int = 1) -> str | None:
    """Where sequence ``k`` died: its last completed call and the kind of call it was making
    (its replay prints each call, and the kind of the next one before it is made)."""
    traced = replay(target, k, seed)
    lines = [line.strip() for line in traced.details.splitlines() if line.startswith("  ")]
    done = [line for line in lines if not line.startswith("next: ")]
    making = [line for line in lines if line.startswith("next: ")]
    if not making:
        return None
    after = f" (after {done[-1]})" if done else ""
    return f"{making[-1].removeprefix('next: ')}{after}"
