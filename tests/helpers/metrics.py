"""Comparing metrics dicts figure by figure (streamed runs against the whole table)."""

from __future__ import annotations

import pytest

from harness.studies.sweep import flatten_metrics


def assert_same_metrics(ours: dict, theirs: dict, rel: float = 1e-12) -> None:
    """The same keys; every figure within `rel` (relative), None where theirs is None."""
    a, b = flatten_metrics(ours), flatten_metrics(theirs)
    assert a.keys() == b.keys()
    for key, value in b.items():
        if value is None:
            assert a[key] is None, key
        else:
            assert a[key] == pytest.approx(value, rel=rel, abs=0.0), key
