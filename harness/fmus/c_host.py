"""The C-host robustness pass of `mrise check`: host errors made by a C importer.

c_host.c is compiled at check time (where a C compiler is), once per FMI version, and
runs one case per child process with an empty environment (``env -i``): what FMI 2.0
and FMI 3.0 ask of an FMU when a host makes an error is that the call fails (an error
status, or NULL from the instantiation) with a logged reason and the process goes on,
never that the process dies. Each case's printed statuses are compared with
``expected(version)``; a signal, an abort or another exit status fails the case.
"""

from __future__ import annotations

import re
import signal
import subprocess
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from harness.fmus import adapter, workdirs
from harness.fmus.versions import FMI3, FmiVersion, version
from mrise_fmu import interface

SOURCE = Path(__file__).with_name("c_host.c")
TIMEOUT = 60.0  # s per child process: a hang is a failure, not a stuck check


def expected(fmi: FmiVersion) -> dict[str, list[str]]:
    """What each case must print for an FMU of ``fmi`` (FMI 2.0.4: 2.1.3 for fmi2Error and the
    error state it leads to, 2.1.5 for fmi2Instantiate's NULL; FMI 3.0: 2.2.4 for fmi3Error,
    2.3.1 for the instantiation's NULL and Terminated, where an error leads). Status numbers:
    0 OK, 3 Error. FMI 3.0 has no fmi2SetupExperiment (its start time comes with
    fmi3EnterInitializationMode) and no callbacks structure that could be NULL: its logger is
    the one callback a host can leave out."""
    enter = (["enterInitializationMode 0"] if fmi is FMI3
             else ["setupExperiment 0", "enterInitializationMode 0"])
    ready = ["instantiate instance", *enter, "exitInitializationMode 0"]
    step = [*enter, "exitInitializationMode 0", "doStep 0"]
    return {
        "invalid_vr_twice": ready + ["getReal 3", "getReal 3", "getReal 0"],
        "wrong_type": ready + ["getInteger 3", "getReal 0"],
        "set_output": ready + ["setReal 3", "unchanged 1"],
        "missing_uri": ["instantiate null"],
        "null_uri": ["instantiate null"],
        "http_uri": ["instantiate null"],
        "null_name": ["instantiate null"],
        "empty_name": ["instantiate null"],
        "wrong_token": ["instantiate null"],
        "null_callbacks": ["instantiate null"] * (1 if fmi is FMI3 else 2),
        "freed_instance": ready + ["doStep 3", "getReal 3"],
        "unknown_instance": ["doStep 3", "getReal 3"],
        "double_free": ready * 3 + ["distinct 1", "doStep 0", "doStep 0"],
        "two_threads": (["instantiate instance"] + step) * 2,
        # After an error only a saved state or a reset lets an instance go on: a get still
        # answers (for debugging), a set or a step is refused.
        "garbage_state": ready + ["deSerializeFMUstate fatal 0", "doStep 3", "getReal 0"],
        "bad_parameter": ["instantiate instance", *enter, "setReal 3", "setReal 3",
                          "exitInitializationMode 3", "doStep 3"],
        "exit_after_one": ready + ["doStep 0", "terminate 0"],
        "exit_unfreed": ready + ["doStep 0"],
    }


# Cases whose refusal must be logged (a host with no logger cannot be told).
LOGGED = {"invalid_vr_twice", "wrong_type", "set_output", "missing_uri", "null_uri",
          "http_uri", "null_name", "empty_name", "wrong_token", "bad_parameter"}
# How often a case runs: an abort at process exit may be rare (1 in 10 seen).
REPEAT = {"exit_after_one": 20, "exit_unfreed": 20, "two_threads": 5}
CASES = tuple(expected(FMI3))


@dataclass(frozen=True)
class Target:
    """An unpacked FMU (twice: two_threads instantiates two copies at once)."""

    folder: Path
    twin: Path
    model: str
    guid: str  # FMI 3.0: the instantiationToken
    fmi: str = "2.0"  # the modelDescription's fmiVersion
    component: str | None = None  # the modelName, where it is not the model identifier

    def arguments(self) -> list[str]:
        """OUT_VR PAR_VR BAD GOOD of c_host.c: its first output and a ranged parameter."""
        component = interface.COMPONENTS[self.component or self.model]
        index = {p.name: i for i, p in enumerate(component.ports)}
        output = component.outputs[0]
        parameter = next(p for p in component.parameters
                         if p.type == "Real" and p.valid.min is not None)
        bad, good = parameter.valid.min - 1.0, float(parameter.start)
        return [str(index[output.name]), str(index[parameter.name]), repr(bad), repr(good)]


@cache
def executable(fmi: str = "2.0") -> Path | None:
    """c_host.c compiled for FMI version ``fmi`` once per process; None without a C compiler."""
    cc = adapter.compiler()
    if cc is None:
        return None
    v = version(fmi)
    # In this process's scratch folder (harness.fmus.workdirs): gone with the process.
    out = workdirs.new_dir("c-host") / f"c_host{v.name}"
    headers = [f"-I{h}" for h in adapter.fmi_headers(v)]
    done = subprocess.run([cc, "-O1", "-Wall", f"-DMRISE_FMI={v.name}", *headers, "-o",
                           str(out), str(SOURCE), "-ldl", "-lpthread"],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {SOURCE.name} failed: {done.stderr.strip()[-500:]}")
    return out


def _exit_reason(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


def run_case(target: Target, case: str, repeat: int | None = None) -> str | None:
    """Run one case (``repeat`` times, by default its ``REPEAT``); None when it behaved, else
    a short reason."""
    host = executable(target.fmi)
    if host is None:
        raise RuntimeError("no C compiler (cc, gcc or $CC)")
    command = [str(host), case, str(target.folder), target.model, target.guid,
               *target.arguments(), str(target.twin), target.model, target.guid]
    want_all = expected(version(target.fmi))[case]
    repeat = REPEAT.get(case, 1) if repeat is None else repeat
    for attempt in range(repeat):
        try:
            done = subprocess.run(command, env={}, capture_output=True, text=True,
                                  timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            return f"run {attempt + 1}: no answer within {TIMEOUT:g} s"
        lines = done.stdout.splitlines()
        printed = [line for line in lines if line != "done"]
        prefix = f"run {attempt + 1} of {repeat}: " if repeat > 1 else ""
        if printed != want_all[:len(printed)] or len(printed) > len(want_all):
            wrong = next(k for k, line in enumerate(printed)
                         if k >= len(want_all) or line != want_all[k])
            want = want_all[wrong] if wrong < len(want_all) else "nothing"
            return f"{prefix}'{printed[wrong]}', expected '{want}'"
        if done.returncode != 0 or "done" not in lines:
            after = printed[-1] if printed else "start"
            return f"{prefix}{_exit_reason(done.returncode)} after '{after}'"
        if case in LOGGED and not re.search(r"^log .* [34] ", done.stderr, re.MULTILINE):
            return f"{prefix}refused without a logged reason"
    return None
