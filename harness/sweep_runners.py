"""Case runners for sweeps: turn a :class:`~harness.sweep.Case` into one run and its metrics.

Each factory is a frozen dataclass (picklable and hashable, as the executors need) whose call
builds the expensive part once per worker process; the runner it returns is then called once
per case.
"""

from __future__ import annotations

from dataclasses import dataclass

from mrise_fmu.controllers import Gains
from mrise_fmu.metrics import compute_metrics
from mrise_fmu.params import QuadrotorParams
from mrise_fmu.simulate import Scenario as CoreScenario
from mrise_fmu.simulate import simulate

from .sweep import Case, Outcome


@dataclass(frozen=True)
class CoreRunnerFactory:
    """The in-process closed loop of :mod:`mrise_fmu.simulate` (no FMI)."""

    def __call__(self) -> CoreRunner:
        return CoreRunner()


class CoreRunner:
    """Runs a case with ``mrise_fmu.simulate``; nothing to load, nothing to reset."""

    def __call__(self, case: Case) -> Outcome:
        sc = case.scenario
        plant = QuadrotorParams.from_mapping(dict(case.plant)) if case.plant else None
        result = simulate(CoreScenario(
            controller=case.controller, gains=Gains.preset(case.preset), unc=case.plant_unc,
            plant=plant, trajectory=sc.trajectory, speed=sc.speed,
            disturbance=sc.disturbance, magnitude=case.magnitude, t_on=sc.t_on,
            stop_time=case.stop_time, step=case.step))
        return Outcome(result.status, result.diverged_at, result.message,
                       compute_metrics(result.table, sc.t_on))
