"""One writer per output folder; `mrise build` and a running sweep (issue 19, item 3)."""

from __future__ import annotations

import contextlib
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from harness.cli import main
from harness.cosim.files import LOCK_FILE, FolderBusyError, folder_lock
from harness.studies.executors import SerialExecutor
from harness.studies.runs_table import SweepDirError
from harness.studies.sweep import SweepSpec, run_sweep
from tests.helpers.fmu_fixtures import built_fmus  # noqa: F401 - a fixture
from tests.helpers.sweep_fakes import FakeFactory

RUN = ["run", "--engine", "core", "--stop-time", "0.05", "--t-on", "0.01", "--no-progress"]


@contextlib.contextmanager
def _held_by_a_child(code: str):
    """Runs `code` (which prints "held" once it holds its lock, then reads a line) in a child
    process until the block ends."""
    child = subprocess.Popen([sys.executable, "-c", textwrap.dedent(code)],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "held"
        yield
    finally:
        child.communicate("\n", timeout=30)
    assert child.returncode == 0


def held_by_another_process(folder: Path):
    """`folder`'s lock, held by a child process until the block ends."""
    return _held_by_a_child(f"""
        import sys
        from harness.cosim.files import folder_lock
        with folder_lock({str(folder)!r}):
            print("held", flush=True)
            sys.stdin.readline()
    """)


def held_by_an_older_sweep(folder: Path):
    """An older version's sweep in `folder`: an exclusive ``flock`` on ``.sweep.lock``, which
    it created and never removed."""
    return _held_by_a_child(f"""
        import fcntl, pathlib, sys
        folder = pathlib.Path({str(folder)!r})
        folder.mkdir(parents=True, exist_ok=True)
        with open(folder / ".sweep.lock", "a") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            print("held", flush=True)
            sys.stdin.readline()
    """)


def test_a_second_run_on_a_folder_is_refused_in_one_line(tmp_path, capsys):
    out = tmp_path / "o"
    with held_by_another_process(out):
        code = main([*RUN, "--out", str(out)])
    _, err = capsys.readouterr()
    assert code == 2
    (line,) = err.strip().splitlines()
    assert line.startswith("mrise run: error: --out: ") and "another mrise command" in line
    assert sorted(p.name for p in out.iterdir()) == []  # the lock file went with its holder


def test_a_run_and_a_sweep_exclude_each_other(tmp_path, capsys):
    out = tmp_path / "o"
    spec = SweepSpec(controllers=("mrise",), unc=(0.0,), magnitudes=(1.0,), stop_time=1.0,
                     t_on=0.5)
    with held_by_another_process(out), pytest.raises(SweepDirError, match="another mrise"):
        run_sweep(spec, out, SerialExecutor(FakeFactory()), progress=False)
    with folder_lock(out), pytest.raises(FolderBusyError), folder_lock(out):
        pass


def test_the_run_after_it_works_and_leaves_no_lock(tmp_path, capsys):
    out = tmp_path / "o"
    with held_by_another_process(out):
        pass
    assert main([*RUN, "--out", str(out)]) == 0
    assert (out / "result.csv").exists() and not (out / LOCK_FILE).exists()


def test_a_refused_sweep_leaves_no_lock_file(tmp_path):
    spec = SweepSpec(controllers=("mrise",), unc=(0.0,), magnitudes=(1.0,), stop_time=1.0,
                     t_on=0.5)
    run_sweep(spec, tmp_path, SerialExecutor(FakeFactory()), progress=False)
    other = SweepSpec(controllers=("rise",), unc=(0.0,), magnitudes=(1.0,), stop_time=1.0,
                      t_on=0.5)
    with pytest.raises(SweepDirError, match="different arguments"):
        run_sweep(other, tmp_path, SerialExecutor(FakeFactory()), progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs.csv", "sweep.json"]


def test_mrise_build_builds_under_the_build_lock(tmp_path, monkeypatch, capsys):
    import harness.fmus.cache as cache

    held = []

    @contextlib.contextmanager
    def lock(out_dir):
        held.append(out_dir)
        yield
        held.remove(out_dir)

    def build(out_dir, names=None, runtime_kind="bundled", fmi=None):
        assert held == [Path(out_dir).resolve()], "built without the build lock"
        return {}

    monkeypatch.setattr(cache, "build_lock", lock)
    monkeypatch.setattr(cache, "build_current", build)
    assert main(["build", "--out", str(tmp_path / "b")]) == 0


@pytest.mark.slow
def test_a_sweep_runs_on_the_fmus_it_started_with(tmp_path, monkeypatch, built_fmus):  # noqa: F811
    import shutil

    import harness.cosim.experiment as experiment
    from harness.fmus.cache import STAMP
    from harness.studies.sweep_runners import FmuRunnerFactory

    build = tmp_path / "build"
    build.mkdir()
    for path in [*built_fmus.values(), next(iter(built_fmus.values())).parent / STAMP]:
        shutil.copy2(path, build / path.name)
    monkeypatch.setattr(experiment, "DEFAULT_FMU_DIR", build)
    factory = FmuRunnerFactory.prepare()
    copy = Path(factory.fmu_dir)
    assert copy.parent.parent != build and copy != build
    original = {p.name: p.read_bytes() for p in build.glob("*.fmu")}
    for p in build.glob("*.fmu"):  # `mrise build` writes new FMUs meanwhile
        p.write_bytes(b"rebuilt")
    assert {p.name: p.read_bytes() for p in copy.glob("*.fmu")} == original
    runner = factory()
    from harness.studies.sweep import Case
    from mrise_fmu.experiment import LETTER

    outcome = runner(Case(LETTER.with_changes(unc=0.0, magnitude=1.0, stop_time=0.02)))
    assert outcome.status == "ok", outcome.message


def test_an_older_sweeps_lock_is_honoured_while_held_and_harmless_after(tmp_path, capsys):
    out = tmp_path / "o"
    spec = SweepSpec(controllers=("mrise",), unc=(0.0,), magnitudes=(1.0,), stop_time=1.0,
                     t_on=0.5)
    with held_by_an_older_sweep(out):
        code = main([*RUN, "--out", str(out)])
        with pytest.raises(SweepDirError, match="another mrise"):
            run_sweep(spec, out, SerialExecutor(FakeFactory()), progress=False)
    _, err = capsys.readouterr()
    assert code == 2 and "another mrise command" in err
    assert not (out / "result.csv").exists() and not (out / "runs.csv").exists()
    # Left behind by a finished older sweep: not held, so the folder is free.
    assert main([*RUN, "--out", str(out)]) == 0
    assert (out / "result.csv").exists() and (out / ".sweep.lock").exists()


def test_an_older_sweeps_lock_that_is_a_link_is_not_followed(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / ".sweep.lock").symlink_to(tmp_path / "elsewhere")
    with folder_lock(out):
        pass
    assert not (tmp_path / "elsewhere").exists()


def test_compare_holds_each_controllers_folder(tmp_path, capsys):
    out = tmp_path / "o"
    with held_by_another_process(out / "rise"):
        code = main([*RUN, "--compare", "mrise,rise", "--out", str(out)])
    _, err = capsys.readouterr()
    assert code == 2
    (line,) = err.strip().splitlines()
    assert "another mrise command" in line and str(out / "rise") in line
    assert not (out / "mrise" / "result.csv").exists()  # refused before any run
