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


def signal_metrics(table: np.ndarray) -> dict:
    """For a table of any system: RMS, min, max and final value of each recorded signal,
    ``{"signals": {name: {...}}}`` (None for a table without rows)."""
    if not len(table):
        return {"signals": None}
    return {"signals": {name: {"rms": _rms(table[name] ** 2), "min": float(table[name].min()),
                               "max": float(table[name].max()),
                               "final": float(table[name][-1])}
                        for name in table.dtype.names if name != "time"}}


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


def _rms(values: np.ndarray) -> float:
    return float(math.sqrt(np.mean(values))) if values.size else float("nan")


def compute_metrics(table: np.ndarray, t_on: float | None = None,
                    hover_thrust: float | None = None) -> dict:
    """RMS of X1..X4 over the whole run and from ``t_on`` on, per-axis RMS, the
    largest position error and the control effort per window (``control_effort``,
    ``control_effort_after_disturbance``): RMS of U1, of ||U2|| and, given the
    true vehicle's ``hover_thrust`` m g, of U1 - m g (the thrust the task costs).

    An empty window (a run that stopped before t_on) gives None, never NaN.
    """
    errors = tracking_errors(table)
    time = table["time"]
    windows = {"rms": np.ones(time.shape, bool)}
    if t_on is not None:
        windows["rms_after_disturbance"] = time >= t_on
    metrics: dict = {}
    for key, mask in windows.items():
        if not mask.any():
            metrics[key] = None
            metrics[key + "_per_axis"] = None
            metrics[_EFFORT[key]] = None
            continue
        metrics[key] = {group: _rms(sum(errors[n][mask] ** 2 for n, _, _ in cols))
                        for group, cols in ERROR_GROUPS.items()}
        metrics[key + "_per_axis"] = {name: _rms(errors[name][mask] ** 2)
                                      for name in ERROR_COLUMNS}
        # The four columns only: a masked copy of the whole table costs more than the rest.
        metrics[_EFFORT[key]] = _effort({n: table[n][mask] for n in CONTROL_COLUMNS},
                                        hover_thrust)
    position_error = np.sqrt(errors["e_x"] ** 2 + errors["e_y"] ** 2 + errors["e_z"] ** 2)
    metrics["max_position_error"] = float(position_error.max()) if time.size else None
    # Only with a rotor model (its thrusts are reported; zeros mean the ideal actuation).
    if "saturated" in table.dtype.names and any(np.any(table[f"T{k}"]) for k in range(1, 5)
                                                  if f"T{k}" in table.dtype.names):
        metrics["saturation"] = saturation_time(table, t_on)
    return metrics


_EFFORT = {"rms": "control_effort", "rms_after_disturbance": "control_effort_after_disturbance"}


def _effort(table: dict[str, np.ndarray], hover_thrust: float | None) -> dict[str, float]:
    U2 = table["U2_phi"] ** 2 + table["U2_theta"] ** 2 + table["U2_psi"] ** 2
    effort = {"U1_rms": _rms(table["U1"] ** 2), "U2_rms": _rms(U2)}
    if hover_thrust is not None:
        effort["U1_hover_dev_rms"] = _rms((table["U1"] - hover_thrust) ** 2)
    return effort


def saturation_time(table: np.ndarray, t_on: float | None = None) -> dict[str, float]:
    """Seconds with a rotor command clipped: over the run and, with t_on, from t_on on."""
    time = table["time"]
    span = np.diff(time, prepend=time[:1])  # the first row closes no step
    flagged = table["saturated"] > 0.5
    out = {"saturated_s": float(span[flagged].sum())}
    if t_on is not None:
        out["saturated_after_disturbance_s"] = float(span[flagged & (time > t_on)].sum())
    return out
