"""Outputs that never mix two runs (issue 26, item 6).

A run killed in a folder that holds an earlier run's results leaves those results byte for
byte, and its own rows in OUT/incomplete/; Ctrl-C and SIGTERM end it as `interrupted`
(130, 143), never as a plant failure, on every engine; a commit a kill cut short is
finished by the next command. The engine x signal table runs each case as a user would:
`mrise run` in its own process, the signal sent once its first rows are on disk.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harness.cosim.files import LOCK_FILE
from harness.fmus.build import ROOT
from harness.results import staging

SHORT = ["--stop-time", "0.5"]
# Long enough to be running when the signal comes (its first rows are on disk within
# seconds), on each engine.
LONG = {"core": ["--engine", "core", "--stop-time", "5000"],
        "compiled": ["--engine", "compiled", "--stop-time", "5000", "--output-interval",
                     "0.001"],
        "fmu": ["--stop-time", "500"]}
SIGNALS = {"SIGKILL": (signal.SIGKILL, -signal.SIGKILL), "SIGTERM": (signal.SIGTERM, 143),
           "SIGINT": (signal.SIGINT, 130)}
# Every signal on one engine, Ctrl-C on every engine, a kill on the FMUs (which are built,
# or reused, first). Each case is three `mrise run` processes (about 14 s of CPU): the fast
# tier runs Ctrl-C on the core, the rest are slow.
SLOW = pytest.mark.slow
CASES = [pytest.param("core", "SIGINT"), pytest.param("core", "SIGKILL", marks=SLOW),
         pytest.param("core", "SIGTERM", marks=SLOW),
         pytest.param("compiled", "SIGINT", marks=SLOW),
         pytest.param("fmu", "SIGINT", marks=SLOW), pytest.param("fmu", "SIGKILL", marks=SLOW)]


def _files(out: Path) -> dict[str, str]:
    """Every file of OUT but the staging folder and the folder's lock (an empty file a
    SIGKILL leaves, taken and removed by the next command): name -> sha256."""
    return {str(p.relative_to(out)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(out.rglob("*")) if p.is_file() and p.name != LOCK_FILE
            and staging.INCOMPLETE not in p.relative_to(out).parts}


def _as_from_a_terminal() -> None:
    """Ctrl-C's default disposition in the child, as a terminal's command has it: a test
    run started in the background of a script (bash's `cmd &`) ignores SIGINT, its
    children inherit that, and `mrise run` rightly leaves an ignored signal ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _mrise(args: list[str], env: dict, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "harness.cli", "run", "--no-progress",
                             *args], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=_as_from_a_terminal, **kwargs)


def _rows(path: Path) -> int:
    try:
        return path.read_bytes().count(b"\n")
    except OSError:
        return 0


@pytest.mark.parametrize(("engine", "name"), CASES)
def test_a_killed_run_leaves_the_earlier_results_byte_for_byte(engine, name, tmp_path):
    sig, status = SIGNALS[name]
    env = {**os.environ, "MPLCONFIGDIR": str(tmp_path / "mpl")}
    out = tmp_path / "out"
    engine_args = LONG[engine][:2] if engine != "fmu" else []
    first = _mrise([*engine_args, *SHORT, "--out", str(out)], env)
    assert first.wait(600) == 0, first.communicate()
    before = _files(out)
    assert {"result.csv", "metrics.json"} <= set(before)

    run = _mrise([*LONG[engine], "--out", str(out)], env)
    try:
        partial = out / staging.INCOMPLETE / "result.csv"
        deadline = time.monotonic() + 600
        while _rows(partial) < 2 and run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        assert run.poll() is None, run.communicate()
        run.send_signal(sig)
        stdout, stderr = run.communicate(timeout=120)
    finally:  # a run that outlived the test would go on for its 5000 s
        if run.poll() is None:
            run.kill()
            run.wait()
    assert run.returncode == status, (run.returncode, stdout, stderr)

    assert _files(out) == before, "the earlier results changed"
    assert _rows(partial) >= 1 and not (out / staging.INCOMPLETE / "metrics.json").exists()
    if sig != signal.SIGKILL:
        text = stdout + stderr
        assert "interrupted" in stderr and str(out / staging.INCOMPLETE) in stderr, text
        for never in ("Traceback", "KeyboardInterrupt", "failed", "error"):
            assert never not in text, (never, text)

    again = _mrise([*engine_args, *SHORT, "--out", str(out)], env)
    assert again.wait(600) == 0, again.communicate()
    assert not (out / staging.INCOMPLETE).exists()
    assert set(_files(out)) == set(before)


# -- the commit -----------------------------------------------------------------------------

def _staged(tmp_path: Path) -> tuple[staging.Staging, dict[str, bytes], dict[str, bytes]]:
    """An OUT with an earlier run's files and a staging folder with a new run's (without
    one of the old figures)."""
    out = tmp_path / "out"
    names = ("result.csv", "metrics.json", "a.png", "b.png")
    old = {n: f"old {n}".encode() for n in names}
    out.mkdir()
    for n, data in old.items():
        (out / n).write_bytes(data)
    s = staging.Staging(out, {".": names})
    s.prepare()
    new = {n: f"new {n}".encode() for n in names[:3]}
    for n, data in new.items():
        (s.folder() / n).write_bytes(data)
    return s, old, new


@settings(max_examples=40, deadline=None, derandomize=True)
@given(done=st.integers(0, 4))
def test_a_commit_cut_short_anywhere_is_finished_by_the_next_command(tmp_path_factory, done):
    """The commit's moves and removal cut after any number of them (a kill): what is in OUT
    then mixes the two runs only until recover() (the next command on OUT) finishes it."""
    tmp_path = tmp_path_factory.mktemp("commit")
    s, old, new = _staged(tmp_path)
    real_apply = staging._apply

    def cut(root: Path) -> None:
        plan = __import__("json").loads((root / staging.COMMIT).read_text())
        steps = [lambda a=a, b=b: os.replace(a, b) for a, b in plan["moves"]] + \
                [lambda f=f: os.unlink(f) for f in plan["removes"]]
        for step in steps[:done]:
            step()
        raise SystemExit("killed")

    staging._apply = cut
    try:
        with pytest.raises(SystemExit):
            s.commit()
    finally:
        staging._apply = real_apply
    assert staging.recover(s.out)
    got = {p.name: p.read_bytes() for p in s.out.iterdir() if p.is_file()}
    assert got == new, got
    assert not s.root.exists()


def test_a_folder_named_incomplete_that_is_not_a_staging_folder_is_refused(tmp_path):
    out = tmp_path / "out"
    (out / staging.INCOMPLETE).mkdir(parents=True)
    (out / staging.INCOMPLETE / "mine.txt").write_text("a user's file")
    with pytest.raises(staging.OutputRefusedError, match="not an mrise staging folder"):
        staging.Staging(out, {".": ("result.csv",)}).prepare()
    assert (out / staging.INCOMPLETE / "mine.txt").read_text() == "a user's file"


def test_the_report_and_a_resumed_sweep_ignore_a_staging_folder(tmp_path, capsys):
    """A sweep folder that also holds a run's OUT/incomplete/ (its own runs.csv, a
    result.csv): the report and a resumed sweep read only the sweep's files."""
    from harness.cli import main
    from harness.studies.executors import SerialExecutor
    from harness.studies.runs_table import read_runs
    from harness.studies.sweep import SweepSpec, run_sweep
    from tests.helpers.sweep_fakes import FakeFactory

    spec = SweepSpec(controllers=("mrise",), unc=(0.0, 0.1), magnitudes=(1.0,),
                     stop_time=1.0, t_on=0.5)
    out = tmp_path / "sweep"
    run_sweep(spec, out, SerialExecutor(FakeFactory()), progress=False)
    before = read_runs(out)
    junk = out / staging.INCOMPLETE
    junk.mkdir()
    (junk / staging.MARKER).write_text("")
    (junk / "runs.csv").write_text("case_id,controller,status\nx,mrise,error\n")
    (junk / "result.csv").write_text("time\n0\n")
    assert main(["report", str(out), "--out", str(tmp_path / "r.html")]) == 0
    capsys.readouterr()
    run_sweep(spec, out, SerialExecutor(FakeFactory()), progress=False)
    assert read_runs(out) == before
