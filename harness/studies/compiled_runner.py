"""The ``compiled`` engine of the sweeps: a case's closed loop in numba-compiled code.

The run is ``mrise_fmu.compiled.simulate_compiled`` on the case's in-process scenario (the
core engine's, :func:`~.sweep_runners.core_scenario`); its table, recorded at the output
interval, gives the metrics through :func:`~.sweep_runners.case_metrics`, so every figure of
a row (the effort relative to the true plant's hover thrust included) is computed as the
core and FMU engines compute it. A sweep runs its cases in worker processes, one compiled
loop each (the executors of :mod:`harness.studies.executors`, Dask included).

The compiled loop is the letter's with any cascade law of the registry (compiled once per
law: ``Controller.compiles``), ideal actuation, true outputs
(``mrise_fmu.compiled.arguments.unsupported``; a sweep's spec, ``mrise run`` and the studies refuse
the rest in one line before anything runs, a case that slips through is an error row).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from harness.studies.sweep import Case, Outcome
from harness.studies.sweep_runners import case_metrics, core_scenario
from mrise_fmu.experiment import Experiment
from mrise_fmu.rows import Sink


def warm_case(controller: str) -> Case:
    """A 10 ms run of `controller`: what loads (or compiles) its loop."""
    return Case(Experiment(controller=controller, unc=0.0, magnitude=0.0, stop_time=0.01,
                           step=1e-3), output_interval=1e-3)


@dataclass(frozen=True)
class CompiledRunnerFactory:
    """Builds a :class:`CompiledRunner` (picklable and hashable, as the executors need) for
    the laws a study runs (each is compiled once: its own loop)."""

    controllers: tuple[str, ...] = ("mrise",)

    @classmethod
    def prepare(cls, controllers: Sequence[str] = ("mrise",)) -> CompiledRunnerFactory:
        """Compile here, once, before any worker starts: N workers must not each compile a
        loop into the same cache. With every law's loop already compiled on this machine
        there is nothing to do here (loading the cache would cost this process ~0.5 s that
        the workers pay again); without numba, the ImportError comes from here."""
        import importlib.util

        from mrise_fmu.compiled import LOOP, is_compiled, loop_arguments
        from mrise_fmu.compiled import module as compiled_module
        from mrise_fmu.controllers import controller

        def compiled(name: str) -> bool:
            layout = compiled_module.Layout.of(loop_arguments(core_scenario(warm_case(name))))
            module, _ = compiled_module.module_name(controller(name).law, layout)
            return is_compiled(f"{module}.{LOOP}")

        controllers = tuple(controllers)
        if importlib.util.find_spec("numba") is None or not all(map(compiled, controllers)):
            CompiledRunner(controllers)
        return cls(controllers)

    def __call__(self) -> CompiledRunner:
        return CompiledRunner(self.controllers)

    def in_worker(self) -> CompiledRunner:
        """The runner in a worker of the sweep's own process pool (harness.studies.executors),
        which runs nothing but compiled loops: numba's BLAS probe is answered first
        (:func:`skip_blas_probe`), its registries are left for a compilation
        (:func:`load_caches_without_registries`), then the runner is made."""
        skip_blas_probe()
        load_caches_without_registries()
        return self()


def skip_blas_probe() -> None:
    """Answer numba's BLAS probe with "none" before numba makes it.

    A process's first compiled call loads numba's NumPy registry, whose import probes for a
    BLAS by importing scipy.linalg (about 0.33 s, a quarter of a compiled worker's start-up)
    only to choose np.convolve's inner product; the compiled loops call no BLAS. For a process
    that runs them alone (a pool worker) only: in any other, numba's np.dot would refuse to
    compile afterwards."""
    if "numba.np.arraymath" in sys.modules:  # probed already
        return
    from numba.np import linalg

    def no_blas() -> None:
        raise ImportError("numba's BLAS probe is skipped in a compiled-engine worker")

    linalg.ensure_blas = no_blas


def load_caches_without_registries() -> None:
    """Load numba's cached functions without first filling its registries.

    numba fills its typing and lowering registries (every implementation of the NumPy and
    Python features it compiles: about 0.3 s, a quarter of a compiled worker's start-up)
    before it even looks in the cache, though a function loaded from the cache is machine
    code that needs none of them, only the runtime's symbols. Here a cache load initialises
    the runtime alone; a load that finds nothing, or fails, takes numba's own path (which
    fills the registries and compiles, or reports the damaged file as before), and any
    compilation fills them as it always does. For a worker of the sweep's own pool, which
    loads the compiled loops of its laws and runs them."""
    from numba.core import caching
    from numba.core.runtime import rtsys

    original = caching.Cache.load_overload
    if getattr(original, "without_registries", False):
        return

    def load_overload(self, sig, target_context):
        rtsys.initialize(target_context)  # the runtime's symbols the machine code links to
        try:
            with self._guard_against_spurious_io_errors():
                found = self._load_overload(sig, target_context)
        except Exception:  # noqa: BLE001 - numba's own path below reports it
            found = None
        return found if found is not None else original(self, sig, target_context)

    load_overload.without_registries = True
    caching.Cache.load_overload = load_overload


class CompiledRunner:
    """Runs a case in compiled code; nothing to load (the cache is on disk), nothing to reset."""

    def __init__(self, controllers: Sequence[str] = ("mrise",)) -> None:
        from mrise_fmu.compiled import simulate_compiled  # imports numba: only here

        self._simulate = simulate_compiled
        # Load (or compile) each law's loop now: a worker's first case must not pay for it.
        for name in controllers:
            self.run_table(warm_case(name))

    def run_table(self, case: Case, sink: Sink | None = None) -> Any:
        """The ``SimulationResult`` of ``case`` (its table included, or with a `sink` streamed
        to it); a ParameterError for what the compiled loop cannot run."""
        return self._simulate(core_scenario(case), sink=sink)

    def __call__(self, case: Case) -> Outcome:
        result = self.run_table(case)
        return Outcome(result.status, result.diverged_at, result.message,
                       case_metrics(case, result.table))
