"""Record the master's signals every output interval into a structured array, time first.

The row for t_n holds what the FMUs exchange at t_n: continuous outputs (plant
state, reference, disturbance) as they are at t_n, i.e. before their producer
steps from t_n; discrete outputs (controller commands) as computed at t_n and
held over [t_n, t_n+1], i.e. after their producer stepped; external input
signals as applied at t_n. The last row (t_N) repeats the discrete outputs of
the last step, since nothing is computed at t_N.

Column names are the variable names (outputs, then externally fed inputs), or
``fmu.variable`` where two FMUs use the same name.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from harness.system import Experiment

if TYPE_CHECKING:
    from harness.master import Master


class Recorder:
    """Samples a Master's output vector and external inputs into preallocated rows."""

    def __init__(self, master: Master, experiment: Experiment):
        wiring = master.wiring
        every, n = experiment.steps_per_output, experiment.n_steps
        self.signals = master.signals
        self.steps_done = 0
        entries: list[tuple[str, str, str]] = []  # (fmu, variable, kind)
        for info in wiring.fmus:
            for v in info.description.modelVariables:
                if (info.name, v.name) in master.index:
                    discrete = (v.variability or "continuous") != "continuous"
                    entries.append((info.name, v.name, "discrete" if discrete else "continuous"))
        for ext in wiring.externals:
            entries += [(ext.fmu, name, "external") for name in ext.signals.dtype.names[1:]]
        counts: dict[str, int] = {}
        for _, var, _ in entries:
            counts[var] = counts.get(var, 0) + 1
        self.names = ["time"] + [var if counts[var] == 1 else f"{fmu}.{var}"
                                 for fmu, var, _ in entries]

        def select(kind: str) -> tuple[np.ndarray, np.ndarray]:
            cols = [i + 1 for i, e in enumerate(entries) if e[2] == kind]
            src = [master.index[(entries[i - 1][0], entries[i - 1][1])] for i in cols]
            return np.asarray(cols, dtype=np.intp), np.asarray(src, dtype=np.intp)

        self.cont_cols, self.cont_src = select("continuous")
        self.disc_cols, self.disc_src = select("discrete")
        # External values are read back from fmpy's Input buffers: exactly what was applied.
        self.external: list[tuple[int, object, str]] = [
            (i + 1, master.slaves[fmu], var) for i, (fmu, var, kind) in enumerate(entries)
            if kind == "external"]
        rows = (n - 1) // every + 2
        self.data = np.full((rows, len(self.names)), np.nan)
        self.row = 0

    def sample_continuous(self, t: float) -> None:
        self.data[self.row, 0] = t
        self.data[self.row, self.cont_cols] = self.signals[self.cont_src]

    def sample_discrete(self) -> None:
        self.data[self.row, self.disc_cols] = self.signals[self.disc_src]
        for col, slave, var in self.external:
            self.data[self.row, col] = slave.external_value(var)
        self.row += 1

    def complete_row(self) -> None:
        """Finish a row whose step failed, if its values are all finite (else drop it)."""
        if self.row < len(self.data) and not np.isnan(self.data[self.row, 0]):
            self.sample_discrete()
            if not np.isfinite(self.data[self.row - 1]).all():
                self.row -= 1

    def table(self) -> np.ndarray:
        """The completed rows as a structured array (a row whose step failed is left out)."""
        rows = np.ascontiguousarray(self.data[:self.row])
        dtype = np.dtype([(n, np.float64) for n in self.names])
        return rows.view(dtype).reshape(-1)
