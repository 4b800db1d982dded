"""Record the master's signals every output interval into a structured array, time first.

The row for t_n is what the FMUs exchange at the communication point t_n,
before any of them steps from it: continuous outputs (plant state, reference,
disturbance) at t_n; discrete outputs (controller commands) as held over
[t_n-1, t_n] (the FMU's initial output in the first row); external input
signals at t_n, the values the master applies for the step from t_n. This is
the row convention of `mrise_fmu.simulate`, so tables compare column by column.

Column names are the Real output names, then the externally fed inputs, or
``fmu.variable`` where two FMUs use the same name.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
from fmpy.simulation import Input

from harness.cosim.system import Experiment
from harness.cosim.wiring import ExternalInput


def column_names(entries: Sequence[tuple[str, str]]) -> list[str]:
    """The result column of each (fmu, variable): the variable's name, or ``fmu.variable``
    where two FMUs use that name. Every host's table (ours, libcosim's, ecos's) uses it."""
    counts = Counter(var for _, var in entries)
    return [var if counts[var] == 1 else f"{fmu}.{var}" for fmu, var in entries]


def result_table(names: Sequence[str], rows: Sequence[Sequence[float]]) -> np.ndarray:
    """Rows (time first) as a structured array with columns ``time, *names``."""
    dtype = np.dtype([("time", np.float64)] + [(n, np.float64) for n in names])
    return np.array([tuple(r) for r in rows], dtype=dtype)


class Recorder:
    """Samples an output vector and external input signals into preallocated rows.

    `index` maps (fmu, output) to its position in `signals`, the vector the
    master writes the outputs into (read, never written, here).
    """

    def __init__(self, index: Mapping[tuple[str, str], int], signals: np.ndarray,
                 externals: Iterable[ExternalInput], experiment: Experiment):
        self.signals = signals
        entries = list(index)  # (fmu, output) in signal-vector order
        self.n_outputs = len(entries)
        self.externals = []  # (time grid, table) per external input, fmpy's layout
        for ext in externals:
            names = ext.signals.dtype.names
            entries += [(ext.fmu, n) for n in names[1:]]
            self.externals.append((ext.signals["time"],
                                   np.stack([ext.signals[n] for n in names[1:]])))
        self.names = ["time", *column_names(entries)]
        every, n = experiment.steps_per_output, experiment.n_steps
        self.data = np.empty((n // every + (2 if n % every else 1), len(self.names)))
        self.row = 0

    def sample(self, t: float) -> None:
        """Record the communication point t (call before any FMU steps from t)."""
        row = self.data[self.row]
        row[0] = t
        row[1:self.n_outputs + 1] = self.signals
        col = self.n_outputs + 1
        for times, table in self.externals:
            # fmpy's own interpolation: exactly what Input.apply(t) sets.
            values, _ = Input.interpolate(t, times, table)
            row[col:col + len(values)] = values
            col += len(values)
        self.row += 1

    def table(self) -> np.ndarray:
        """The recorded rows as a structured array."""
        rows = np.ascontiguousarray(self.data[:self.row])
        dtype = np.dtype([(n, np.float64) for n in self.names])
        return rows.view(dtype).reshape(-1)
