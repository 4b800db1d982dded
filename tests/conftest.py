"""Shared fixtures. `small_fmus`: the tiny test FMUs of small_fmus.py, built once per session."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture(scope="session")
def small_fmus(tmp_path_factory) -> dict[str, Path]:
    from small_fmus import build_all

    return build_all(tmp_path_factory.mktemp("small_fmus"))
