"""A cheap, deterministic stand-in for the FMU runner, to test the sweep's mechanics.

Importable by spawned pool workers and Dask workers as ``tests.helpers.sweep_fakes``:
pytest puts the repository (the folder above the ``tests`` package) on ``sys.path``,
and child processes inherit it.
"""

from __future__ import annotations

import math
import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from harness.studies.sweep import Case, Outcome


@dataclass(frozen=True)
class FakeFactory:
    """Builds a :class:`FakeRunner`; each build leaves a file in ``builds_dir`` if given."""

    builds_dir: str | None = None
    fail_magnitude: float | None = None   # these cases raise ValueError
    crash_magnitude: float | None = None  # these cases kill their worker process
    diverge_unc: float | None = None      # these cases report "diverged"
    delay: float = 0.0
    fail_setup: bool = False

    def __call__(self) -> FakeRunner:
        if self.fail_setup:
            raise RuntimeError("cannot load the FMUs")
        if self.builds_dir:
            Path(self.builds_dir, f"{os.getpid()}-{uuid.uuid4().hex}").touch()
        return FakeRunner(self)


class FakeRunner:
    def __init__(self, cfg: FakeFactory) -> None:
        self.cfg = cfg

    def __call__(self, case: Case) -> Outcome:
        if self.cfg.delay:
            time.sleep(self.cfg.delay)
        if case.magnitude == self.cfg.fail_magnitude:
            raise ValueError(f"magnitude {case.magnitude} rejected\nsecond line")
        if case.magnitude == self.cfg.crash_magnitude:
            os._exit(3)
        scale = 1.0 + sum(v for _, v in case.plant)
        gain = 1.0 if case.controller == "mrise" else 1.7
        rms = {f"X{k}": gain * scale * math.sin(k + case.unc) ** 2 * (1 + case.magnitude / k)
               for k in range(1, 5)}
        after = {k: 1.3 * v for k, v in rms.items()}
        if case.unc == self.cfg.diverge_unc:
            return Outcome("diverged", diverged_at=case.stop_time / 3, message="left the domain")
        return Outcome("ok", metrics={"rms": rms, "rms_after_disturbance": after,
                                      "max_position_error": 0.1 * case.magnitude,
                                      "control_effort": {"U1": 20.0 + case.unc}})
