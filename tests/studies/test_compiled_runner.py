"""The compiled engine of sweeps, studies and ``mrise run``: the core engine's rows, faster."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from harness.cli import main
from harness.studies.compare import run_compare
from harness.studies.executors import ExecutorSettings, make_executor
from harness.studies.sweep import Case, SpecError, SweepSpec, make_cases, run_case
from harness.studies.sweep_runners import CoreRunnerFactory
from mrise_fmu.actuation import RotorParams
from mrise_fmu.experiment import LETTER
from mrise_fmu.sensors import ImuParams

pytest.importorskip("numba")
from harness.studies.compiled_runner import CompiledRunnerFactory  # noqa: E402


def assert_rows_equal(ours: dict, theirs: dict, rel: float = 1e-12) -> None:
    """Same columns, same text, numbers to ``rel`` (the wall time aside)."""
    assert ours.keys() == theirs.keys()
    for key, value in theirs.items():
        if key == "wall_time_s":
            continue
        if isinstance(value, float) and math.isfinite(value):
            assert ours[key] == pytest.approx(value, rel=rel, abs=0.0), key
        else:
            assert ours[key] == value, key


def test_compiled_rows_equal_the_core_rows_hover_effort_included():
    spec = SweepSpec(unc=(0.0, 0.3), magnitudes=(10.0,), stop_time=2.0, monte_carlo=2,
                     seed=5, t_on=1.0, output_interval=0.005)
    cases = make_cases(spec)
    # A gains override (the comparison studies'), the paper's preset (diverges) and a run
    # shorter than t_on (an empty window).
    cases += [cases[0].with_changes(gains=replace(cases[0].experiment.gains, k_s1=3.0)),
              cases[1].with_changes(preset="paper"), cases[0].with_changes(stop_time=0.5)]
    compiled, core = CompiledRunnerFactory.prepare()(), CoreRunnerFactory()()
    rows = [(run_case(compiled, c), run_case(core, c)) for c in cases]
    for ours, theirs in rows:
        assert_rows_equal(ours, theirs)
        if ours["status"] == "ok":
            assert ours["control_effort.U1_hover_dev_rms"] > 0
    assert [r["status"] for r, _ in rows].count("diverged") == 1


@pytest.mark.parametrize("changes, culprit", [
    ({"controllers": ("mrise", "se3")}, "not 'se3'"),
    ({"sensor": ImuParams()}, "sensor"),
    ({"rotors": RotorParams()}, "rotors"),
])
def test_a_spec_the_compiled_loop_cannot_run_is_refused(changes, culprit):
    with pytest.raises(SpecError, match="engine compiled") as info:
        SweepSpec(engine="compiled", **changes)
    assert culprit in str(info.value)
    SweepSpec(engine="core", **changes)  # the core engine runs it


def test_sweep_cli_refuses_before_writing(tmp_path, capsys):
    out = tmp_path / "sweep"
    assert main(["sweep", "--engine", "compiled", "--controllers", "se3", "--out",
                 str(out)]) == 2
    assert "se3" in capsys.readouterr().err and not out.exists()


def _run_metrics(tmp_path, engine: str, *extra: str) -> dict:
    out = tmp_path / engine
    assert main(["run", "--engine", engine, "--stop-time", "1", "--t-on", "0.5",
                 "--no-progress", "--out", str(out), *extra]) == 0
    return json.loads((out / "metrics.json").read_text())


def test_run_on_the_compiled_engine_equals_the_core_engine(tmp_path):
    extra = ("--controller", "rise", "--uncertainty", "independent", "--seed", "2")
    ours, theirs = _run_metrics(tmp_path, "compiled", *extra), _run_metrics(tmp_path, "core",
                                                                            *extra)
    assert ours["status"] == theirs["status"] == "ok"
    for window in ("rms", "rms_after_disturbance"):
        assert ours[window] == pytest.approx(theirs[window], rel=1e-12, abs=0.0)
    compiled_csv = (tmp_path / "compiled" / "result.csv").read_text().splitlines()
    assert compiled_csv[0] == (tmp_path / "core" / "result.csv").read_text().splitlines()[0]


@pytest.mark.parametrize("argv, culprit", [
    (["--mixer", "x"], "rotors"),
    (["--algorithm", "jacobi"], "--algorithm jacobi needs --engine fmu"),
    (["--connections-start", "zero"], "--connections-start zero needs --engine fmu"),
    (["--controller", "se3"], "controller: the compiled engine runs the cascade laws"),
])
def test_run_refuses_what_the_compiled_engine_cannot_run(argv, culprit, tmp_path, capsys):
    assert main(["run", "--engine", "compiled", "--stop-time", "0.1", "--out",
                 str(tmp_path), *argv]) == 2
    assert culprit in capsys.readouterr().err


@pytest.mark.slow  # worker processes
def test_compare_study_on_the_compiled_engine_equals_the_core_engine():
    base = Case(LETTER.with_changes(unc=0.2, magnitude=10.0, stop_time=0.5, step=1e-3,
                                    t_on=0.25))

    def study(factory) -> dict:
        executor = make_executor(ExecutorSettings(workers=1), factory)
        return run_compare(executor, base, (0.5, 2.0)).to_json()

    ours, theirs = study(CompiledRunnerFactory.prepare()), study(CoreRunnerFactory())
    assert json.dumps(ours, sort_keys=True) == json.dumps(theirs, sort_keys=True)


@pytest.mark.slow
def test_the_cache_marker_names_the_function_every_compiled_run_calls():
    from mrise_fmu.compiled import arguments as compiled_arguments
    from mrise_fmu.compiled import cache as compile_cache
    from mrise_fmu.compiled import engine as compiled
    from mrise_fmu.experiment import Experiment

    sc = Experiment(stop_time=0.01, step=1e-3)
    layout, _ = compiled.pack_arguments(compiled_arguments.loop_arguments(sc))
    entry = compiled.loop_module(sc, layout)
    assert getattr(entry, compile_cache.LOOP).py_func.__name__ == compile_cache.LOOP


@pytest.mark.slow  # compiles the loop in an empty cache, every run (17 s of CPU)
def test_prepare_compiles_once_then_leaves_the_cache_to_the_workers(tmp_path):
    """The sweep's process compiles a version the machine has not compiled yet (its workers
    must not each compile it); once compiled, it neither imports numba nor loads the loop."""
    script = ("import sys\n"
              "from harness.studies.compiled_runner import CompiledRunnerFactory\n"
              "CompiledRunnerFactory.prepare()\n"
              "print('mrise_fmu.compiled.engine' in sys.modules, 'numba' in sys.modules)\n")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    root = Path(__file__).resolve().parents[2]
    runs = [subprocess.run([sys.executable, "-c", script], cwd=root, env=env,
                           capture_output=True, text=True) for _ in range(2)]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr + runs[1].stderr
    assert "compiling" in runs[0].stderr and runs[0].stdout.split() == ["True", "True"]
    assert "compiling" not in runs[1].stderr and runs[1].stdout.split() == ["False", "False"]


WORKER_PROBE = """
import json, sys
from harness.studies.compiled_runner import CompiledRunnerFactory, warm_case
factory = CompiledRunnerFactory(("mrise",))
runner = factory.in_worker() if sys.argv[1] == "worker" else factory()
case = warm_case("mrise").with_changes(stop_time=0.2, magnitude=1.0)
table = runner.run_table(case).table
registries = "numba.np.arraymath" in sys.modules  # numba's registries import it
from numba.np import linalg
print(json.dumps({"scipy.linalg": "scipy.linalg" in sys.modules, "registries": registries,
                  "probe skipped": linalg.ensure_blas.__module__ != "numba.np.linalg",
                  "rows": [[float(v) for v in row] for row in table[-3:]]}))
"""


@pytest.mark.slow  # two fresh interpreters loading numba
def test_a_pool_worker_skips_numbas_blas_probe_and_registries_and_runs_the_same_loop():
    """A worker of the sweep's own pool makes its runner with numba's BLAS probe answered
    (no scipy.linalg import) and its cached loop loaded without numba's registries (half of
    its start-up together), and runs the same loop to the bit; a runner made in any other
    process (the API's, a Dask worker's) leaves numba as it is."""
    seen = {}
    for kind in ("worker", "elsewhere"):
        done = subprocess.run([sys.executable, "-c", WORKER_PROBE, kind], capture_output=True,
                              text=True, timeout=300, cwd=Path(__file__).resolve().parents[2])
        assert done.returncode == 0, done.stderr[-2000:]
        seen[kind] = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen["worker"]["probe skipped"] and not seen["worker"]["scipy.linalg"]
    assert not seen["worker"]["registries"]
    assert not seen["elsewhere"]["probe skipped"] and seen["elsewhere"]["scipy.linalg"]
    assert seen["elsewhere"]["registries"]
    assert seen["worker"]["rows"] == seen["elsewhere"]["rows"]
