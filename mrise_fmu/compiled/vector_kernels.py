"""The kernels as the batch engine compiles them: the same functions, with vector math.

The batch engine (``compiled.batch``) runs ``compiled.loop.step``'s halves (the one
description of a step) for many draws side by side. It does not copy the equations: it
compiles copies of the same function objects (the same code, the same constants) whose globals see
``compiled.vector_math.MATH`` as ``math`` (and its ``sin``, ``cos`` where a kernel imported
them by name), so that LLVM can vectorise the loop over draws, math included. The
copies are made once per process: every plain function a copied function names through
its module's globals, in a kernel module (``mrise_fmu.kernels``, ``compiled.loop``, a
law's module), is copied the same way, and a kernel module it names (``plant.rk4_step``)
is replaced by a namespace of the copies. Two kernels are replaced, not copied (OVERRIDES):
the plant's RK4 step and its attitude column, by ``compiled.vector_plant``'s. The
originals, which the FMUs and the compiled engine run, are untouched.
"""

from __future__ import annotations

import math
import sys
from types import FunctionType, ModuleType

from numba.extending import register_jitable

from ..kernels import plant
from . import loop, vector_plant
from .vector_math import MATH, REPLACED

KERNEL_PACKAGES = ("mrise_fmu.kernels", loop.__name__, vector_plant.__name__)
# Functions the compiled engine overloads (the sinks' record): kept, never copied.
KEPT = frozenset({loop.record})
# Kernels the batch engine runs in another form (``compiled.vector_plant``, round-off
# apart): the plant's RK4 with its attitude columns by rotation, and the column with the
# sines and cosines it carries for them.
OVERRIDES = {plant.rk4_step: vector_plant.rk4_step,
             plant.attitude_column: vector_plant.attitude_state}


class Relinked:
    """Copies of the kernels and of the modules given, each with the vector math."""

    def __init__(self, modules: tuple[str, ...] = ()) -> None:
        self.modules = frozenset(modules)
        self._copies: dict[FunctionType, FunctionType] = {}
        self._globals: dict[str, dict] = {}
        self._namespaces: dict[str, ModuleType] = {}

    def is_kernel(self, module_name: str) -> bool:
        return module_name in self.modules or any(
            module_name == p or module_name.startswith(p + ".") for p in KERNEL_PACKAGES)

    def function(self, fn: FunctionType) -> FunctionType:
        """The copy of ``fn`` (made jitable; of its OVERRIDES entry if it has one), or ``fn``
        itself if it is not a kernel's."""
        fn = OVERRIDES.get(fn, fn)
        if fn in KEPT or not self.is_kernel(fn.__module__):
            return fn
        copy = self._copies.get(fn)
        if copy is None:
            copy = FunctionType(fn.__code__, self._module_globals(fn.__module__), fn.__name__,
                                fn.__defaults__, fn.__closure__)
            copy.__kwdefaults__ = fn.__kwdefaults__
            copy.__qualname__ = fn.__qualname__
            copy.__doc__ = fn.__doc__
            # Inlined whatever their size: a call left in the loop over draws stops LLVM
            # from vectorising it (the compiled engine's inlining threshold is tuned for
            # its own loop, and sine and cosine inline make the RK4 step larger).
            self._copies[fn] = register_jitable(forceinline=True)(copy)
            copy = self._copies[fn]
        return copy

    def namespace(self, module: ModuleType) -> ModuleType:
        """A module of the copies of ``module``'s kernels (its other names as they are)."""
        name = module.__name__
        space = self._namespaces.get(name)
        if space is None:
            space = ModuleType(f"{name} (vector math)")
            self._namespaces[name] = space
            space.__dict__.update({k: v for k, v in self._module_globals(name).items()
                                   if not k.startswith("__")})
        return space

    def _module_globals(self, name: str) -> dict:
        found = self._globals.get(name)
        if found is not None:
            return found
        original = vars(sys.modules[name])
        copied = dict(original)
        self._globals[name] = copied  # before the values: modules that name each other
        for key, value in original.items():
            copied[key] = self._value(value)
        return copied

    def _value(self, value: object) -> object:
        if value is math:
            return MATH
        try:
            if value in REPLACED:
                return REPLACED[value]
        except TypeError:  # unhashable: not a math function
            return value
        if isinstance(value, FunctionType):
            return self.function(value)
        if isinstance(value, ModuleType) and self.is_kernel(value.__name__):
            return self.namespace(value)
        return value


_RELINKED: dict[frozenset, Relinked] = {}


def relinked(modules: tuple[str, ...] = ()) -> Relinked:
    """The process's copies for the kernels and ``modules`` (a law's), made once."""
    key = frozenset(modules)
    if key not in _RELINKED:
        _RELINKED[key] = Relinked(tuple(modules))
    return _RELINKED[key]
