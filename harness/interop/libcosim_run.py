"""Run an SSP archive with libcosim (libcosimpy) and record it like our master does.

libcosim's fixed-step algorithm is Jacobi: at every communication point all
slaves step on the outputs of the previous point, so it is compared with our
master's ``algorithm = "jacobi"``. Times are integer nanoseconds inside
libcosim; the step must be a whole number of nanoseconds.

The result is a structured array, ``time`` first, one column per Real output
of every component (``component.variable`` where names repeat), one row per
output interval from t0 + h on, with the row convention of harness.cosim.recorder
(values at the communication point, before the step from it). The row at t0
is missing: libcosim initialises in its first step and its observer only sees
values after a step.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from harness.cosim.recorder import column_names, result_table

NS = 1_000_000_000


@dataclass
class LibcosimResult:
    status: str  # "ok" | "error"
    table: np.ndarray
    message: str = ""


def run_ssp(ssp: Path, stop_time: float, step: float, output_interval: float | None = None,
            start_time: float = 0.0) -> LibcosimResult:
    """Run `ssp` from start_time to stop_time at a fixed step; record every output_interval."""
    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    step_ns = round(step * NS)
    if abs(step_ns - step * NS) > 1e-6 * step * NS:
        raise ValueError(f"step {step} s is not a whole number of nanoseconds")
    n_steps = round((stop_time - start_time) / step)
    every = 1 if output_interval is None else round(output_interval / step)

    execution = CosimExecution.from_ssp_file(str(ssp), step_size=step_ns)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    columns: list[tuple[int, str, list[int]]] = []  # (slave index, name, value refs)
    entries: list[tuple[str, str]] = []  # (slave, output) in column order
    for info in execution.slave_infos():
        index, slave = info.index, info.name.decode()
        outputs = [(v.name.decode(), v.reference) for v in execution.slave_variables(index)
                   if v.causality == CosimVariableCausality.OUTPUT.value
                   and v.type == CosimVariableType.REAL.value]
        entries += [(slave, n) for n, _ in outputs]
        columns.append((index, slave, [r for _, r in outputs]))
    names = column_names(entries)

    rows = []

    def sample(t: float) -> None:
        row = [t]
        for index, _, refs in columns:
            row += observer.last_real_values(index, refs)
        rows.append(tuple(row))

    status, message = "ok", ""
    for n in range(1, n_steps + 1):
        # libcosim initialises the slaves in its first step, and its observer
        # only sees values after a step: the table starts at t0 + h.
        if not execution.step(1):
            status = "error"
            message = f"libcosim failed in the step to t = {start_time + n * step:g} s"
            break
        if n % every == 0 or n == n_steps:
            sample(start_time + n * step)
    return LibcosimResult(status, result_table(names, rows), message)
