"""Comparing metrics dicts figure by figure (streamed runs against the whole table)."""

from __future__ import annotations

from typing import Any

import pytest


def flat(value: Any, prefix: str = "") -> dict[str, Any]:
    """Every number of a metrics dict, by its dotted key."""
    if isinstance(value, dict):
        out: dict[str, Any] = {}
        for k, v in value.items():
            out.update(flat(v, f"{prefix}{k}."))
        return out
    return {prefix.rstrip("."): value}


def assert_same_metrics(ours: dict, theirs: dict, rel: float = 1e-12) -> None:
    """The same keys; every figure within `rel` (relative), None where theirs is None."""
    a, b = flat(ours), flat(theirs)
    assert a.keys() == b.keys()
    for key, value in b.items():
        if value is None:
            assert a[key] is None, key
        else:
            assert a[key] == pytest.approx(value, rel=rel, abs=0.0), key
