"""The runner factory of each engine (``harness.studies.sweep.ENGINES``)."""

from __future__ import annotations

from typing import Any


def runner_factory(engine: str) -> Any:
    """The factory the executors take for ``engine``; the FMUs are built and the compiled
    loop is loaded (or compiled) here, once, before any worker starts."""
    if engine == "compiled":
        from harness.studies.compiled_runner import CompiledRunnerFactory

        return CompiledRunnerFactory.prepare()
    if engine == "core":
        from harness.studies.sweep_runners import CoreRunnerFactory

        return CoreRunnerFactory()
    if engine == "fmu":
        from harness.studies.sweep_runners import FmuRunnerFactory

        return FmuRunnerFactory.prepare()
    raise ValueError(f"engine: unknown engine {engine!r}")
