"""A run's rows on their way out of an engine: shaped into the result table, measured, passed on.

Every engine (the FMU master, the in-process loop, the compiled loop) hands its rows to a
:class:`MeasuredRows`, either as chunks while it runs (streamed to a sink, a long horizon)
or as its whole table once at the end. Each chunk is shaped into the result table's form
(column order, the tracking errors), fed to the metrics accumulator of
:mod:`mrise_fmu.metrics` (the letter's measures where the quadrotor's signals are there,
per-signal figures otherwise) and passed to the sink, if any. So a streamed run and a run
that keeps its table get their metrics from the same sums.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from mrise_fmu.metrics import SignalMetrics, TrackingMetrics, metrics_for
from mrise_fmu.rows import Sink


class MeasuredRows:
    """Call it with each chunk of raw rows, in time order; ``metrics()`` at the end."""

    def __init__(self, shape: Callable[[np.ndarray], np.ndarray], t_on: float | None,
                 sink: Sink | None = None):
        self.shape, self.t_on, self.sink = shape, t_on, sink
        self.accumulator: TrackingMetrics | SignalMetrics | None = None

    def __call__(self, raw: np.ndarray) -> np.ndarray:
        """The chunk shaped (result columns), after measuring it and passing it on."""
        table = self.shape(raw)
        if self.accumulator is None:  # the first chunk's columns say which measures apply
            self.accumulator = metrics_for(table.dtype.names, self.t_on)
        self.accumulator.add(table)
        if self.sink is not None and len(table):
            self.sink(table)
        return table

    def metrics(self) -> dict[str, Any]:
        """The run's metrics; {} for a quadrotor run without a row (it failed at once)."""
        acc = self.accumulator
        if acc is None or (isinstance(acc, TrackingMetrics) and not acc.rows):
            return {}
        return acc.result()
