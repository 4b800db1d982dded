"""The adapter against the call-sequence fuzzer and the cases it is made of.

- The fuzzer's CI budget (harness.fmus.fuzzer.BUDGET sequences of LENGTH calls per FMU and
  FMI version, seed 1, each FMU its own slice of the seed's sequences) on all 14 FMUs: no
  crash, hang or abort at exit, and every status the model of the standard's state machine
  expects (fuzz.c's header: FMI 2.0.4 sec. 4.2.4, FMI 3.0 sec. 2.3 and 4.2). Another FMU
  of the same version gives the foreign handles, states and bytes; a second unpacked copy
  the handles of another copy.
- The named regression cases (fuzz.c's CASES: the crashes and wrong answers found once),
  each in its own process with a desktop tool's environment (``env -i`` with a normal
  PATH), on every FMU of both versions.
- A libpython of another Python preloaded into a non-Python host (what `mrise env`'s lines
  once did): the instantiation is refused with the reason, the host does not crash.
- The fuzzer's own check can fail: the FMUs of this repository before the adapter owned the
  FMI surface crashed and answered wrongly; an adapter with one rule removed is caught.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from fmpy import extract, read_model_description

from harness.fmus import fuzzer, runtime
from harness.interop.fmusim_run import HOST_ENV
from tests.helpers.fmu_fixtures import NAMES, built_fmus, built_fmus3

pytestmark = [pytest.mark.slow,  # builds and runs FMUs
              pytest.mark.skipif(fuzzer.executable() is None, reason="no C compiler")]

__all__ = ["built_fmus", "built_fmus3"]

VERSIONS = ("2", "3")


@pytest.fixture(scope="module")
def targets(request, tmp_path_factory):
    """(name, version) -> fuzzer.Target: each FMU unpacked twice, and another FMU beside it."""
    root = tmp_path_factory.mktemp("fuzz")
    made: dict[tuple[str, str], fuzzer.Target] = {}
    unpacked: dict[tuple[str, str], tuple[Path, object]] = {}

    def folder(name: str, v: str) -> tuple[Path, object]:
        if (name, v) not in unpacked:
            fmus = request.getfixturevalue("built_fmus" if v == "2" else "built_fmus3")
            path = fmus[name]
            unpacked[name, v] = (Path(extract(str(path), str(root / v / name / "a"))),
                                 read_model_description(str(path)))
        return unpacked[name, v]

    def get(name: str, v: str) -> fuzzer.Target:
        if (name, v) not in made:
            path, md = folder(name, v)
            fmus = request.getfixturevalue("built_fmus" if v == "2" else "built_fmus3")
            twin = Path(extract(str(fmus[name]), str(root / v / name / "b")))
            other = next(n for n in NAMES if n != name)
            made[name, v] = fuzzer.Target(path, md, twin, folder(other, v))
        return made[name, v]

    return get


@pytest.mark.parametrize("v", VERSIONS)
@pytest.mark.parametrize("name", NAMES)
def test_the_fuzzers_budget_finds_nothing(targets, name, v):
    """The FMU's slice of seed 1: sequences from its place in NAMES times the budget."""
    first = NAMES.index(name) * fuzzer.BUDGET
    outcome = fuzzer.run(targets(name, v), fuzzer.BUDGET, seed=1, first=first, env=HOST_ENV)
    assert outcome.passed, f"{fuzzer.describe(outcome)}\n{outcome.details}"
    assert f"{fuzzer.BUDGET} sequences of {fuzzer.LENGTH} calls (seed 1, from {first})" \
        in outcome.summary and "0 crashed" in outcome.summary


@pytest.mark.parametrize("case", fuzzer.CASES)
@pytest.mark.parametrize("v", VERSIONS)
@pytest.mark.parametrize("name", NAMES)
def test_a_crash_or_wrong_answer_found_once_stays_fixed(targets, name, v, case):
    done = fuzzer.case(targets(name, v), case, env=HOST_ENV)
    assert done.returncode == 0 and done.stdout.endswith("done\n"), \
        f"exit status {done.returncode}\n{done.stdout}\n{done.stderr[-3000:]}"


def test_a_foreign_libpython_preloaded_is_refused_not_a_crash(targets):
    """`mrise env` once printed LD_PRELOAD of the build's libpython for every FMU: sourced
    before a non-Python host ran a self-contained FMU, two libpythons met in the process and
    it died (SIGSEGV, no message). The adapter refuses the instantiation with the reason."""
    env = {**HOST_ENV, "LD_PRELOAD": str(runtime.libpython())}
    for v in VERSIONS:
        done = fuzzer.case(targets("TrajectoryGenerator", v), "life", env=env)
        assert done.returncode == 4, (done.returncode, done.stdout, done.stderr[-2000:])
        assert "instantiate NULL" in done.stdout
        assert "a libpython that is not this FMU's is loaded in this process" in done.stderr
        assert "run the host without LD_PRELOAD" in done.stderr


def test_the_fuzzer_catches_an_adapter_with_one_rule_removed(targets, tmp_path, monkeypatch):
    """A mutant adapter whose fmi2DoStep row no longer checks the step's time (A_STEP): the
    fuzzer must report statuses the model does not expect (a NaN or wrong
    currentCommunicationPoint answered OK), so its passing above means something."""
    from harness.fmus import adapter
    from harness.fmus.versions import FMI2

    sources = tmp_path / "adapter"
    sources.mkdir()
    for source in adapter.SOURCES:
        (sources / source.name).write_text(source.read_text())
    layer = sources / "fmi2.c"
    text = layer.read_text()
    rule = 'KEEP, M_STEP_FAILED, NO_VALUES, T_NONE, A_STEP, NULL}'
    assert rule in text
    layer.write_text(text.replace(rule, 'KEEP, M_STEP_FAILED, NO_VALUES, T_NONE, 0, NULL}'))
    monkeypatch.setattr(adapter, "CORE", sources / "core.c")
    monkeypatch.setitem(adapter.LAYERS, FMI2.name, layer)
    target = targets("TrajectoryGenerator", "2")
    mutant = tmp_path / "mutant"
    shutil.copytree(target.folder, mutant, symlinks=True)
    binary = mutant / FMI2.binaries / "TrajectoryGenerator.so"
    reason = adapter.compile_adapter("TrajectoryGenerator", target.md.guid,
                                     runtime.runtime(), binary, FMI2)
    assert reason is None, reason
    outcome = fuzzer.run(fuzzer.Target(mutant, target.md), 200, seed=1, env=HOST_ENV, exits=0)
    assert not outcome.passed and "mismatched" in outcome.summary, outcome.summary
    assert " 0 mismatched" not in outcome.summary, outcome.summary
    assert "fmi2DoStep" in outcome.details, outcome.details[-2000:]
