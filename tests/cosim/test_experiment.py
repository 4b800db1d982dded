"""The letter's system as FMUs, cross-checked against the in-process loop of the core."""

from __future__ import annotations

import numpy as np
import pytest

from harness.cosim.experiment import ExperimentRunner, letter_system, run_experiment
from harness.cosim.system import SystemDescriptionError
from mrise_fmu.controllers import Gains
from mrise_fmu.disturbances import make_disturbance
from mrise_fmu.experiment import LETTER, Experiment
from mrise_fmu.simulate import simulate

pytestmark = pytest.mark.slow  # builds or runs FMUs

COMPARED = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "xd", "yd", "U1",
            "U2_phi", "U2_theta", "U2_psi", "d_x", "d_phi")


def cosim(**case) -> object:
    case.setdefault("output_interval", case.get("step", 0.001))
    return run_experiment(LETTER.with_changes(**case))


def core(**scenario) -> object:
    return simulate(Experiment(**scenario))


def test_cosimulation_is_the_core_loop_bit_for_bit_on_a_binary_step():
    # With h = 2^-10 every time is exact in binary: the whole table is equal, the
    # time column (t0 + n h on both) included.
    h = 2.0 ** -10
    ours = cosim(stop_time=1.0, step=h, t_on=0.5)
    theirs = core(stop_time=1.0, step=h, t_on=0.5)
    assert ours.status == theirs.status == "ok"
    for name in theirs.table.dtype.names:
        np.testing.assert_array_equal(ours.table[name], theirs.table[name], err_msg=name)


@pytest.mark.parametrize("step", [0.002, 0.001, 0.0005, 0.00025])
def test_cosimulation_is_the_core_loop_bit_for_bit_at_every_step(step):
    # Off binary steps t_n + h and t0 + (n+1) h differ in the last bit now and then; the
    # core evaluates the generators at t_n + h, as their FMUs do, so nothing differs.
    stop = 1000 * step
    ours = cosim(stop_time=stop, step=step, t_on=stop / 2)
    theirs = core(stop_time=stop, step=step, t_on=stop / 2)
    for name in COMPARED:
        np.testing.assert_array_equal(ours.table[name], theirs.table[name], err_msg=name)


def test_paper_preset_is_reported_as_diverged_with_its_time():
    ours = cosim(stop_time=2.0, preset="paper", output_interval=0.01)
    theirs = core(stop_time=2.0, gains=Gains.preset("paper"))
    assert theirs.status == "diverged"
    assert ours.status == "diverged"
    assert ours.diverged_at == pytest.approx(theirs.diverged_at, abs=1e-12)
    assert "diverged" in ours.message
    assert np.isfinite(ours.table.view((np.float64, len(ours.table.dtype)))).all()
    assert ours.table["time"][-1] < ours.diverged_at
    assert ours.metrics["rms"]["X1"] > 0


def test_results_converge_as_the_step_shrinks():
    finals = {}
    for h in (0.001, 0.0005, 0.00025):
        r = cosim(stop_time=1.0, step=h, output_interval=0.05)
        finals[h] = np.array([r.table[n][-1] for n in ("x", "y", "z", "phi", "theta")])
    coarse = np.abs(finals[0.001] - finals[0.00025]).max()
    fine = np.abs(finals[0.0005] - finals[0.00025]).max()
    # The zero-order hold of the command makes the loop first order in h:
    # halving the step roughly halves the error (|e(h) - e(h/4)| / |e(h/2) - e(h/4)| = 3).
    assert fine < coarse
    assert 2.0 < coarse / fine < 4.5


def test_runner_reuses_fmus_and_rejects_bad_overrides():
    system = letter_system(LETTER.with_changes(stop_time=0.5, output_interval=0.01))
    with ExperimentRunner(system) as runner:
        a = runner.run(overrides={"plant": {"unc": 0.0}})
        b = runner.run()
        c = runner.run(overrides={"plant": {"unc": 0.0}})
        with pytest.raises(SystemDescriptionError, match="unknown parameter 'nosuch'"):
            runner.run(overrides={"plant": {"nosuch": 1.0}})
        with pytest.raises(SystemDescriptionError, match="unknown FMU 'plnt'"):
            runner.run(overrides={"plnt": {"unc": 0.0}})
        with pytest.raises(SystemDescriptionError, match="does not divide"):
            runner.run(step=0.0003)
    np.testing.assert_array_equal(a.table, c.table)
    assert not np.array_equal(a.table["x"], b.table["x"])
    assert a.table.dtype.names[0] == "time" and "e_x" in a.table.dtype.names


def test_disturbance_from_a_csv_equals_the_generator(tmp_path):
    t = np.round(np.arange(0, 1001) * 0.001, 12)
    d = make_disturbance("sinusoid", 10.0, 0.5)
    rows = np.array([d.evaluate(float(ti)) for ti in t])
    path = tmp_path / "d.csv"
    header = "time,d_x,d_y,d_z,d_phi,d_theta,d_psi"
    np.savetxt(path, np.column_stack([t, rows]), delimiter=",", header=header, comments="",
               fmt="%.17g")
    # The file's samples are the communication points: linear interpolation then
    # reproduces the generator's values exactly.
    from_csv = cosim(stop_time=1.0, step=0.001, t_on=0.5, disturbance_csv=path)
    from_fmu = cosim(stop_time=1.0, step=0.001, t_on=0.5)
    assert from_csv.status == "ok"
    for name in ("x", "y", "z", "phi", "theta", "psi", "d_x", "d_psi"):
        np.testing.assert_allclose(from_csv.table[name], from_fmu.table[name], rtol=0,
                                   atol=1e-12, err_msg=name)
    assert from_csv.metrics["rms_after_disturbance"] is not None


def test_disturbance_csv_missing_a_column_is_an_error_naming_it(tmp_path):
    path = tmp_path / "d.csv"
    path.write_text("time,d_x,d_y,d_z,d_phi,d_theta\n0,0,0,0,0,0\n1,0,0,0,0,0\n")
    expected = r"missing input signal column\(s\) \['d_psi'\]"
    with pytest.raises(SystemDescriptionError, match=expected):
        cosim(stop_time=0.1, disturbance_csv=path)


def test_jacobi_runs_and_differs_from_gauss_seidel_by_the_one_step_delay():
    gs = cosim(stop_time=1.0, output_interval=0.01)
    jac = cosim(stop_time=1.0, output_interval=0.01, algorithm="jacobi")
    assert jac.status == "ok"
    diff = np.abs(jac.table["x"] - gs.table["x"]).max()
    assert 0 < diff < 1e-2


def test_independent_uncertainty_is_the_cores_draw_and_seeded():
    ours = cosim(stop_time=0.5, step=0.001, t_on=0.25, unc=0.3, uncertainty="independent",
                 seed=3)
    theirs = core(stop_time=0.5, step=0.001, t_on=0.25, unc=0.3, uncertainty="independent",
                  seed=3)
    letter = core(stop_time=0.5, step=0.001, t_on=0.25, unc=0.3)
    assert ours.status == theirs.status == "ok"
    for name in COMPARED:
        scale = max(1.0, float(np.max(np.abs(theirs.table[name]))))
        np.testing.assert_allclose(ours.table[name], theirs.table[name], rtol=0,
                                   atol=1e-11 * scale, err_msg=name)
    assert not np.array_equal(theirs.table["x"], letter.table["x"])
    again = cosim(stop_time=0.5, step=0.001, t_on=0.25, unc=0.3, uncertainty="independent",
                  seed=3)
    assert np.array_equal(again.table["x"], ours.table["x"])
