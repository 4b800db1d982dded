"""The batch engine (``mrise_fmu.compiled.batch``): its agreement with the compiled engine,
its lanes, its vector math, its sweep rows and its refusals.

The 10,000-draw agreement on the letter's Monte Carlo is ``scripts/batch_agreement.py``
(docs/PERFORMANCE.md); here the same code paths on tens of draws and short horizons. Every
law and set-up is a module of its own that numba compiles (15-25 s of CPU on a clean clone):
the fast tier runs MRISE with the command filter, the letter's; the RISE law and the
analytic attitude derivative, each its own module, are `slow`.
"""

from __future__ import annotations

import csv
import math
import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness.cli import main
from harness.studies import agreement, batch_runner
from harness.studies.sweep import SpecError, SweepSpec, make_cases
from mrise_fmu.controllers import controller as controller_entry

numba = pytest.importorskip("numba")
from mrise_fmu.compiled import vector_math, vector_plant  # noqa: E402 - numba first

pytestmark = pytest.mark.skipif(vector_math.problem() is not None,
                                reason=f"batch engine: {vector_math.problem()}")

# 40 plants at +/-30 % (draw 38 flips at 0.17 s), 0.5 s: the letter's law (RISE's module:
# test_the_other_law_and_set_up_agree_too).
STUDY = SweepSpec(controllers=("mrise",), unc=(0.3,), magnitudes=(10.0,),
                  monte_carlo=40, stop_time=0.5, t_on=0.25, engine="batch")


@pytest.fixture(scope="module")
def study():
    return make_cases(STUDY)


def test_the_batch_engine_agrees_with_the_compiled_engine_draw_by_draw(study):
    result = agreement.compare(study, threads=2)
    assert 0 < result.diverged < len(study)  # both verdicts are exercised, masked lanes too
    assert result.passed, result.summary() + "".join(d.line() for d in result.disagreements)
    assert result.largest < 1e-11  # round-off: far below the promise


_FIRST_AND_LATER = """
from harness.studies.agreement import letter_monte_carlo
from mrise_fmu.compiled.batch import simulate_lockstep
cases = letter_monte_carlo(40, stop_time=1.0)
for r in simulate_lockstep([c.experiment for c in cases], threads=2):
    print(r.status, *(v.hex() for v in r.final_state), *sorted(r.metrics.items()))
"""


@pytest.mark.slow  # a fresh cache: the batch loop compiled once (~25 s)
def test_the_first_run_which_compiles_gives_the_later_runs_numbers(tmp_path):
    """A machine's first batch run compiles the loop, later runs load numba's cache: the
    same numbers to the bit (a numba prange loop over the blocks did not: its freshly
    compiled body fused multiply-adds otherwise than the cached one, 1e-13 apart)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    runs = [subprocess.run([sys.executable, "-c", _FIRST_AND_LATER], capture_output=True,
                           text=True, env=env, timeout=600) for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0], [r.stderr[-2000:] for r in runs]
    assert "compiling" in runs[0].stderr and "compiling" not in runs[1].stderr
    assert runs[0].stdout == runs[1].stdout and len(runs[0].stdout.splitlines()) == 40


def test_a_draw_does_not_depend_on_the_draws_beside_it(study):
    """Each lane computes its own draw: a draw alone gives, bit for bit, what it gives in a
    block of others, stopped ones among them (their lanes keep computing a live copy)."""
    from mrise_fmu.compiled.batch import simulate_lockstep

    together = simulate_lockstep([c.experiment for c in study])
    stopped = [k for k, r in enumerate(together) if r.status != "ok"]
    chosen = sorted({stopped[0], stopped[0] + 1, len(study) - 1, 0})
    for k in chosen:
        alone = simulate_lockstep([study[k].experiment])[0]
        assert (alone.status, alone.diverged_at, alone.final_state) == \
            (together[k].status, together[k].diverged_at, together[k].final_state)
        assert alone.metrics == together[k].metrics


# RISE's block loop is a module numba compiles on its own (about 16 s of CPU): the tests
# that load it run in one pytest-xdist worker, so it is compiled once, not once a worker.
RISE_LOOP = [pytest.mark.slow, pytest.mark.xdist_group("batch_rise_loop")]


@pytest.mark.parametrize("controllers", [
    ("mrise",), pytest.param(("mrise", "rise"), marks=RISE_LOOP)])  # slow: RISE's module
def test_runs_that_differ_beyond_the_plant_are_grouped(controllers):
    """A call with other magnitudes (and a law of its own) and another t_on gives each run
    what a call of its own gives (one block loop per group)."""
    from mrise_fmu.compiled.batch import simulate_lockstep

    cases = make_cases(SweepSpec(controllers=controllers, unc=(0.2,),
                                 magnitudes=(2.0, 10.0), monte_carlo=3, stop_time=0.3,
                                 t_on=0.1, engine="batch"))
    mixed = simulate_lockstep([c.experiment for c in cases])
    for k, case in enumerate(cases):
        alone = simulate_lockstep([case.experiment])[0]
        assert alone.metrics == mixed[k].metrics and alone.final_state == mixed[k].final_state


def _ulps(a: float, b: float) -> int:
    if a == b:
        return 0
    ia, ib = (struct.unpack("<q", struct.pack("<d", v))[0] for v in (a, b))
    return abs(ia - ib) if (ia >= 0) == (ib >= 0) else abs(ia) + abs(ib)


ALL = vector_math.INLINE
# Each function's bound as vector_math states it (sine and cosine, fdlibm's kernels: 1 ulp;
# tanh, e / (e + 2) of an expm1: 4; asin, atan2: 2 and 3).
ULPS = {"sin": 1, "cos": 1, "tanh": 4, "asin": 2, "atan2": 3}


def _vector_loop(name: str):
    function = getattr(vector_math.MATH, name)
    if name != "atan2":
        @numba.njit(error_model="numpy")
        def loop(x, y, out):
            for i in range(x.shape[0]):
                out[i] = function(x[i])
    else:
        @numba.njit(error_model="numpy")
        def loop(x, y, out):
            for i in range(x.shape[0]):
                out[i] = function(x[i], y[i])
    return loop


LOOPS = {name: _vector_loop(name) for name in ALL}
FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)
DOMAINS = {"sin": st.floats(-1e5, 1e5), "cos": st.floats(-1e5, 1e5), "tanh": FINITE,
           "asin": st.floats(-1.0, 1.0), "atan2": FINITE}


@pytest.mark.parametrize("name", ALL)
def test_the_loops_are_vectorised_without_a_call(name):
    x = np.linspace(-0.9, 0.9, 64)
    LOOPS[name](x, x + 1.5, np.empty_like(x))
    code = LOOPS[name].inspect_asm(LOOPS[name].signatures[0])
    # no call at all: the function's arithmetic, on 4 (ymm) or 8 (zmm) doubles at once
    assert re.search(r"\b[yz]mm\d", code)
    names = "|".join((*vector_math.INLINE, "sincos", "expm1", "exp", "atan", r"_ZGV\w+"))
    assert re.search(rf"\$({names})\b|call\w*\s+({names})\b", code) is None


@pytest.mark.parametrize("features, vectors, doubles", [
    ({"avx2": True, "avx512f": True}, "AVX-512", 8), ({"avx2": True, "avx512f": False}, "AVX2", 4),
    ({"avx2": False}, "none", 1)])
def test_the_target_names_the_widest_vectors(monkeypatch, features, vectors, doubles):
    """What ``mrise bench``'s host line says beside the model name (which does not tell a
    Zen 2 from a Zen 5)."""
    monkeypatch.setattr(vector_math.ll, "get_host_cpu_features", lambda: features)
    target = vector_math.target()
    assert (target["vectors"], target["doubles"]) == (vectors, doubles) and target["cpu"]


@pytest.mark.parametrize("name", ALL)
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_the_vector_functions_are_glibcs_within_their_ulps(name, data):
    """On lists long enough for the vector path, within each function's ulps."""
    x = np.array(data.draw(st.lists(DOMAINS[name], min_size=8, max_size=40)))
    y = np.array(data.draw(st.lists(FINITE, min_size=len(x), max_size=len(x))))
    out = np.empty_like(x)
    LOOPS[name](x, y, out)
    scalar = getattr(math, name)
    for k in range(len(x)):
        want = scalar(x[k]) if name != "atan2" else scalar(x[k], y[k])
        assert _ulps(out[k], want) <= ULPS[name], (name, x[k], y[k], out[k], want)


def test_asin_and_atan2_have_the_fits_polynomials():
    """The coefficients are scripts/fit_vector_math.py's, not typed in."""
    script = Path(__file__).resolve().parents[2] / "scripts" / "fit_vector_math.py"
    done = subprocess.run([sys.executable, str(script), "--check"], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("x", [math.nan, math.inf, -math.inf])
def test_sincos_of_inf_and_nan_is_nan_and_tanh_is_glibcs(x):
    out = np.empty(8)
    LOOPS["sin"](np.full(8, x), np.zeros(8), out)
    assert np.isnan(out).all()
    LOOPS["tanh"](np.full(8, x), np.zeros(8), out)
    assert np.array_equal(out, np.full(8, math.tanh(x)), equal_nan=True)


def _small_angle_loop():
    function = vector_math.sincos_small

    @numba.njit(error_model="numpy")
    def loop(x, sines, cosines):
        for i in range(x.shape[0]):
            sines[i], cosines[i] = function(x[i])
    return loop


SMALL = _small_angle_loop()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-vector_math.SMALL_ANGLE, vector_math.SMALL_ANGLE), min_size=8,
                max_size=40))
def test_the_small_angles_sine_and_cosine_are_glibcs_within_1_ulp(values):
    x = np.array(values)
    sines, cosines = np.empty_like(x), np.empty_like(x)
    SMALL(x, sines, cosines)
    for k, v in enumerate(x):
        assert _ulps(sines[k], math.sin(v)) <= 1 and _ulps(cosines[k], math.cos(v)) <= 1, v


def _vector_plant():
    """The batch engine's RK4 step and attitude state, compiled as it compiles them."""
    from mrise_fmu.compiled.vector_kernels import relinked
    from mrise_fmu.kernels import plant

    kernels = relinked(("mrise_fmu.kernels.law",))
    step = kernels.function(plant.rk4_step)
    attitude = kernels.function(plant.attitude_column)

    @numba.njit(error_model="numpy", fastmath={"contract"})  # as the batch engine
    def run(s, g1, inputs, damping, h, substeps):
        return step(s, g1, inputs, damping, h, substeps)

    @numba.njit(error_model="numpy", fastmath={"contract"})
    def state(phi, theta, psi):
        return attitude(phi, theta, psi)
    return run, state


VECTOR_RK4, ATTITUDE = _vector_plant()
ANGLE = st.floats(-1.5, 1.5)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(position=st.tuples(*[st.floats(-100.0, 100.0)] * 6),
       angles=st.tuples(ANGLE, ANGLE, st.floats(-50.0, 50.0)),
       rates=st.tuples(*[st.floats(-1.0, 1.0)] * 3),
       inputs=st.tuples(*[st.floats(-50.0, 50.0)] * 7),
       damping=st.tuples(*[st.floats(0.0, 5.0)] * 6), h=st.floats(1e-5, 2e-3),
       substeps=st.integers(1, 4))
def test_the_batch_engines_rk4_step_is_the_plants_to_round_off(position, angles, rates,
                                                              inputs, damping, h, substeps):
    """``compiled.vector_plant``'s step (every column by rotation, the engine's vector math)
    against ``kernels.plant``'s (glibc), for rates up to where a sub-step turns an angle by
    ``SMALL_ANGLE`` (``rates`` are fractions of it); the sines and cosines it carries out
    are its angles' own to round-off. Round-off includes the angles' own: a stage's angle
    is rounded to its ulp (7.1e-15 from 32 rad), which moves glibc's sine and cosine of it
    by as much, and the rotation does not round it (the attitude column apart by 1.3e-14
    at a yaw of 34 rad, 4e-16 at 21 rad): the bound is 1e-14 or 4 ulps of the largest
    angle."""
    from mrise_fmu.kernels import plant

    turn = vector_math.SMALL_ANGLE * substeps / h * 0.9  # stage rates differ a little
    s = (*position, *angles, *(turn * r for r in rates))
    want = plant.rk4_step(s, plant.attitude_column(*angles), inputs, damping, h, substeps)
    got = VECTOR_RK4(s, ATTITUDE(*angles), inputs, damping, h, substeps)
    s_got, g1_got = got[0], got[2]
    got = (s_got, got[1], g1_got[:3])
    bound = max(1e-14, 4 * math.ulp(max(abs(v) for v in (*angles, *s_got[6:9]))))
    for part_got, part_want in zip(got, want, strict=True):
        scale = max(1.0, *(abs(v) for v in part_want))
        for a, b in zip(part_got, part_want, strict=True):
            assert abs(a - b) <= bound * scale, (a, b, scale)
    exact = [f(angle) for angle in s_got[6:9] for f in (math.sin, math.cos)]
    assert all(abs(a - b) <= bound for a, b in zip(g1_got[3:], exact, strict=True))


def test_the_carried_sines_and_cosines_are_the_angles_own_after_each_resync():
    """A block's draws carry their attitude's sines and cosines from step to step by
    rotation, and every RESYNC steps they are computed from the angles again: after a
    multiple of RESYNC steps each lane's are ``attitude_state``'s of its angles, bit for
    bit (rotated 640 times without it, they would not be)."""
    from mrise_fmu.compiled import arguments, batch, engine

    cases = agreement.letter_monte_carlo(3, stop_time=0.16)
    steps = round(0.16 / cases[0].experiment.step)
    assert steps % vector_plant.RESYNC == 0
    loops = [arguments.loop_arguments(c.experiment) for c in cases]
    layout, a = engine.pack_arguments(loops[0])
    engine.loop_module(cases[0].experiment, layout)
    law = controller_entry("mrise").law
    entry = batch.load(law, layout, 1, batch.modes_of(law, loops[0]))
    block = batch.BlockLayout(len(law.INITIAL_STATE))
    W = np.zeros(block.rows * batch.LANES)
    for lane in range(batch.LANES):
        for name in batch.PER_DRAW:
            for j, v in enumerate(loops[lane % len(loops)][batch.ROW_INDEX[name]]):
                W[(block.offset(name) + j) * batch.LANES + lane] = v
        W[block.offset("alive") * batch.LANES + lane] = 1.0
    alive = entry._block(a, W, np.zeros((batch.LANES, engine.SINK_WIDTH)),
                         np.zeros((batch.LANES, 13)), np.full(batch.LANES, -1.0))
    assert alive == batch.LANES

    def row(name, j, lane):
        return W[(block.offset(name) + j) * batch.LANES + lane]
    for lane in range(len(cases)):
        angles = [row("s", 6 + j, lane) for j in range(3)]
        assert [row("g1", j, lane) for j in range(9)] == list(ATTITUDE(*angles))


@pytest.mark.slow  # a module of its own
@pytest.mark.parametrize("changes", [
    pytest.param({"controllers": ("rise",)}, id="rise", marks=RISE_LOOP),
    pytest.param({"attitude_derivative": "analytic"}, id="analytic")])
def test_the_other_law_and_set_up_agree_too(changes):
    """A law's constant that chooses a branch (RISE's kind) and a set-up chosen per group
    (the attitude derivative), each a constant of the group's generated module, agree as the
    letter's do (diverged draws among them for RISE: its lanes masked too)."""
    spec = {"controllers": ("mrise",), "unc": (0.3,), "magnitudes": (10.0,),
            "monte_carlo": 40, "stop_time": 0.3, "t_on": 0.1, "engine": "batch"}
    cases = make_cases(SweepSpec(**{**spec, **changes}))
    result = agreement.compare(cases, threads=2)
    assert result.passed, result.summary() + "".join(d.line() for d in result.disagreements)
    assert result.largest < 1e-11
    if "controllers" in changes:
        assert 0 < result.diverged < len(cases)


def test_the_kernels_are_compiled_again_not_copied_out():
    """The batch engine runs the compiled engine's step: copies of the same functions (the
    same code objects) whose math is the vector math, but for the RK4 step and the attitude
    column, which are ``compiled.vector_plant``'s over the plant's own accelerations; the
    originals keep glibc's."""
    import mrise_fmu.compiled.loop as loop
    from mrise_fmu.compiled.vector_kernels import OVERRIDES, relinked
    from mrise_fmu.kernels import cascade, plant

    assert {plant.rk4_step: vector_plant.rk4_step,
            plant.attitude_column: vector_plant.attitude_state} == OVERRIDES
    kernels = relinked(("mrise_fmu.kernels.law",))
    step = kernels.function(loop.step)
    assert step is not loop.step and step.__code__ is loop.step.__code__
    space = step.__globals__["plant"]
    assert space.rk4_step.__code__ is vector_plant.rk4_step.__code__
    assert space.rk4_step.__globals__["accelerations"].__code__ is plant.accelerations.__code__
    assert space.accelerations.__code__ is plant.accelerations.__code__
    assert space.attitude_column.__code__ is vector_plant.attitude_state.__code__
    assert space.rhs.__globals__["cos"] is vector_math.cos
    assert step.__globals__["cascade"].desired_attitude.__globals__["math"] \
        is vector_math.MATH
    assert loop.step.__globals__["plant"] is plant and plant.cos is math.cos
    assert cascade.math is math


def test_cases_near_an_edge_are_rerun_on_the_compiled_engine_and_differences_listed(study):
    """The sweep's batch runner: every diverged case's row is the compiled engine's own, and
    a verdict the compiled engine does not share is listed (here made up: no real one)."""
    from harness.studies.compiled_runner import CompiledRunner
    from harness.studies.sweep import run_case

    lines = []
    executor = batch_runner.BatchExecutor(STUDY.controllers, threads=2, chunk=20,
                                          log=lines.append)
    rows = list(executor.run(study))
    compiled = CompiledRunner(STUDY.controllers)
    diverged = [k for k, r in enumerate(rows) if r["status"] == "diverged"]
    assert diverged and executor.rechecked >= len(diverged) and not lines
    for k in diverged:
        theirs = run_case(compiled, study[k])
        assert {**rows[k], "wall_time_s": 0} == {**theirs, "wall_time_s": 0}
    ok = next(k for k, r in enumerate(rows) if r["status"] == "ok")
    fake = type("R", (), {"status": "diverged", "diverged_at": 0.1})()
    executor._recheck(study[ok], fake)
    assert len(lines) == 1 and study[ok].case_id in lines[0] and "diverged at 0.1 s" in lines[0]


@pytest.mark.parametrize("edge", ["tilt", "bound", "turn"])
@settings(max_examples=30, deadline=None)
@given(margin=st.floats(0.01, 0.99))
def test_a_case_is_rechecked_exactly_when_it_came_nearer_an_edge_than_its_margin(study, edge,
                                                                                 margin):
    """``near_an_edge`` on each edge, a case just inside or just outside its margin (a
    fraction ``margin`` of the way from it, or past it by that fraction); the other edges
    far."""
    from mrise_fmu.compiled.batch import LockstepResult

    case = study[0]
    hs = case.experiment.step / case.experiment.substeps
    distance = {"tilt": batch_runner.TILT_MARGIN,
                "bound": batch_runner.BOUND_MARGIN * case.error_bound,
                "turn": (1.0 - batch_runner.TURN_MARGIN) * vector_math.SMALL_ANGLE / hs}
    for inside in (True, False):
        gap = distance[edge] * (margin if inside else 1.0 + margin)
        values = {"tilt": 0.1, "bound": 0.0, "turn": 0.0}
        values[edge] = {"tilt": math.pi / 2 - gap, "bound": case.error_bound - gap,
                        "turn": vector_math.SMALL_ANGLE / hs - gap}[edge]
        result = LockstepResult("ok", None, "", (0.0,) * 12, {}, largest_tilt=values["tilt"],
                                largest_position_error=values["bound"],
                                largest_rate=values["turn"])
        assert batch_runner.near_an_edge(case, result) is inside, (edge, gap)


def test_without_avx2_a_batch_sweep_runs_on_the_compiled_engine_saying_why(monkeypatch):
    from harness.studies.executors import ProcessExecutor

    monkeypatch.setattr(vector_math, "problem", lambda: "no AVX2 here (test)")
    lines = []
    executor = batch_runner.make_batch_executor(STUDY, 1, log=lines.append)
    assert isinstance(executor, ProcessExecutor)
    assert len(lines) == 1 and "no AVX2 here (test)" in lines[0] and "compiled" in lines[0]


@pytest.mark.parametrize("changes, culprit", [
    (dict(controllers=("se3",)), "controller"),
    (dict(sensor="imu"), "sensor"),
])
def test_what_the_batch_engine_cannot_run_is_refused_by_name(changes, culprit):
    from mrise_fmu.sensors import ImuParams

    if changes.get("sensor") == "imu":
        changes = {"sensor": ImuParams()}
    with pytest.raises(SpecError, match=f"engine batch: {culprit}: .*batch engine"):
        SweepSpec(engine="batch", **changes)


def _rows(path) -> dict[str, dict]:
    with open(path / "runs.csv", newline="") as f:
        return {r["case_id"]: r for r in csv.DictReader(f)}


def test_a_batch_sweep_writes_the_compiled_sweeps_rows_to_round_off(tmp_path, capsys):
    common = ["sweep", "--controllers", "mrise", "--monte-carlo", "8", "--unc", "0.3",
              "--magnitude", "10", "--stop-time", "0.4", "--t-on", "0.2", "--no-progress"]
    assert main([*common, "--engine", "batch", "--out", str(tmp_path / "b")]) == 0
    assert "run again on the compiled engine" in capsys.readouterr().out
    assert main([*common, "--engine", "compiled", "--workers", "1",
                 "--out", str(tmp_path / "c")]) == 0
    ours, theirs = _rows(tmp_path / "b"), _rows(tmp_path / "c")
    assert ours.keys() == theirs.keys() and len(ours) == 8
    for case_id, row in theirs.items():
        assert ours[case_id].keys() == row.keys()
        for key, value in row.items():
            if key == "wall_time_s":
                continue
            try:
                a, b = float(ours[case_id][key]), float(value)
            except ValueError:
                assert ours[case_id][key] == value, (case_id, key)
                continue
            assert a == pytest.approx(b, rel=1e-9, abs=1e-12), (case_id, key)


def test_a_batch_sweep_refuses_a_scheduler(tmp_path, capsys):
    assert main(["sweep", "--engine", "batch", "--scheduler", "tcp://127.0.0.1:1",
                 "--out", str(tmp_path / "x")]) == 2
    assert "--scheduler" in capsys.readouterr().err


@pytest.mark.slow  # FMUs
def test_verify_checks_the_batch_engine_against_the_fmus(tmp_path, capsys):
    code = main(["sweep", "--engine", "batch", "--controllers", "mrise", "--monte-carlo", "2",
                 "--unc", "0.2", "--magnitude", "10", "--stop-time", "0.3", "--t-on", "0.1",
                 "--verify", "2", "--no-progress", "--out", str(tmp_path / "v")])
    out = capsys.readouterr().out
    assert code == 0, out
    assert out.count("(engine / fmu)") == 2 and "verify: 2 case(s) on the FMUs" in out
