"""docs/ADD-A-CONTROLLER.md stays true: its blocks, run as written, add a controller that the
CLI offers, the build makes and the core and compiled loops run (bit for bit alike); and the
whole page, followed in a copy of the repository, leaves ruff and the fast tests green."""

from __future__ import annotations

import math
import re
import sys
import types
from pathlib import Path

import pytest

from harness.cli import build_parser
from harness.cli.sweep import spec_from_args
from harness.fmus.build import fmu_names, script_source
from harness.results.plots import _colour
from mrise_fmu import controllers, interface
from mrise_fmu.experiment import LETTER_COMPARED, Experiment
from mrise_fmu.simulate import simulate
from tests.helpers.repo_copy import (
    copy_repository,
    fast_checks,
    load_metrics,
    run_commands,
    run_in,
)

DOC = Path(__file__).resolve().parents[1] / "docs" / "ADD-A-CONTROLLER.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), re.DOTALL)


@pytest.fixture
def pd_registered(monkeypatch):
    """Block 1 as the module mrise_fmu.controllers.pd, blocks 2 and 3 run inside the package
    (in a repository where the page was followed, the real module and entry)."""
    if "pd" in controllers.CONTROLLERS:
        yield controllers.CONTROLLERS["pd"]
        return
    law_source, import_source, entry_source = python_blocks()
    module = types.ModuleType("mrise_fmu.controllers.pd")
    module.__package__ = "mrise_fmu.controllers"
    exec(compile(law_source, "mrise_fmu/controllers/pd.py", "exec"), module.__dict__)  # noqa: S102
    monkeypatch.setitem(sys.modules, "mrise_fmu.controllers.pd", module)
    monkeypatch.setattr(controllers, "pd", module, raising=False)
    namespace = dict(vars(controllers))  # the package's globals, as in its __init__.py
    try:
        exec(compile(import_source + entry_source, "mrise_fmu/controllers/__init__.py", "exec"),  # noqa: S102
             namespace)
        yield controllers.CONTROLLERS["pd"]
    finally:
        controllers.unregister_controller("pd")


def test_the_doc_has_the_three_blocks():
    assert len(python_blocks()) == 3


def test_the_new_controller_is_in_the_registry_and_the_fmu_list(pd_registered):
    assert pd_registered.law.__name__ == "mrise_fmu.controllers.pd"
    assert "PdController" in fmu_names()
    assert interface.fmus()["PdController"].role == "controller"
    assert interface.COMPONENTS["PdController"].inputs == interface.COMPONENTS[
        "MriseController"].inputs
    script, source = script_source("PdController")
    assert script == "mrise_pd_controller.py"
    assert "class PdController(base.ControllerSlave)" in source and 'law = "pd"' in source


def test_the_cli_offers_it(pd_registered):
    parser = build_parser()
    assert parser.parse_args(["run", "--controller", "pd"]).controller == "pd"
    assert parser.parse_args(["bench", "--controller", "pd"]).controller == "pd"
    args = parser.parse_args(["sweep", "--controllers", "mrise,pd", "--out", "unused"])
    assert spec_from_args(args).controllers == ("mrise", "pd")
    # The letter's comparison stays the default; a new law is a choice, not a default.
    assert parser.parse_args(["sweep", "--out", "unused"]).controllers == LETTER_COMPARED
    assert _colour("PD", 0) == "#E69F00"


def pd_hover() -> Experiment:
    """PD on the hover reference, made once PD is registered (an Experiment checks its
    controller when it is made)."""
    return Experiment(controller="pd", trajectory="hover", disturbance="none", unc=0.0,
                      stop_time=5.0)


def test_it_runs_in_process(pd_registered):
    result = simulate(pd_hover())
    final = result.table[-1]
    assert all(math.isfinite(v) for v in final.tolist())
    # PD without an integral holds the hover target of the reference (1, 1, 1) closely.
    assert math.dist((final["x"], final["y"], final["z"]),
                     (final["xd"], final["yd"], final["zd"])) < 0.05


def test_it_runs_compiled_bit_for_bit_as_in_process(pd_registered):
    from mrise_fmu.compiled import simulate_batch, simulate_compiled
    from mrise_fmu.metrics import compute_metrics

    core = simulate(pd_hover())
    compiled = simulate_compiled(pd_hover())
    assert compiled.status == core.status == "ok"
    assert compiled.table.tobytes() == core.table.tobytes()
    # A batch that mixes laws runs each law's loop and keeps the runs' order.
    mixed = [pd_hover(), Experiment(controller="mrise", trajectory="hover", stop_time=1.0),
             pd_hover()]
    batch = simulate_batch(mixed, t_on=None)
    assert [r.status for r in batch] == ["ok"] * 3
    assert batch[0].metrics["rms"] == batch[2].metrics["rms"]
    for run, sc in zip(batch, mixed, strict=True):
        expected = compute_metrics(simulate(sc).table, None)["rms"]
        assert run.metrics["rms"] == pytest.approx(expected, rel=1e-12)


def test_without_registration_it_is_unknown():
    if "pd" in controllers.CONTROLLERS:
        pytest.skip("this repository has followed the page: pd is registered")
    with pytest.raises(SystemExit):
        build_parser().parse_args(["run", "--controller", "pd"])
    assert "PdController" not in fmu_names()


@pytest.mark.parametrize("argv", [
    ["run", "--controller", "se3", "--stop-time", "0.1"],
    ["run", "--compare", "pd,se3", "--stop-time", "0.1"],
    ["sweep", "--controllers", "pd,se3", "--unc", "0", "--magnitude", "1", "--stop-time",
     "0.1", "--no-progress"],
    ["convergence", "--controllers", "se3", "--stop-time", "0.1"],
    ["bench", "--controller", "se3", "--no-libcosim", "--no-sweep"],
])
def test_the_compiled_engine_refuses_a_law_it_cannot_compile_in_one_line(
        pd_registered, tmp_path, capsys, argv):
    from harness.cli import main

    out = tmp_path / "out"
    if argv[0] != "bench":  # the bench always times the compiled engine
        argv = [*argv, "--engine", "compiled", "--out", str(out)]
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "the compiled engine runs the cascade laws" in line
    assert "(mrise, rise, pd), not 'se3'; use the core or FMU engine" in line
    assert not out.exists()


def test_the_registry_says_which_laws_compile(pd_registered):
    compiles = {c.name: c.compiles for c in controllers.CONTROLLERS.values()}
    assert compiles["mrise"] and compiles["rise"] and compiles["pd"]  # every cascade law
    assert not compiles["se3"]  # not a cascade


def test_a_law_module_without_its_functions_is_refused_in_one_line():
    from mrise_fmu.errors import ParameterError

    module = types.ModuleType("no_update_law")
    module.INITIAL_STATE, module.constants = (0.0, 0.0, 0.0), lambda *gains: gains
    with pytest.raises(ParameterError, match="no_update_law has no update"):
        controllers.register_controller(controllers.Controller(
            "no_update", module, "NoUpdateController", "X", "#000000", "a law without update"))
    assert "no_update" not in controllers.CONTROLLERS


def _fenced(language: str) -> list[str]:
    """The page's fenced blocks of `language` ("" for a plain one), in order."""
    blocks, current, opened = [], [], None
    for line in DOC.read_text().splitlines():
        if line.startswith("```") and opened is None:
            opened, current = line[3:].strip(), []
        elif line.startswith("```"):
            if opened == language:
                blocks.append("\n".join(current) + "\n")
            opened = None
        elif opened is not None:
            current.append(line)
    return blocks


@pytest.mark.slow  # copies the repository, builds its FMUs, runs its fast tests
def test_following_the_page_in_a_copy_of_the_repository(tmp_path):
    repo = copy_repository(tmp_path / "repo")
    law, import_line, entry = python_blocks()
    # Step 1: the law module. Step 2: the import line `from . import mrise, rise` as the page
    # writes it, the entry at the end of the file.
    (repo / "mrise_fmu" / "controllers" / "pd.py").write_text(law)
    registry = repo / "mrise_fmu" / "controllers" / "__init__.py"
    lines = registry.read_text().splitlines(keepends=True)
    (at,) = [k for k, line in enumerate(lines) if line == "from . import mrise, rise\n"]
    lines[at] = import_line
    registry.write_text("".join(lines) + "\n" + entry)
    # Step 3: the ports page.
    (ports,) = [b for b in _fenced("sh") if b.startswith("mrise ports")]
    run_in(repo, ["-m", "harness.cli", *ports.split()[1:]])
    assert "| PdController |" in (repo / "docs" / "PORTS.md").read_text()
    # Step 4, each command as written, shortened to 0.5 s (and one cell for the sweep).
    short = ["--stop-time", "0.5", "--t-on", "0.25", "--no-progress"]
    (use, refusal) = [b for b in _fenced("sh") if "mrise run" in b][0], _fenced("")[-1]
    run_commands(repo, use, short)
    runs = load_metrics(repo, ("out/pd", "out/pd-core", "out/pd-compiled"))
    assert all(m["status"] == "ok" for m in runs.values()), runs
    # The three engines agree: the core and compiled bit for bit, the FMUs to round-off.
    assert runs["out/pd-core"]["rms"] == runs["out/pd-compiled"]["rms"]
    for group, value in runs["out/pd"]["rms"].items():
        assert value == pytest.approx(runs["out/pd-core"]["rms"][group], rel=1e-9)
    sweeps = [(repo / "out" / name / "runs.csv").read_text().splitlines()
              for name in ("sweep-pd", "sweep-pd-compiled")]
    for rows in sweeps:
        assert len(rows) == 3 and all(",ok," in row for row in rows[1:])
    assert (repo / "build" / "fmus" / "PdController.fmu").is_file()
    refused = run_in(repo, ["-m", "harness.cli", "run", "--controller", "se3", "--engine",
                            "compiled", "--out", "out/se3-compiled", *short], expect=2)
    assert refused.stderr.strip() == refusal.strip()
    assert not (repo / "out" / "se3-compiled").exists()
    fast_checks(repo)  # make test-fast, in the copy
