"""The fast tier's rule kept by tests/conftest.py (docs/CONTRIBUTING.md): a test not marked
`slow` that loads a compiled loop other than those of ``letter_loops`` fails, naming it."""

from __future__ import annotations

import sys
from pathlib import Path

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
