"""docs/ADD-A-SIGNAL.md stays true: its blocks, run as written, add a reference and a
disturbance that the FMUs' ports, the CLI, the core and the compiled loop take from the
registry; and the whole page, followed in a copy of the repository, runs on the fmu, core and
compiled engines and in a sweep, and leaves ruff and the tests that read the registries
green."""

from __future__ import annotations

import math
import re
import sys
import types
from pathlib import Path

import pytest

from harness.cli import build_parser
from mrise_fmu import disturbances, interface, references, signals
from mrise_fmu.errors import ParameterError
from mrise_fmu.experiment import Experiment
from mrise_fmu.simulate import simulate
from tests.helpers.repo_copy import FollowedRepository, fenced

DOC = Path(__file__).resolve().parents[1] / "docs" / "ADD-A-SIGNAL.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), re.DOTALL)


def _module(monkeypatch, name: str, source: str) -> types.ModuleType:
    module = types.ModuleType(name)
    module.__package__ = name.rpartition(".")[0]
    exec(compile(source, name.replace(".", "/") + ".py", "exec"), module.__dict__)  # noqa: S102
    monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.setattr(sys.modules[module.__package__], name.rpartition(".")[2], module,
                        raising=False)
    return module


@pytest.fixture
def signals_registered(monkeypatch):
    """Blocks 1 and 2 as the kernel modules, blocks 3-4 and 5-6 run in the registry modules'
    namespaces (in a repository where the page was followed: the real modules and entries)."""
    if "circle" in signals.REFERENCES:
        yield
        return
    circle, gust, ref_imports, ref_entry, dist_imports, dist_entry = python_blocks()
    _module(monkeypatch, "mrise_fmu.kernels.circle", circle)
    _module(monkeypatch, "mrise_fmu.kernels.gust", gust)
    try:
        for registry, source in ((references, ref_imports + ref_entry),
                                 (disturbances, dist_imports + dist_entry)):
            exec(compile(source, registry.__file__, "exec"), dict(vars(registry)))  # noqa: S102
        yield
    finally:
        signals.unregister_signal("reference", "circle")
        signals.unregister_signal("disturbance", "gust")


def circle_gust() -> Experiment:
    """The new signals' experiment, made once they are registered (an Experiment checks its
    names when it is made)."""
    return Experiment(trajectory="circle", disturbance="gust", t_on=1.0, stop_time=4.0,
                      step=1e-3)


def test_the_doc_has_the_six_blocks():
    assert len(python_blocks()) == 6


def test_the_generators_ports_come_from_the_registry(signals_registered):
    reference = interface.COMPONENTS[interface.TRAJECTORY_GENERATOR]
    disturbance = interface.COMPONENTS[interface.DISTURBANCE_GENERATOR]
    assert "circle" in reference.port("trajectory").allowed
    assert "gust" in disturbance.port("kind").allowed
    altitude, duration = reference.port("altitude"), disturbance.port("duration")
    assert (altitude.unit, altitude.start) == ("m", 1.0)
    assert (duration.unit, duration.start) == ("s", 2.0)
    assert duration.refusal(0.0) == ("invalid parameter 'duration': must be a finite number "
                                     "> 0, got 0.0")
    # The letter's ports keep their order; the new ones come after.
    assert [p.name for p in reference.parameters][:7] == [
        "trajectory", "speed", "radius", "climb_rate", "x_target", "y_target", "z_target"]


def test_the_cli_offers_them_and_its_help_lists_them(signals_registered, capsys):
    parser = build_parser()
    args = parser.parse_args(["run", "--trajectory", "circle", "--disturbance", "gust"])
    assert (args.trajectory, args.disturbance) == ("circle", "gust")
    sweep = parser.parse_args(["sweep", "--trajectory", "circle", "--disturbance", "gust",
                               "--out", "unused"])
    assert (sweep.trajectory, sweep.disturbance) == ("circle", "gust")
    with pytest.raises(SystemExit):
        parser.parse_args(["run", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "circle: a circle of the radius at a constant altitude" in text
    assert "gust: a 1-cos gust of the magnitude along x and y over duration s" in text


def test_the_core_runs_them_and_the_gust_is_a_1_cos(signals_registered):
    result = simulate(circle_gust())
    assert result.status == "ok", result.message
    t, d_x = result.table["time"], result.table["d_x"]
    during = (t > 1.0) & (t < 3.0)
    assert (d_x[~during] == 0.0).all() and (d_x[during] > 0.0).all()
    assert d_x.max() == pytest.approx(10.0, rel=1e-6)  # i = 10 at t_on + duration / 2
    assert (result.table["zd"] == 1.0).all()  # the circle's altitude
    final = result.table[-1]
    assert math.dist((final["x"], final["y"]), (final["xd"], final["yd"])) < 0.5


@pytest.mark.slow  # a module with the new signals: compiled on every clean clone
def test_the_compiled_engine_runs_them_bit_for_bit(signals_registered):
    from mrise_fmu.compiled import simulate_compiled

    experiment = circle_gust()
    assert simulate_compiled(experiment).table.tobytes() == simulate(experiment).table.tobytes()


def test_their_parameters_are_checked_in_one_line(signals_registered):
    with pytest.raises(ParameterError, match="'duration': must be a finite number > 0"):
        disturbances.make_disturbance("gust", duration=-1.0)
    assert references.make_reference("circle", altitude=2.0).evaluate(0.0)[2] == 2.0
    with pytest.raises(ParameterError, match="'altitude'"):
        references.make_reference("circle", altitude=math.nan)


def test_a_parameter_declared_twice_otherwise_is_refused(signals_registered):
    other = signals.SignalParameter("radius", 2.0, "m", "another radius")
    with pytest.raises(ParameterError, match="share the one declaration"):
        signals.register_signal(signals.Signal("other_circle", "reference",
                                               references.kernel.helix, (other,), "x"))
    assert "other_circle" not in signals.REFERENCES


def test_without_registration_they_are_unknown():
    if "circle" in signals.REFERENCES:
        pytest.skip("this repository has followed the page: circle is registered")
    with pytest.raises(SystemExit):
        build_parser().parse_args(["run", "--trajectory", "circle"])
    with pytest.raises(ParameterError, match="must be one of sinusoid, step, none"):
        disturbances.make_disturbance("gust")


@pytest.mark.slow  # runs the page's commands in the followed copy (its FMUs built there)
def test_following_the_page_in_a_copy_of_the_repository(followed_repo: FollowedRepository):
    """Steps 1-3 are done by the fixture (tests/helpers/repo_copy.py): the files edited as
    the page says, `mrise ports`. Step 4 here, each command as written, shortened to 1 s (one
    cell for the sweep); then ruff and the registry readers' fast tests in the copy."""
    repo = followed_repo.path
    page = (repo / "docs" / "PORTS.md").read_text()
    assert "`altitude`" in page and "`duration`" in page and "circle" in page
    short = ["--stop-time", "1.0", "--t-on", "0.25", "--no-progress"]
    (use,) = [b for b in fenced(DOC, "sh") if "mrise run" in b]
    followed_repo.run_commands(use, short)
    runs = followed_repo.metrics(("out/circle", "out/circle-core", "out/circle-compiled"))
    assert all(m["status"] == "ok" for m in runs.values()), runs
    assert runs["out/circle-core"]["rms"] == runs["out/circle-compiled"]["rms"]
    for group, value in runs["out/circle"]["rms"].items():
        assert value == pytest.approx(runs["out/circle-core"]["rms"][group], rel=1e-9)
    rows = (repo / "out" / "sweep-circle" / "runs.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",ok," in row for row in rows[1:])
    followed_repo.assert_checks_pass()
