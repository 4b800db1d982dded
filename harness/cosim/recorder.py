"""Record the master's signals every output interval into a structured array, time first.

The row for t_n is what the FMUs exchange at the communication point t_n,
before any of them steps from it: continuous outputs (plant state, reference,
disturbance) at t_n; discrete outputs (controller commands) as held over
[t_n-1, t_n] (the FMU's initial output in the first row); external input
signals at t_n, the values the master applies for the step from t_n. This is
the row convention of `mrise_fmu.simulate`, so tables compare column by column.

Column names are the Real output names, then the externally fed inputs, or
``fmu.variable`` where two FMUs use the same name.

Given a ``sink``, the recorder streams (mrise_fmu.rows.RowBuffer, as the in-process
engines): it holds at most ``chunk_rows`` rows and hands each full chunk (a structured
array) to the sink, so memory does not grow with the horizon; ``table()`` is then the
rows not yet handed over, and ``flush()`` hands them over too.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping, Sequence

import numpy as np
from fmpy.simulation import Input

from harness.cosim.system import Schedule
from harness.cosim.wiring import ExternalInput
from mrise_fmu.rows import CHUNK_ROWS, RowBuffer, Sink

__all__ = ["CHUNK_ROWS", "Recorder", "Sink", "column_names", "result_table"]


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
    master writes the outputs into (read, never written, here). With a `sink`,
    full chunks of `chunk_rows` rows go to it (see the module doc).
    """

    def __init__(self, index: Mapping[tuple[str, str], int], signals: np.ndarray,
                 externals: Iterable[ExternalInput], experiment: Schedule,
                 sink: Sink | None = None, chunk_rows: int = CHUNK_ROWS):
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
        self.buffer = RowBuffer(self.names, experiment.rows, sink, chunk_rows)

    def sample(self, t: float) -> None:
        """Record the communication point t (call before any FMU steps from t)."""
        row = self.buffer.next_row()
        row[0] = t
        row[1:self.n_outputs + 1] = self.signals
        col = self.n_outputs + 1
        for times, table in self.externals:
            # fmpy's own interpolation: exactly what Input.apply(t) sets.
            values, _ = Input.interpolate(t, times, table)
            row[col:col + len(values)] = values
            col += len(values)

    def table(self) -> np.ndarray:
        """The recorded rows (streaming: those not yet handed to the sink), structured."""
        return self.buffer.table()

    def flush(self) -> None:
        """Hand the rows held to the sink and empty the buffer (no sink: nothing to do)."""
        self.buffer.flush()
