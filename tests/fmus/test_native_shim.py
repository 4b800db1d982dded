"""The native adapter is built where a C compiler is, and its absence is said, not hidden."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile

import pytest
from fmpy import read_model_description

from harness.fmus import native_shim
from harness.fmus.build import ROOT
from tests.helpers.fmu_fixtures import FMICallException, Fmu, built_fmus, unpacked

pytestmark = pytest.mark.slow  # builds or runs FMUs

__all__ = ["built_fmus", "unpacked"]


def test_built_fmus_carry_the_adapter_and_name_their_python(built_fmus):
    python = native_shim.libpython()
    for name, path in built_fmus.items():
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            adapter = z.read(f"binaries/linux64/{name}.so")
        assert f"binaries/linux64/{native_shim.inner_name(name)}" in names
        assert str(python).encode() in adapter  # the one it loads outside Python
        assert str(python) in read_model_description(str(path)).description


def test_without_a_c_compiler_the_build_says_so_and_the_fmu_still_runs(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env["PATH"] = str(tmp_path)  # no cc, no gcc
    done = subprocess.run([sys.executable, "-m", "harness.cli", "build", "--only",
                           "DisturbanceGenerator", "--out", str(tmp_path)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "built without the native adapter (no C compiler" in done.stderr
    fmu = tmp_path / "DisturbanceGenerator.fmu"
    with zipfile.ZipFile(fmu) as z:
        assert "binaries/linux64/DisturbanceGenerator_pythonfmu.so" not in z.namelist()
    assert "Python it was built with" not in read_model_description(str(fmu)).description
    probe = ("import sys; from fmpy import simulate_fmu; "
             "print(len(simulate_fmu(sys.argv[1], stop_time=0.01, step_size=0.001, "
             "output_interval=0.001)))")
    run = subprocess.run([sys.executable, "-c", probe, str(fmu)], capture_output=True,
                         text=True, timeout=120)
    assert run.stdout.strip() == "11", run.stderr


def test_a_freed_instance_comes_back_as_new_under_its_new_name(unpacked):
    """The adapter keeps freed instances, reset, for the next fmi2Instantiate."""
    folder, md = unpacked["QuadrotorPlant"]
    names: list[bytes] = []

    class Named(Fmu):
        def _on_log(self, env, name, status, category, message) -> None:
            super()._on_log(env, name, status, category, message)
            names.append(name)

    def run(fmu: Fmu, parameters: dict) -> list[float]:
        fmu.initialize(parameters, inputs=[25.0] + [0.1] * 9)
        for k in range(5):
            fmu.step(k * 1e-3, 1e-3)
        return fmu.outputs()

    first = Named(folder, md, "first")
    fresh = run(first, {})
    first.fmu.terminate()
    first.free()
    second = Named(folder, md, "second")  # the reset instance of "first"
    run(second, {})  # the same experiment
    third = Named(folder, md, "third")  # a new one: "second" is still alive
    varied = run(third, {"unc": 0.3})
    fourth = Named(folder, md, "fourth")
    assert run(fourth, {}) == fresh != varied
    with pytest.raises(FMICallException):
        second.step(0.0, 1e-3)  # at 5 ms: refused, logged under its own name
    assert names[-1] == b"second"
    for fmu in (second, third, fourth):
        fmu.free()
