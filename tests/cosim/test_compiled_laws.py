"""Every cascade law of the registry runs on the compiled engine, bit for bit as the core: the
letter's two, and a law registered from a module of its own (a PI law with its own state
width and constants, and no rate)."""

from __future__ import annotations

import importlib.util
import sys
import textwrap

import pytest

from mrise_fmu import controllers
from mrise_fmu.errors import ParameterError
from mrise_fmu.experiment import Experiment
from mrise_fmu.simulate import simulate

compiled = pytest.importorskip("mrise_fmu.compiled.engine")

PI_LAW = '''
"""A PI law per axis: u = -(k_s + 1) (e_dot + alpha_a e + alpha_b z), z the integral of e."""

INITIAL_STATE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # u, the integral z, started


def constants(k_u, k_s, beta, alpha_a, alpha_b, eps, z_floor):
    return (k_s + 1.0, alpha_a, alpha_b, z_floor)


def update(s, e, e_dot, e_ddot, h, k):
    gain, a, b, z_floor = k
    step = h if s[6] != 0.0 else 0.0
    z0, z1, z2 = s[3] + step * e[0], s[4] + step * e[1], s[5] + step * e[2]
    u2 = -gain * (e_dot[2] + a * e[2] + b * z2)
    if u2 < z_floor:
        u2 = z_floor
    return (-gain * (e_dot[0] + a * e[0] + b * z0), -gain * (e_dot[1] + a * e[1] + b * z1),
            u2, z0, z1, z2, 1.0)
'''


@pytest.fixture(scope="module")
def pi_law(tmp_path_factory):
    """The PI law as a module file of its own, registered as ``pi_test``: one module for the
    tests of this file (in one worker), so that its loop is compiled once."""
    path = tmp_path_factory.mktemp("pi_law") / "pi_test_law.py"
    path.write_text(textwrap.dedent(PI_LAW))
    spec = importlib.util.spec_from_file_location("pi_test_law", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(sys.modules, "pi_test_law", module)
        controllers.register_controller(controllers.Controller(
            "pi_test", module, "PiTestController", "PI", "#CC79A7", "a PI law of a test"))
        yield "pi_test"
        controllers.unregister_controller("pi_test")


def cascade_laws() -> list[str]:
    return [c.name for c in controllers.CONTROLLERS.values() if c.compiles]


def assert_bit_for_bit(sc: Experiment) -> None:
    ours, theirs = compiled.simulate_compiled(sc), simulate(sc)
    assert (ours.status, ours.diverged_at, ours.message) == (
        theirs.status, theirs.diverged_at, theirs.message)
    assert ours.table.tobytes() == theirs.table.tobytes()


@pytest.mark.parametrize("controller", cascade_laws())
@pytest.mark.parametrize("trajectory", ["helix", "hover"])
def test_every_cascade_law_of_the_registry_compiles_bit_for_bit(controller, trajectory):
    assert_bit_for_bit(Experiment(controller=controller, trajectory=trajectory, stop_time=2.0,
                                t_on=1.0, step=1e-3))


@pytest.mark.slow  # a module of its own: compiled on every clean clone
def test_a_law_of_its_own_module_compiles_bit_for_bit(pi_law):
    assert controllers.controller(pi_law).compiles
    assert_bit_for_bit(Experiment(controller=pi_law, trajectory="hover", stop_time=3.0,
                                t_on=1.0, step=1e-3))
    # It diverges as the core says it does (the helix's 4 m start is too much for it).
    assert_bit_for_bit(Experiment(controller=pi_law, stop_time=3.0, t_on=1.0, step=1e-3))


@pytest.mark.slow  # the PI law's module: compiled on every clean clone
def test_a_batch_of_several_laws_equals_their_single_runs(pi_law):
    scenarios = [Experiment(controller=name, trajectory="hover", stop_time=1.0, t_on=0.5,
                          step=1e-3) for name in ("rise", pi_law, "mrise", pi_law)]
    batch = compiled.simulate_batch(scenarios, threads=2)
    for sc, run in zip(scenarios, batch, strict=True):
        single = simulate(sc)
        assert run.status == single.status
        assert run.final_state == tuple(single.table[n][-1] for n in (
            "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "phi_dot", "theta_dot",
            "psi_dot"))
    assert batch[1].metrics == batch[3].metrics


def test_a_law_without_a_rate_is_refused_the_analytic_derivative_on_both_engines(pi_law):
    sc = Experiment(controller=pi_law, attitude_derivative="analytic", stop_time=0.1)
    for run in (simulate, compiled.simulate_compiled):
        with pytest.raises(ParameterError, match="has none and runs with the filter only"):
            run(sc)


def test_the_row_layout_follows_the_law_constants_width(pi_law):
    from mrise_fmu.compiled import arguments as compiled_arguments

    def packed(controller: str) -> tuple:
        sc = Experiment(controller=controller, stop_time=0.1)
        return compiled.pack_arguments(compiled_arguments.loop_arguments(sc))

    (mrise_layout, mrise_row), (pi_layout, pi_row) = packed("mrise"), packed(pi_law)
    widths = {name: width for name, width, _ in pi_layout.fields}
    assert widths["k_outer"] == widths["k_inner"] == 4  # PI's constants; MRISE has 9
    assert {name: width for name, width, _ in mrise_layout.fields}["k_outer"] == 9
    assert len(pi_row) == pi_layout.width == mrise_layout.width - 10 == len(mrise_row) - 10
