"""``mrise run --system`` on a system without the quadrotor's signals (issue 11, item 6)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harness.cli import main

pytestmark = pytest.mark.slow  # runs the tiny test FMUs


def test_a_small_system_gets_its_signals_metrics_and_result_csv(tmp_path, capsys, small_fmus):
    system = tmp_path / "loop.toml"
    system.write_text(f"""
[experiment]
stop = 1.0
step = 0.01

[[fmu]]
name = "integrator"
source = "{small_fmus['TestIntegrator']}"
parameters = {{ x0 = 1.0 }}
unconnected = ["w"]

[[fmu]]
name = "gain"
source = "{small_fmus['TestGain']}"
parameters = {{ k = 2.0 }}
""")
    out = tmp_path / "o"
    assert main(["run", "--system", str(system), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "run: ok" in printed
    assert "(result.csv with 101 rows, metrics.json)" in printed  # no figures: none drawn
    assert not list(out.glob("*.png"))
    table = np.genfromtxt(out / "result.csv", delimiter=",", names=True)
    assert len(table) == 101 and table["time"][-1] == pytest.approx(1.0)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "ok"
    x = metrics["signals"]["x"]
    # x' = -2 x from 1 (explicit Euler, h = 0.01): x decays to 0.98^100 at t = 1.
    assert x["max"] == pytest.approx(1.0) and x["final"] == pytest.approx(0.98 ** 100)
    assert x["min"] == pytest.approx(x["final"])
    assert x["rms"] == pytest.approx(float(np.sqrt(np.mean(table["x"] ** 2))))
    assert set(metrics["signals"]) == set(table.dtype.names) - {"time"}
