"""The fast tier's rule kept by tests/conftest.py (docs/CONTRIBUTING.md): a test not marked
`slow` that loads a compiled loop other than those of ``letter_loops`` fails, naming it."""

from __future__ import annotations

import sys
from pathlib import Path
from types import FunctionType, ModuleType

import pytest

pytest.importorskip("numba")


def test_a_fast_test_that_loads_another_compiled_loop_fails_naming_it(tmp_path: Path):
    from mrise_fmu.compiled import module as compiled_module
    from tests.conftest import letter_loops

    with pytest.raises(pytest.fail.Exception, match="mrise_loop_of_another_law"):
        compiled_module.load_text("mrise_loop_of_another_law", "", tmp_path)
    assert not (tmp_path / "loops").exists()  # refused before anything is written
    # The letter's compiled loop passes (letter_loops loaded it; nothing is compiled here).
    loop = next(name for name in letter_loops() if name.startswith("mrise_loop_"))
    assert compiled_module.load_text(loop, "", tmp_path) is sys.modules[loop]
    assert sum(name.startswith("mrise_batch_") for name in letter_loops()) == 1


def test_a_law_a_test_registers_is_never_one_of_the_fast_tiers(monkeypatch):
    """Whenever letter_loops is first called, a law registered then (a module fixture's)
    does not become a loop the fast tier may load."""
    from mrise_fmu import controllers
    from mrise_fmu.compiled import module as compiled_module
    from tests.conftest import letter_loops

    before = letter_loops()
    law = ModuleType("a_law_of_a_test")
    law.__dict__.update({k: v for k, v in vars(controllers.CONTROLLERS["mrise"].law).items()
                         if not k.startswith("__")})
    law.update = FunctionType(law.update.__code__, law.__dict__, "update")
    law.update.__module__ = law.__name__
    monkeypatch.setitem(sys.modules, law.__name__, law)
    controllers.register_controller(controllers.Controller(
        "of_a_test", law, "OfATestController", "T", "#CC79A7", "a law of a test"))
    letter_loops.cache_clear()
    try:
        assert compiled_module.law_key(law) != compiled_module.law_key(
            controllers.CONTROLLERS["mrise"].law)  # a loop of its own
        assert letter_loops() == before
    finally:
        controllers.unregister_controller("of_a_test")
        letter_loops.cache_clear()
