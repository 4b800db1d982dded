"""The runner factory of each engine (``harness.studies.sweep.ENGINES``)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


def runner_factory(engine: str, controllers: Sequence[str] = ("mrise",)) -> Any:
    """The factory the executors take for ``engine``; the FMUs are built and the compiled
    loop of each of `controllers` is loaded (or compiled) here, once, before any worker
    starts."""
    if engine == "compiled":
        from harness.studies.compiled_runner import CompiledRunnerFactory

        return CompiledRunnerFactory.prepare(controllers)
    if engine == "core":
        from harness.studies.sweep_runners import CoreRunnerFactory

        return CoreRunnerFactory()
    if engine == "fmu":
        from harness.studies.sweep_runners import FmuRunnerFactory

        return FmuRunnerFactory.prepare()
    raise ValueError(f"engine: unknown engine {engine!r}")
