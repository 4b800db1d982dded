"""docs/ADD-A-CONTROLLER.md stays true: what it says a law computes (u from rest; a plain PD
that does not start from rest flips on the helix), its blocks, run as written, add a
controller that the CLI offers, the build makes and the core and compiled loops run (bit for
bit alike); and the whole page, followed in a copy of the repository, runs on every engine
and leaves ruff and the tests that read the registries green."""

from __future__ import annotations

import math
import re
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from harness.cli import build_parser
from harness.cli.sweep import spec_from_args
from harness.fmus.build import fmu_names, script_source
from harness.results.plots import _colour
from mrise_fmu import controllers, interface
from mrise_fmu.experiment import LETTER, LETTER_COMPARED, Experiment
from mrise_fmu.simulate import simulate
from tests.helpers.repo_copy import FollowedRepository, fenced

DOC = Path(__file__).resolve().parents[1] / "docs" / "ADD-A-CONTROLLER.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), re.DOTALL)


def _law_module(monkeypatch, name: str, source: str) -> types.ModuleType:
    """`source` as the module mrise_fmu.controllers.`name`."""
    module = types.ModuleType(f"mrise_fmu.controllers.{name}")
    module.__package__ = "mrise_fmu.controllers"
    exec(compile(source, f"mrise_fmu/controllers/{name}.py", "exec"), module.__dict__)  # noqa: S102
    monkeypatch.setitem(sys.modules, module.__name__, module)
    monkeypatch.setattr(controllers, name, module, raising=False)
    return module


@pytest.fixture
def pid_registered(monkeypatch):
    """Block 1 as the module mrise_fmu.controllers.pid, blocks 2 and 3 run inside the package
    (in a repository where the page was followed, the real module and entry)."""
    if "pid" in controllers.CONTROLLERS:
        yield controllers.CONTROLLERS["pid"]
        return
    law_source, import_source, entry_source = python_blocks()
    _law_module(monkeypatch, "pid", law_source)
    namespace = dict(vars(controllers))  # the package's globals, as in its __init__.py
    try:
        exec(compile(import_source + entry_source, "mrise_fmu/controllers/__init__.py", "exec"),  # noqa: S102
             namespace)
        yield controllers.CONTROLLERS["pid"]
    finally:
        controllers.unregister_controller("pid")


# The page's counter-example (in its prose): a PD that maps the errors to u directly.
PLAIN_PD = '''
INITIAL_STATE = (0.0, 0.0, 0.0)


def constants(k_u, k_s, beta, alpha_a, alpha_b, eps, z_floor):
    return (k_s + 1.0, alpha_a, z_floor)


def update(state, e, e_dot, e_ddot, h, k):
    gain, alpha_a, z_floor = k
    u = [-gain * (e_dot[j] + alpha_a * e[j]) for j in range(3)]
    return (u[0], u[1], max(u[2], z_floor))
'''


def test_the_doc_has_the_three_blocks():
    assert len(python_blocks()) == 3


def test_the_new_controller_is_in_the_registry_and_the_fmu_list(pid_registered):
    assert pid_registered.law.__name__ == "mrise_fmu.controllers.pid"
    assert "PidController" in fmu_names()
    assert interface.fmus()["PidController"].role == "controller"
    assert interface.COMPONENTS["PidController"].inputs == interface.COMPONENTS[
        "MriseController"].inputs
    script, source = script_source("PidController")
    assert script == "mrise_pid_controller.py"
    assert "class PidController(base.ControllerSlave)" in source and 'law = "pid"' in source


def test_the_cli_offers_it(pid_registered):
    parser = build_parser()
    assert parser.parse_args(["run", "--controller", "pid"]).controller == "pid"
    assert parser.parse_args(["bench", "--controller", "pid"]).controller == "pid"
    args = parser.parse_args(["sweep", "--controllers", "mrise,pid", "--out", "unused"])
    assert spec_from_args(args).controllers == ("mrise", "pid")
    # The letter's comparison stays the default; a new law is a choice, not a default.
    assert parser.parse_args(["sweep", "--out", "unused"]).controllers == LETTER_COMPARED
    assert _colour("PID", 0) == "#E69F00"


def pid_helix(stop_time: float = 2.0) -> Experiment:
    """PID in the letter's case (helix 4 m away, unc 0.2), made once PID is registered (an
    Experiment checks its controller when it is made)."""
    return LETTER.with_changes(controller="pid", stop_time=stop_time)


def test_it_starts_from_rest_and_tracks_the_helix(pid_registered):
    law = pid_registered.law
    k = law.constants(0.01, 5.0, 0.5, 5.0, 2.5, 1.0, -8.8)
    # Whatever the errors of the first sample, u stays 0 (hover): the law starts from rest.
    for e in ((0.0, -4.0, 0.0), (3.0, 1e3, -7.0)):
        assert law.update(law.INITIAL_STATE, e, (1.0, 2.0, 3.0), (9.0, 9.0, 9.0), 2.5e-4,
                          k)[:3] == (0.0, 0.0, 0.0)
    table = simulate(pid_helix()).table
    assert all(math.isfinite(v) for v in table[-1].tolist())
    error = [math.dist((r["x"], r["y"], r["z"]), (r["xd"], r["yd"], r["zd"]))
             for r in (table[0], table[-1])]
    assert error[0] == pytest.approx(4.0) and error[1] < 0.25  # from 4 m onto the helix
    assert np.abs(table["phi"]).max() < 1.0  # no flip on the way


def test_a_plain_pd_asks_for_a_jump_and_flips_on_the_helix(monkeypatch):
    """The page's numbers: u1 = (24, 120, 6) m/s^2 from the first samples on, a desired roll
    of -1.34 rad, diverged at 0.40 s (the letter's case: 0.25 ms step, tuned gains)."""
    module = _law_module(monkeypatch, "plain_pd", PLAIN_PD)
    controllers.register_controller(controllers.Controller(
        "plain_pd", module, "PlainPdController", "plain PD", "#000000", "a plain PD"))
    try:
        result = simulate(LETTER.with_changes(controller="plain_pd", stop_time=1.0,
                                              output_interval=LETTER.step))
    finally:
        controllers.unregister_controller("plain_pd")
    first = result.table[1]  # the command at the first step after t0
    assert (first["u1_x"], first["u1_y"], first["u1_z"]) == pytest.approx((24, 120, 6), abs=0.05)
    assert first["phi_d"] == pytest.approx(-1.34, abs=0.005)
    assert result.status == "diverged" and result.diverged_at == pytest.approx(0.40, abs=0.005)


@pytest.mark.slow  # the PID law's module: compiled on every clean clone
def test_it_runs_compiled_bit_for_bit_as_in_process(pid_registered):
    """A law of a module of its own in a batch with others: tests/cosim/test_compiled_laws.py
    (the same mechanism for every law)."""
    from mrise_fmu.compiled import simulate_compiled

    core = simulate(pid_helix())
    compiled = simulate_compiled(pid_helix())
    assert compiled.status == core.status == "ok"
    assert compiled.table.tobytes() == core.table.tobytes()


def test_without_registration_it_is_unknown():
    if "pid" in controllers.CONTROLLERS:
        pytest.skip("this repository has followed the page: pid is registered")
    with pytest.raises(SystemExit):
        build_parser().parse_args(["run", "--controller", "pid"])
    assert "PidController" not in fmu_names()


@pytest.mark.parametrize("argv", [
    ["run", "--controller", "se3", "--stop-time", "0.1"],
    ["run", "--compare", "pid,se3", "--stop-time", "0.1"],
    ["sweep", "--controllers", "pid,se3", "--unc", "0", "--magnitude", "1", "--stop-time",
     "0.1", "--no-progress"],
    ["convergence", "--controllers", "se3", "--stop-time", "0.1"],
    ["bench", "--controller", "se3", "--no-libcosim", "--no-sweep"],
])
def test_the_compiled_engine_refuses_a_law_it_cannot_compile_in_one_line(
        pid_registered, tmp_path, capsys, argv):
    from harness.cli import main

    out = tmp_path / "out"
    if argv[0] != "bench":  # the bench always times the compiled engine
        argv = [*argv, "--engine", "compiled", "--out", str(out)]
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "the compiled engine runs the cascade laws" in line
    assert "(mrise, rise, pid), not 'se3'; use the core or FMU engine" in line
    assert not out.exists()


def test_the_registry_says_which_laws_compile(pid_registered):
    compiles = {c.name: c.compiles for c in controllers.CONTROLLERS.values()}
    assert compiles["mrise"] and compiles["rise"] and compiles["pid"]  # every cascade law
    assert not compiles["se3"]  # not a cascade


def test_a_law_module_without_its_functions_is_refused_in_one_line():
    from mrise_fmu.errors import ParameterError

    module = types.ModuleType("no_update_law")
    module.INITIAL_STATE, module.constants = (0.0, 0.0, 0.0), lambda *gains: gains
    with pytest.raises(ParameterError, match="no_update_law has no update"):
        controllers.register_controller(controllers.Controller(
            "no_update", module, "NoUpdateController", "X", "#000000", "a law without update"))
    assert "no_update" not in controllers.CONTROLLERS


@pytest.mark.slow  # runs the page's commands in the followed copy (its FMUs built there)
def test_following_the_page_in_a_copy_of_the_repository(followed_repo: FollowedRepository):
    """Steps 1-3 are done by the fixture (tests/helpers/repo_copy.py): the files edited as
    the page says, `mrise ports`. Step 4 here, each command as written, shortened to 0.5 s
    (one cell for the sweep); then ruff and the registry readers' fast tests in the copy."""
    repo = followed_repo.path
    assert "| PidController |" in (repo / "docs" / "PORTS.md").read_text()
    short = ["--stop-time", "0.5", "--t-on", "0.25", "--no-progress"]
    use = [b for b in fenced(DOC, "sh") if "mrise run" in b][0]
    refusal = fenced(DOC, "")[-1]
    followed_repo.run_commands(use, short)
    runs = followed_repo.metrics(("out/pid", "out/pid-core", "out/pid-compiled"))
    assert all(m["status"] == "ok" for m in runs.values()), runs
    # The three engines agree: the core and compiled bit for bit, the FMUs to round-off.
    assert runs["out/pid-core"]["rms"] == runs["out/pid-compiled"]["rms"]
    for group, value in runs["out/pid"]["rms"].items():
        assert value == pytest.approx(runs["out/pid-core"]["rms"][group], rel=1e-9)
    sweeps = [(repo / "out" / name / "runs.csv").read_text().splitlines()
              for name in ("sweep-pid", "sweep-pid-compiled")]
    for rows in sweeps:
        assert len(rows) == 3 and all(",ok," in row for row in rows[1:])
    assert (repo / "build" / "fmus" / "PidController.fmu").is_file()
    refused = followed_repo.run(["-m", "harness.cli", "run", "--controller", "se3", "--engine",
                                 "compiled", "--out", "out/se3-compiled", *short], expect=2)
    assert refused.stderr.strip() == refusal.strip()
    assert not (repo / "out" / "se3-compiled").exists()
    followed_repo.assert_checks_pass()
