"""`mrise check` (harness.fmus.check) on the FMUs under test, and on broken ones, FMI 2.0 and 3.0.

The description, port, state and core checks run on the FMI 2.0 FMUs in
test_fmu_contract.py and test_fmi_strict.py through the same functions; here: the
host-error and C-host passes on both versions, every check on the FMI 3.0 twins, the
command itself, and FMUs of both versions broken on purpose.
"""

from __future__ import annotations

import io
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from harness.fmus import c_host
from harness.fmus.build import ROOT
from harness.fmus.check import CHECKS, check_file, check_host_errors
from harness.fmus.versions import FMI2, FMI3
from harness.interop.fmu_copy import with_start_values
from tests.helpers.fmu_fixtures import (
    NAMES,
    FMICallException,
    Fmu,
    built_fmus,
    built_fmus3,
    checked,
    unpacked,
)

pytestmark = pytest.mark.slow  # builds or runs FMUs

__all__ = ["built_fmus", "built_fmus3", "checked", "unpacked"]

NO_COMPILER = c_host.executable() is None
VERSIONS = [pytest.param(FMI2, id="fmi2"), pytest.param(FMI3, id="fmi3")]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "harness.cli", "check", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=900)


@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize("name", NAMES)
def test_host_errors_give_an_error_and_the_instance_goes_on(checked, name, fmi):
    check_host_errors(checked(name, fmi))


@pytest.mark.parametrize("check", ["description", "ports", "refusals", "state", "run"])
@pytest.mark.parametrize("name", NAMES)
def test_every_check_passes_on_the_fmi3_twins(checked, name, check):
    CHECKS[check](checked(name, FMI3))


# The repeated cases' runs on each FMU: the seven FMUs of a version run each twice as often
# as `mrise check` does on one (see the test).
POOLED = {case: -(-2 * n // len(NAMES)) for case, n in c_host.REPEAT.items()}


@pytest.mark.skipif(NO_COMPILER, reason="no C compiler (cc, gcc or $CC)")
@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize(("name", "case"), [(n, c) for n in NAMES for c in c_host.CASES])
def test_a_c_host_cannot_crash_the_fmu(checked, name, case, fmi):
    """Each case of harness.fmus.c_host in its own `env -i` process. A case that `mrise
    check` repeats (an abort at exit may be rare) runs POOLED[case] times on each FMU: the
    exit path is the adapter's, one C source for every FMU, so the seven FMUs of a version
    together run it twice as often as `mrise check` does on one (c_host.REPEAT)."""
    from harness.fmus.check import c_host_case

    assert c_host_case(checked(name, fmi), case, POOLED.get(case)) is None



@pytest.mark.skipif(NO_COMPILER, reason="no C compiler (cc, gcc or $CC)")
def test_the_c_host_prints_each_versions_calls(checked):
    """The host really drives each version: FMI 3.0's has no setupExperiment and one
    callback, and the refusal it is logged names the FMI 3.0 call."""
    import subprocess as sp

    for fmi in (FMI2, FMI3):
        f = checked("QuadrotorPlant", fmi)
        target = c_host.Target(f.folder, f.twin, "QuadrotorPlant", f.md.guid, f.md.fmiVersion)
        done = sp.run([str(c_host.executable(fmi.fmi)), "bad_parameter", str(f.folder),
                       target.model, target.guid, *target.arguments()], env={},
                      capture_output=True, text=True, timeout=60)
        assert done.stdout.splitlines()[:-1] == c_host.expected(fmi)["bad_parameter"]
        assert ("setupExperiment 0" in done.stdout) is (fmi is FMI2)
        call = "fmi3SetFloat64" if fmi is FMI3 else "fmi2SetReal"
        assert f"{call}: invalid parameter 'm'" in done.stderr, done.stderr


# -- a bad parameter found only at initialisation ------------------------------------

@pytest.fixture
def bad_start(built_fmus, tmp_path):
    """The plant with an invalid start value baked in (no set call to refuse it)."""
    from fmpy import extract, read_model_description

    path = tmp_path / "QuadrotorPlant.fmu"
    path.write_bytes(with_start_values(built_fmus["QuadrotorPlant"], {"unc": 1.5}))
    fmu = Fmu(Path(extract(str(path), str(tmp_path / "x"))), read_model_description(str(path)))
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    yield fmu
    fmu.free()


def _exit(fmu: Fmu) -> int:
    try:
        fmu.fmu.exitInitializationMode()
    except FMICallException as exc:
        return exc.status
    return 0


def test_a_bad_parameter_at_initialisation_leaves_it_usable_for_a_valid_value(bad_start):
    saved = bad_start.get_state()  # in initialisation mode
    _exit(bad_start)
    assert "initialisation failed: invalid parameter 'unc'" in bad_start.messages()
    assert "nothing initialised" in bad_start.messages()
    # After an error, a saved state lets the instance go on (FMI 2.0.4 sec. 2.1.3).
    bad_start.set_state(saved)
    bad_start.free_state(saved)
    bad_start.set({"unc": 0.2})  # in initialisation again: parameters may be set
    assert _exit(bad_start) == 0
    bad_start.step(0.0, 1e-3)
    assert bad_start.get(["x"]) == [0.0]


def test_a_bad_parameter_at_initialisation_is_fmi2error(bad_start):
    assert _exit(bad_start) == 3


# -- the command -----------------------------------------------------------------------

def test_mrise_check_refuses_what_is_not_an_fmu_of_this_project(tmp_path):
    (tmp_path / "a.fmu").write_text("not a zip")
    empty = tmp_path / "b.fmu"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("hello.txt", "hi")
    for args, reason in (([str(tmp_path / "none.fmu")], "no such file"),
                         ([str(tmp_path / "a.fmu")], "not a zip archive"),
                         ([str(empty)], "no modelDescription.xml")):
        done = _cli(*args)
        assert done.returncode == 2 and done.stdout == "", (args, done.stdout)
        assert re.fullmatch(rf"mrise check: error: .*{reason}.*\n", done.stderr), done.stderr
    done = _cli(str(empty), "--checks", "ports,nope")
    assert done.returncode == 2 and "unknown check 'nope'" in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.fmu", "b.fmu"]  # nothing written


def test_mrise_check_passes_the_fmus_on_what_this_branch_delivers(built_fmus):
    checks = ["description", "ports", "refusals", "state", "run"]
    done = _cli(*map(str, built_fmus.values()), "--checks", ",".join(checks))
    assert done.returncode == 0, done.stdout + done.stderr
    rows = [line.split() for line in done.stdout.splitlines()[1:len(NAMES) + 1]]
    assert {r[0] for r in rows} == {p.name for p in built_fmus.values()}
    assert all(r[1:] == ["pass"] * len(checks) for r in rows), done.stdout
    assert done.stdout.splitlines()[0].split() == ["FMU", *checks]


def test_mrise_check_passes_every_fmu_of_both_versions(built_fmus, built_fmus3, monkeypatch):
    """Both sets in one command: an FMU and its twin share a file name, so the rows are the
    paths as given. Every check but c-host and sequences: their columns are c_host_case over
    the cases, run here case by case on every FMU of both versions
    (test_a_c_host_cannot_crash_the_fmu, some 900 host processes), and the fuzzer's budget
    (tests/fmus/test_adapter_fuzz.py); through the command they would run again (800 s and
    more), and the command reaches each check through the same table (CHECKS), which the
    other columns prove. The Compliance Checker reads FMI 2.0 only: it does not apply to the
    twins (n/a), and the command passes."""
    from harness.fmus import compliance

    checker, reason = compliance.build()
    if checker is None:
        pytest.skip(reason)
    monkeypatch.setenv("FMUCHECK", str(checker))
    paths = [*built_fmus.values(), *built_fmus3.values()]
    checks = [name for name in CHECKS if name not in ("c-host", "sequences")]
    done = _cli(*map(str, paths), "--checks", ",".join(checks))
    assert done.returncode == 0, done.stdout
    rows = [line.split() for line in done.stdout.splitlines()[1:len(paths) + 1]]
    assert [r[0] for r in rows] == list(map(str, paths))
    expected = {n: ["pass" if c != "compliance" or n < len(built_fmus) else "n/a"
                    for c in checks] for n in range(len(paths))}
    assert all(r[1:] == expected[n] for n, r in enumerate(rows)), done.stdout
    assert "compliance: the FMU Compliance Checker reads FMI 1.0 and 2.0 only" in done.stdout


# -- broken on purpose -----------------------------------------------------------------

def _broken(source: Path, target: Path, edit) -> Path:
    """A copy of ``source`` with its modelDescription.xml edited by ``edit(root)``."""
    with zipfile.ZipFile(source) as z:
        files = {i.filename: z.read(i.filename) for i in z.infolist()}
    root = ET.fromstring(files["modelDescription.xml"])
    edit(root)
    files["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as z:
        for name, data in files.items():
            z.writestr(name, data)
    target.write_bytes(buffer.getvalue())
    return target


def _variable(root: ET.Element, name: str) -> tuple[ET.Element, ET.Element]:
    """(the named element, the one with min/max): FMI 2.0's ScalarVariable and its type
    element, FMI 3.0's one typed element."""
    if root.get("fmiVersion") == "3.0":
        element = next(v for v in root.find("ModelVariables") if v.get("name") == name)
        return element, element
    element = next(v for v in root.iter("ScalarVariable") if v.get("name") == name)
    return element, element[0]


def _rename_port(root: ET.Element) -> None:
    _variable(root, "U1")[0].set("name", "thrust")


def _wrong_token(root: ET.Element) -> None:
    attribute = "instantiationToken" if root.get("fmiVersion") == "3.0" else "guid"
    root.set(attribute, "{12345678-0000-0000-0000-000000000000}")


def _widen_range(root: ET.Element) -> None:
    _variable(root, "unc")[1].set("max", "2.0")


def _share_a_value_reference(root: ET.Element) -> None:
    """The parameter m answers at unc's value reference (a host setting one sets both)."""
    _variable(root, "m")[0].set("valueReference", _variable(root, "unc")[0].get("valueReference"))


@pytest.mark.parametrize("fmi", VERSIONS)
@pytest.mark.parametrize(("edit", "failing"), [
    (_rename_port, {"ports": "missing ['U1'], unexpected ['thrust']"}),
    (_wrong_token, {"refusals": "Failed to instantiate", "run": "Failed to instantiate",
                    "state": "Failed to instantiate"}),
    (_widen_range, {"ports": "unc: min/max"}),
])
def test_a_broken_fmu_fails_mrise_check(request, tmp_path, edit, failing, fmi):
    built = request.getfixturevalue("built_fmus" if fmi is FMI2 else "built_fmus3")
    broken = _broken(built["QuadrotorPlant"], tmp_path / "QuadrotorPlant.fmu", edit)
    results = {r.check: r for r in check_file(broken, ["description", "ports", "refusals",
                                                       "state", "run"])}
    for check, reason in failing.items():
        assert results[check].status == "fail" and reason in results[check].reason, \
            results[check]
    assert results["description"].status == "pass"  # still a valid description
    done = _cli(str(broken), "--checks", ",".join(failing))
    assert done.returncode == 1 and "fail" in done.stdout, done.stdout


@pytest.mark.parametrize("fmi", VERSIONS)
def test_an_fmu_with_a_shared_value_reference_fails_mrise_check(request, tmp_path, fmi):
    """FMI 2.0: the ports check fails (the standard allows aliases, the contract has none);
    FMI 3.0, where the standard forbids them (and fmpy cannot read the description): the
    file is refused; either way exit non-zero, naming both variables."""
    built = request.getfixturevalue("built_fmus" if fmi is FMI2 else "built_fmus3")
    broken = _broken(built["QuadrotorPlant"], tmp_path / "QuadrotorPlant.fmu",
                     _share_a_value_reference)
    done = _cli(str(broken), "--checks", "description,ports")
    assert done.returncode == (1 if fmi is FMI2 else 2), done.stdout + done.stderr
    assert "is used by m, unc" in done.stdout + done.stderr, done.stdout + done.stderr


def test_the_checks_are_the_documented_ones():
    text = (ROOT / "docs" / "HOSTS.md").read_text()
    for name in CHECKS:
        assert f"`{name}`" in text, name


def test_mrise_check_refuses_an_fmu_of_another_fmi_version_in_one_line(built_fmus, tmp_path):
    broken = _broken(built_fmus["TrajectoryGenerator"], tmp_path / "TrajectoryGenerator.fmu",
                     lambda root: root.set("fmiVersion", "1.0"))
    done = _cli(str(broken))
    assert done.returncode == 2 and done.stdout == "", done.stdout
    assert re.fullmatch(r"mrise check: error: .*TrajectoryGenerator\.fmu: .*\n", done.stderr), \
        done.stderr
