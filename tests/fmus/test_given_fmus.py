"""``pytest --fmus DIR`` / ``MRISE_FMUS=DIR``: the FMU tests check the FMUs a user was given,
not ones built from this checkout (tests/helpers/fmu_fixtures.py)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.helpers.fmu_fixtures import built_fmus  # noqa: F401 - a fixture

ROOT = Path(__file__).resolve().parents[2]
PORTS = ["tests/fmus/test_fmu_contract.py", "-k", "keeps_the_contract and ports"]


def _pytest(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           *args], cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**os.environ, **(env or {})})


def _given(built: dict[str, Path], folder: Path) -> Path:
    folder.mkdir()
    for path in built.values():
        shutil.copy2(path, folder / path.name)
    return folder


def _rename_output(fmu: Path, old: str, new: str) -> None:
    """Rewrite `fmu` in place with its port `old` renamed `new` in the model description."""
    with zipfile.ZipFile(fmu) as z:
        files = {i.filename: z.read(i.filename) for i in z.infolist()}
    xml = files["modelDescription.xml"]
    assert f'name="{old}"'.encode() in xml
    files["modelDescription.xml"] = xml.replace(f'name="{old}"'.encode(), f'name="{new}"'.encode())
    with zipfile.ZipFile(fmu, "w") as z:
        for name, data in files.items():
            z.writestr(name, data)


@pytest.mark.slow
def test_the_given_fmus_are_the_ones_tested(built_fmus, tmp_path):  # noqa: F811
    given = _given(built_fmus, tmp_path / "given")
    done = _pytest(*PORTS, "--fmus", str(given))
    assert done.returncode == 0 and f"{len(built_fmus)} passed" in done.stdout, done.stdout
    _rename_output(given / built_fmus["QuadrotorPlant"].name, "U1", "thrust")
    for how in (("--fmus", str(given)), ()):
        env = {} if how else {"MRISE_FMUS": str(given)}
        done = _pytest(*PORTS, *how, env=env)
        assert done.returncode == 1, done.stdout
        assert "1 failed" in done.stdout and "thrust" in done.stdout, done.stdout
        assert "QuadrotorPlant" in done.stdout


@pytest.mark.slow
def test_a_given_folder_without_an_fmu_is_named_in_one_line(built_fmus, tmp_path):  # noqa: F811
    given = _given(built_fmus, tmp_path / "given")
    (given / built_fmus["MriseController"].name).unlink()
    done = _pytest(*PORTS, "--fmus", str(given))
    assert done.returncode != 0
    assert (f"--fmus {given}: no FMI 2.0 FMU of MriseController in {given}"
            in done.stdout + done.stderr)
