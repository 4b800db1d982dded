"""Tracking errors and the letter's performance measures (Fig. 4).

Input is a result table: a numpy structured array with ``time`` first and the
port names of interface.py as fields (plant outputs, reference, controller
outputs). Errors follow the letter's convention e = actual - desired:

- X1: position    e_x  e_y  e_z                (eq. 10)
- X2: velocity    e_vx e_vy e_vz
- X3: attitude    e_phi e_theta e_psi           (eq. 18, against the filtered phi_d, theta_d)
- X4: body rates  e_phi_dot e_theta_dot e_psi_dot

RMS of a group is sqrt(mean over samples of the squared error norm); groups
are reported separately because they mix metres and radians.

Saturation time: a row at t_n carries the plant's ``saturated`` flag of the
step [t_(n-1), t_n], so the saturated time is the sum of t_n - t_(n-1) over
the flagged rows (exact when every step is recorded, else the recorded
steps stand for the interval since the previous row).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

ERROR_GROUPS: dict[str, tuple[tuple[str, str, str], ...]] = {
    "X1": (("e_x", "x", "xd"), ("e_y", "y", "yd"), ("e_z", "z", "zd")),
    "X2": (("e_vx", "vx", "xd_dot"), ("e_vy", "vy", "yd_dot"), ("e_vz", "vz", "zd_dot")),
    "X3": (("e_phi", "phi", "phi_d"), ("e_theta", "theta", "theta_d"), ("e_psi", "psi", "psid")),
    "X4": (("e_phi_dot", "phi_dot", "phi_d_dot"), ("e_theta_dot", "theta_dot", "theta_d_dot"),
           ("e_psi_dot", "psi_dot", "psid_dot")),
}
ERROR_COLUMNS = tuple(name for group in ERROR_GROUPS.values() for name, _, _ in group)
CONTROL_COLUMNS = ("U1", "U2_phi", "U2_theta", "U2_psi")
# What the letter's measures (and figures) read: the states, their references, the commands.
QUADROTOR_COLUMNS = frozenset({n for group in ERROR_GROUPS.values() for _, a, d in group
                               for n in (a, d)} | set(CONTROL_COLUMNS))


def is_quadrotor_table(table: np.ndarray) -> bool:
    """The table has every signal of the letter's measures (QUADROTOR_COLUMNS)."""
    return set(table.dtype.names or ()) >= QUADROTOR_COLUMNS


def tracking_errors(table: np.ndarray) -> dict[str, np.ndarray]:
    """The twelve error signals of ERROR_COLUMNS, as arrays over the table's rows."""
    return {name: table[actual] - table[desired]
            for group in ERROR_GROUPS.values() for name, actual, desired in group}


def with_errors(table: np.ndarray) -> np.ndarray:
    """The table with the ERROR_COLUMNS appended (for result files)."""
    errors = tracking_errors(table)
    dtype = table.dtype.descr + [(name, "f8") for name in ERROR_COLUMNS]
    out = np.empty(table.shape, dtype=dtype)
    for name in table.dtype.names:
        out[name] = table[name]
    for name, values in errors.items():
        out[name] = values
    return out


def compute_metrics(table: np.ndarray, t_on: float | None = None,
                    hover_thrust: float | None = None) -> dict:
    """RMS of X1..X4 over the whole run and from ``t_on`` on, per-axis RMS, the
    largest position error and the control effort per window (``control_effort``,
    ``control_effort_after_disturbance``): RMS of U1, of ||U2|| and, given the
    true vehicle's ``hover_thrust`` m g, of U1 - m g (the thrust the task costs).

    An empty window (a run that stopped before t_on) gives None, never NaN. This is
    :class:`TrackingMetrics` fed the whole table as one chunk.
    """
    return TrackingMetrics(t_on, hover_thrust).fed(table).result()


def signal_metrics(table: np.ndarray) -> dict:
    """For a table of any system: RMS, min, max and final value of each recorded signal,
    ``{"signals": {name: {...}}}`` (None for a table without rows); :class:`SignalMetrics`
    fed the whole table as one chunk."""
    return SignalMetrics().fed(table).result()


def saturation_time(table: np.ndarray, t_on: float | None = None) -> dict[str, float]:
    """Seconds with a rotor command clipped: over the run and, with t_on, from t_on on."""
    return SaturationTime(t_on).fed(table).result()


def metrics_for(names: tuple[str, ...], t_on: float | None = None,
                hover_thrust: float | None = None) -> TrackingMetrics | SignalMetrics:
    """The accumulator for a table with these columns: the letter's measures where it has
    the quadrotor's signals (QUADROTOR_COLUMNS), per-signal figures for any other system."""
    if set(names) >= QUADROTOR_COLUMNS:
        return TrackingMetrics(t_on, hover_thrust)
    return SignalMetrics()


# Accumulators ------------------------------------------------------------------------
#
# A run's table may arrive in chunks (a long horizon streamed to disk): each accumulator
# takes consecutive chunks of rows in time order through ``add`` and gives the measures of
# their concatenation through ``result``. The whole-table functions above feed it one
# chunk, so there is one set of formulas. Within a chunk the sums are numpy's (pairwise);
# across chunks they are compensated (Neumaier), so the chunk size changes a figure by a
# few ulps at most, and one chunk gives numpy's mean exactly.


class _Sums:
    """Neumaier-compensated running sums of a fixed number of quantities."""

    def __init__(self, n: int):
        self.total, self.compensation = np.zeros(n), np.zeros(n)

    def add(self, values: np.ndarray) -> None:
        t = self.total + values
        big = np.abs(self.total) >= np.abs(values)
        self.compensation += np.where(big, (self.total - t) + values,
                                      (values - t) + self.total)
        self.total = t

    def value(self) -> np.ndarray:
        return self.total + self.compensation


class _Accumulator:
    """What every accumulator has: the rows added so far, and the one-chunk shortcut."""

    rows: int

    def add(self, table: np.ndarray) -> None: ...

    def fed(self, table: np.ndarray) -> Any:
        """This accumulator after adding `table` (the whole-table functions' one chunk)."""
        self.add(table)
        return self


class _Window:
    """The sums of one metrics window: squared errors per group and per axis, the effort."""

    def __init__(self, hover_thrust: float | None):
        self.hover_thrust = hover_thrust
        self.count = 0
        self.sums = _Sums(len(ERROR_GROUPS) + len(ERROR_COLUMNS) + 3)

    def add(self, table: np.ndarray, errors: dict[str, np.ndarray], mask: np.ndarray) -> None:
        if not mask.any():
            return
        self.count += int(np.count_nonzero(mask))
        squares = [np.add.reduce(sum(errors[n][mask] ** 2 for n, _, _ in cols))
                   for cols in ERROR_GROUPS.values()]
        squares += [np.add.reduce(errors[name][mask] ** 2) for name in ERROR_COLUMNS]
        U1 = table["U1"][mask]
        U2 = table["U2_phi"][mask] ** 2 + table["U2_theta"][mask] ** 2 \
            + table["U2_psi"][mask] ** 2
        hover = 0.0 if self.hover_thrust is None else self.hover_thrust
        squares += [np.add.reduce(U1 ** 2), np.add.reduce(U2),
                    np.add.reduce((U1 - hover) ** 2)]
        self.sums.add(np.array(squares))

    def result(self) -> tuple[dict | None, dict | None, dict | None]:
        """(RMS per group, RMS per axis, control effort), None for an empty window."""
        if not self.count:
            return None, None, None
        rms = [math.sqrt(v / self.count) for v in self.sums.value()]
        groups = dict(zip(ERROR_GROUPS, rms, strict=False))
        axes = dict(zip(ERROR_COLUMNS, rms[len(ERROR_GROUPS):], strict=False))
        effort = {"U1_rms": rms[-3], "U2_rms": rms[-2]}
        if self.hover_thrust is not None:
            effort["U1_hover_dev_rms"] = rms[-1]
        return groups, axes, effort


_EFFORT = {"rms": "control_effort", "rms_after_disturbance": "control_effort_after_disturbance"}


class TrackingMetrics(_Accumulator):
    """:func:`compute_metrics` over a table given in chunks (see the section's comment)."""

    def __init__(self, t_on: float | None = None, hover_thrust: float | None = None):
        self.t_on, self.rows = t_on, 0
        self.windows = {"rms": _Window(hover_thrust)}
        if t_on is not None:
            self.windows["rms_after_disturbance"] = _Window(hover_thrust)
        self.max_position_error: float | None = None
        self.saturation = SaturationTime(t_on)
        self.thrust_reported = False  # a rotor model's thrusts are in the table (not zeros)

    def add(self, table: np.ndarray) -> None:
        if not len(table):
            return
        self.rows += len(table)
        errors = tracking_errors(table)
        time = table["time"]
        masks = {"rms": np.ones(time.shape, bool)}
        if self.t_on is not None:
            masks["rms_after_disturbance"] = time >= self.t_on
        for key, window in self.windows.items():
            window.add(table, errors, masks[key])
        position = float(np.sqrt(errors["e_x"] ** 2 + errors["e_y"] ** 2
                                 + errors["e_z"] ** 2).max())
        if self.max_position_error is None or position > self.max_position_error:
            self.max_position_error = position
        names = table.dtype.names
        if "saturated" in names:
            self.saturation.add(table)
            self.thrust_reported = self.thrust_reported or any(
                np.any(table[f"T{k}"]) for k in range(1, 5) if f"T{k}" in names)

    def result(self) -> dict:
        metrics: dict = {}
        for key, window in self.windows.items():
            metrics[key], metrics[key + "_per_axis"], metrics[_EFFORT[key]] = window.result()
        metrics["max_position_error"] = self.max_position_error
        # Only with a rotor model (its thrusts are reported; zeros mean the ideal actuation).
        if self.thrust_reported:
            metrics["saturation"] = self.saturation.result()
        return metrics


class SaturationTime(_Accumulator):
    """:func:`saturation_time` over a table given in chunks."""

    def __init__(self, t_on: float | None = None):
        self.t_on, self.rows = t_on, 0
        self.last_time: float | None = None  # the previous chunk's last row closes no step
        self.sums = _Sums(2)

    def add(self, table: np.ndarray) -> None:
        if not len(table):
            return
        self.rows += len(table)
        time = table["time"]
        before = time[:1] if self.last_time is None else [self.last_time]
        span = np.diff(time, prepend=before)  # the first row of the run closes no step
        self.last_time = float(time[-1])
        flagged = table["saturated"] > 0.5
        after = np.add.reduce(span[flagged & (time > self.t_on)]) if self.t_on is not None \
            else 0.0
        self.sums.add(np.array([np.add.reduce(span[flagged]), after]))

    def result(self) -> dict[str, float]:
        total, after = self.sums.value()
        out = {"saturated_s": float(total)}
        if self.t_on is not None:
            out["saturated_after_disturbance_s"] = float(after)
        return out


class SignalMetrics(_Accumulator):
    """:func:`signal_metrics` over a table given in chunks."""

    def __init__(self) -> None:
        self.rows = 0
        self.names: list[str] = []
        self.squares: _Sums | None = None
        self.low = self.high = self.final = np.zeros(0)

    def add(self, table: np.ndarray) -> None:
        if not len(table):
            return
        values = [table[n] for n in table.dtype.names if n != "time"]
        if self.squares is None:
            self.names = [n for n in table.dtype.names if n != "time"]
            self.squares = _Sums(len(values))
            self.low = np.full(len(values), np.inf)
            self.high = np.full(len(values), -np.inf)
        self.rows += len(table)
        self.squares.add(np.array([np.add.reduce(v ** 2) for v in values]))
        self.low = np.minimum(self.low, [v.min() for v in values])
        self.high = np.maximum(self.high, [v.max() for v in values])
        self.final = np.array([v[-1] for v in values])

    def result(self) -> dict:
        if self.squares is None:
            return {"signals": None}
        squares = self.squares.value()
        return {"signals": {name: {"rms": math.sqrt(squares[k] / self.rows),
                                   "min": float(self.low[k]), "max": float(self.high[k]),
                                   "final": float(self.final[k])}
                            for k, name in enumerate(self.names)}}
