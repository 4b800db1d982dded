"""The compiled engine, one room: the closed loop compiled with numba, single runs and batches.

- ``engine``: ``simulate_compiled`` (one run, the same result as ``mrise_fmu.simulate``) and
  ``simulate_batch`` (many runs in parallel threads, metrics only); imports numba;
- ``batch``: ``simulate_lockstep``, the batch engine: ``simulate_batch``'s results for many
  draws advanced in lock-step, the loop over draws vectorised (round-off, not bit for bit);
  ``vector_math`` (the math functions as arithmetic that vectorises) and ``vector_kernels``
  (the kernels compiled with them);
- ``loop``: the closed loop's schedule over the kernels (``mrise_fmu.kernels``, the
  equations every engine shares), the form numba compiles;
- ``arguments``: an ``Experiment`` as the loop's arguments, and its result back; runs the
  loop as plain Python too (``run_kernel_loop``);
- ``module``: the per-law entry points generated into the compile cache;
- ``cache``: the per-user compile cache, checked without importing numba.

This is the front door: import the names below from ``mrise_fmu.compiled``. Only the
engine's functions import numba, on first use, so that ``unsupported`` and
``run_kernel_loop`` stay cheap and the FMUs, which bundle ``mrise_fmu`` without this
package, never need it.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

# name -> the submodule that defines it
_EXPORTS = {
    "simulate_compiled": "engine",
    "simulate_batch": "engine",
    "BatchResult": "engine",
    "pack_arguments": "engine",
    "simulate_lockstep": "batch",
    "LockstepResult": "batch",
    "unsupported": "arguments",
    "loop_arguments": "arguments",
    "run_kernel_loop": "arguments",
    "CacheDirError": "cache",
    "cache_dir": "cache",
    "check_private": "cache",
    "version_digest": "cache",
    "is_compiled": "cache",
    "LOOP": "cache",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value
