"""``mrise ssp --fmi 3``: the archive carries the FMI 3.0 FMUs, with the experiment's values
baked in, and those copies run the letter's case as our master runs it over FMI 3.0."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy.validation import validate_fmu

from harness.cli import main
from harness.cosim.experiment import ExperimentRunner, letter_system
from harness.fmus.versions import FMI3
from mrise_fmu.experiment import LETTER

pytestmark = pytest.mark.slow  # builds and runs FMUs

CASE = LETTER.with_changes(stop_time=0.5, step=0.001, output_interval=0.01, t_on=0.2, unc=0.1)
ROLES = ("plant", "controller", "reference", "disturbance")


def test_the_fmi3_archive_runs_its_baked_copies_like_the_fmi3_fmus(tmp_path):
    out = tmp_path / "letter3.ssp"
    assert main(["ssp", "--fmi", "3", "--out", str(out), "--stop-time", "0.5", "--step",
                 "0.001", "--output-interval", "0.01", "--t-on", "0.2", "--unc", "0.1"]) == 0
    with zipfile.ZipFile(out) as z:
        z.extractall(tmp_path / "ssp")
    copies = {role: tmp_path / "ssp" / "resources" / f"{role}.fmu" for role in ROLES}
    for role, path in copies.items():
        assert validate_fmu(str(path)) == [], role
        with zipfile.ZipFile(path) as z:
            md = ET.fromstring(z.read("modelDescription.xml"))
        assert md.get("fmiVersion") == "3.0"
        if role == "plant":
            unc = next(v for v in md.find("ModelVariables") if v.get("name") == "unc")
            assert float(unc.get("start")) == 0.1  # baked
    system = letter_system(CASE)
    baked = dataclasses.replace(system, fmus=tuple(
        dataclasses.replace(f, source=str(copies[f.name]), parameters={})
        for f in system.fmus))
    with ExperimentRunner(system, fmi=FMI3) as runner:
        direct = runner.run()
    with ExperimentRunner(baked) as runner:
        from_archive = runner.run()
    assert direct.status == from_archive.status == "ok"
    for name in direct.table.dtype.names:
        np.testing.assert_array_equal(from_archive.table[name], direct.table[name], err_msg=name)
