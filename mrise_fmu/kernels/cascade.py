"""The cascade of Section III: outer law, eq. (19)-(21), command filter, inner law, eq. (8).

The sampled-data contract and the modelling choices are described in
``mrise_fmu.controllers.cascade`` (structure), ``.attitude`` (eq. 19-21) and
``.command_filter`` (the filter); these are their equations.

A command filter's state is (value, rate, command, started): x, x_dot at the
current time and the command held over the step that ended then. With the analytic
attitude derivative (``ANALYTIC``) the same 4-tuple holds (phi_d, phi_d_dot, phi_d_ddot,
started) of the unfiltered eq. (19)-(20), the rate from the outer law's own u_dot.

The laws are arguments: ``law_update(state, e, e_dot, e_ddot, h, constants)`` and
``law_rate(state, e, e_dot, e_ddot, constants)`` of a law module (docs/ADD-A-CONTROLLER.md),
plain functions here, compile-time constants when numba compiles the loop for one law.
"""

from __future__ import annotations

import math

FILTER_STATE = (0.0, 0.0, 0.0, 0.0)  # at rest at 0, not started
# How the inner loop gets phi_d, theta_d's derivatives (the ``derivative`` argument).
FILTER, ANALYTIC = 0.0, 1.0


def desired_attitude(u1x: float, u1y: float, u1z: float, psi_d: float,
                     m: float, g: float) -> tuple:
    """(U1, phi_d, theta_d) for the virtual acceleration u1 and yaw psi_d, eq. (19)-(21)."""
    az = u1z + g
    U1 = m * math.sqrt(u1x * u1x + u1y * u1y + az * az)
    sp, cp = math.sin(psi_d), math.cos(psi_d)
    # Clamp: |m/U1 (...)| <= 1 holds exactly, round-off may push it past.
    arg = (u1x * sp - u1y * cp) * m / U1
    phi_d = math.asin(max(-1.0, min(1.0, arg)))
    theta_d = math.atan2(u1x * cp + u1y * sp, az)
    return U1, phi_d, theta_d


def attitude_rates(u1x: float, u1y: float, u1z: float, du1x: float, du1y: float,
                   du1z: float, psi_d: float, psi_d_dot: float, g: float) -> tuple:
    """(phi_d_dot, theta_d_dot): eq. (19)-(20) differentiated along u1_dot and psi_d_dot.

    With a = (u1x, u1y, u1z + g), q = ax sin psi - ay cos psi, p = ax cos psi + ay sin psi
    and n = |a|: phi_d = asin(q/n), theta_d = atan2(p, az), so
    phi_d_dot = (n q_dot - q n_dot) / (n sqrt(p^2 + az^2)) and
    theta_d_dot = (az p_dot - p az_dot) / (p^2 + az^2).
    """
    az = u1z + g
    sp, cp = math.sin(psi_d), math.cos(psi_d)
    q = u1x * sp - u1y * cp
    p = u1x * cp + u1y * sp
    dq = du1x * sp - du1y * cp + psi_d_dot * p
    dp = du1x * cp + du1y * sp - psi_d_dot * q
    horizontal2 = p * p + az * az  # n^2 - q^2 > 0: az > 0 (the thrust floor)
    n = math.sqrt(horizontal2 + q * q)
    dn = (u1x * du1x + u1y * du1y + az * du1z) / n
    return ((n * dq - q * dn) / (n * math.sqrt(horizontal2)),
            (az * dp - p * du1z) / horizontal2)


def analytic_advance(f, value: float, rate: float, elapsed: float) -> tuple:
    """The analytic derivative's state at a sample: (value, rate, acceleration, started), the
    acceleration the difference of the rates since the previous sample (0 at the first)."""
    accel = (rate - f[1]) / elapsed if f[3] != 0.0 and elapsed > 0.0 else 0.0
    return (value, rate, accel, 1.0)


def desired_accel(f, omega: float, derivative: float) -> float:
    """phi_d_ddot (or theta_d_ddot) just before now: the filter's, or the analytic one."""
    return f[2] if derivative == ANALYTIC else filter_accel(f, omega)


def filter_start(value: float) -> tuple:
    """At rest at ``value`` (no start-up transient from 0)."""
    return (value, 0.0, value, 1.0)


def filter_accel_at(f, command: float, omega: float) -> float:
    """x_ddot = omega^2 (u - x) - 2 omega x_dot now, with ``command`` as u."""
    return omega * omega * (command - f[0]) - 2.0 * omega * f[1]


def filter_accel(f, omega: float) -> float:
    """x_ddot just before now: u is the command of the step that ended."""
    return filter_accel_at(f, f[2], omega)


def filter_decay(omega: float, h: float) -> float:
    return math.exp(-omega * h)


def filter_advance(f, command: float, h: float, omega: float, decay: float) -> tuple:
    """From t to t + h with ``command`` held, exactly; ``decay`` = filter_decay(omega, h)."""
    ex, v = f[0] - command, f[1]
    k = (v + omega * ex) * h
    return (command + (ex + k) * decay, (v - omega * k) * decay, command, 1.0)


def outer_errors(y, ref) -> tuple:
    """Position errors e1 (10), their rate and acceleration: (e, e_dot, e_ddot)."""
    return ((y[0] - ref[0], y[1] - ref[1], y[2] - ref[2]),
            (y[3] - ref[4], y[4] - ref[5], y[5] - ref[6]),
            (y[6] - ref[8], y[7] - ref[9], y[8] - ref[10]))


def attitude_command(u1, psid: float, f_phi, f_theta, nominal) -> tuple:
    """Eq. (19)-(21) from the outer law's u1: (U1, phi_c, theta_c, f_phi, f_theta), the
    filters started on the first command (no start-up transient)."""
    U1, phi_c, theta_c = desired_attitude(u1[0], u1[1], u1[2], psid, nominal[0], nominal[1])
    if f_phi[3] == 0.0:
        f_phi = filter_start(phi_c)
        f_theta = filter_start(theta_c)
    return U1, phi_c, theta_c, f_phi, f_theta


def inner_errors(y, ref, f_phi, f_theta, omega: float, derivative: float) -> tuple:
    """Attitude errors e3 (18) against the filtered (or analytic) phi_d, theta_d and psi_d,
    their rate and acceleration (each acceleration the one just before now)."""
    return ((y[9] - f_phi[0], y[10] - f_theta[0], y[11] - ref[3]),
            (y[12] - f_phi[1], y[13] - f_theta[1], y[14] - ref[7]),
            (y[15] - desired_accel(f_phi, omega, derivative),
             y[16] - desired_accel(f_theta, omega, derivative), y[17] - ref[11]))


def outputs(U1: float, u1, u2, f_phi, f_theta, nominal) -> tuple:
    """(U1, U2 = G2_nom^-1 J_nom u2 (8)) and the diagnostics, interface order; the filters
    as at the sample (before they advance)."""
    return (U1, nominal[2] * u2[0], nominal[3] * u2[1], nominal[4] * u2[2],
            f_phi[0], f_theta[0], f_phi[1], f_theta[1], u1[0], u1[1], u1[2])


def no_rate(s, e, e_dot, e_ddot, k) -> tuple:
    """The ``law_rate`` of a law without its own u_dot: never called, since the analytic
    attitude derivative is refused for such a law before a run; NaN if it were."""
    return (math.nan, math.nan, math.nan)


def update(outer, inner, f_phi, f_theta, t_prev: float, t: float, h: float, y, ref,
           k_outer, k_inner, nominal, omega: float, decay: float, derivative: float,
           law_update, law_rate) -> tuple:
    """One sample of the cascade at t with the sampled-data law ``law_update`` (and its
    ``law_rate``) in both loops; returns (outputs, outer, inner, f_phi, f_theta).

    ``y``: plant outputs (interface.PLANT_STATE order), ``ref``: reference (interface.REFERENCE),
    ``nominal`` = (m, g, J1/l, J2/l, J3/c), ``decay`` = filter_decay(omega, h). ``outputs`` are
    (U1, U2_phi, U2_theta, U2_psi) and (phi_d, theta_d, phi_d_dot, theta_d_dot, u1_x, u1_y,
    u1_z), interface order. ``derivative``: FILTER (the command filter) or ANALYTIC (eq.
    (19)-(20) differentiated along the outer law's u_dot, ``law_rate``).
    """
    elapsed = t - t_prev  # since the previous sample; unused on the first call
    e, e_dot, e_ddot = outer_errors(y, ref)
    outer = law_update(outer, e, e_dot, e_ddot, elapsed, k_outer)
    if derivative == ANALYTIC:
        du = law_rate(outer, e, e_dot, e_ddot, k_outer)
        U1, phi_c, theta_c = desired_attitude(outer[0], outer[1], outer[2], ref[3],
                                              nominal[0], nominal[1])
        phi_dot, theta_dot = attitude_rates(outer[0], outer[1], outer[2], du[0], du[1], du[2],
                                            ref[3], ref[7], nominal[1])
        f_phi = analytic_advance(f_phi, phi_c, phi_dot, elapsed)
        f_theta = analytic_advance(f_theta, theta_c, theta_dot, elapsed)
    else:
        U1, phi_c, theta_c, f_phi, f_theta = attitude_command(outer, ref[3], f_phi, f_theta,
                                                              nominal)
    e, e_dot, e_ddot = inner_errors(y, ref, f_phi, f_theta, omega, derivative)
    inner = law_update(inner, e, e_dot, e_ddot, elapsed, k_inner)
    out = outputs(U1, outer, inner, f_phi, f_theta, nominal)
    if derivative != ANALYTIC:
        f_phi = filter_advance(f_phi, phi_c, h, omega, decay)
        f_theta = filter_advance(f_theta, theta_c, h, omega, decay)
    return out, outer, inner, f_phi, f_theta


def initial_output(nominal) -> tuple:
    """Outputs before the first update: the hover command (U1 = m g, no torque)."""
    return (nominal[0] * nominal[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
