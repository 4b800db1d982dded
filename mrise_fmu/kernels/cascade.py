"""The cascade of Section III: outer law, eq. (19)-(21), command filter, inner law, eq. (8).

The sampled-data contract and the modelling choices are described in
``mrise_fmu.controllers.cascade`` (structure), ``.attitude`` (eq. 19-21) and
``.command_filter`` (the filter); these are their equations.

A command filter's state is (value, rate, command, started): x, x_dot at the
current time and the command held over the step that ended then.
"""

from __future__ import annotations

import math

from . import law

FILTER_STATE = (0.0, 0.0, 0.0, 0.0)  # at rest at 0, not started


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


def filter_start(value: float) -> tuple:
    """At rest at ``value`` (no start-up transient from 0)."""
    return (value, 0.0, value, 1.0)


def filter_accel(f, omega: float) -> float:
    """x_ddot = omega^2 (u - x) - 2 omega x_dot just before now (command of the step that ended)."""
    return omega * omega * (f[2] - f[0]) - 2.0 * omega * f[1]


def filter_decay(omega: float, h: float) -> float:
    return math.exp(-omega * h)


def filter_advance(f, command: float, h: float, omega: float, decay: float) -> tuple:
    """From t to t + h with ``command`` held, exactly; ``decay`` = filter_decay(omega, h)."""
    ex, v = f[0] - command, f[1]
    k = (v + omega * ex) * h
    return (command + (ex + k) * decay, (v - omega * k) * decay, command, 1.0)


def update(outer, inner, f_phi, f_theta, t_prev: float, t: float, h: float, y, ref,
           k_outer, k_inner, nominal, omega: float, decay: float) -> tuple:
    """One sample of the cascade at t; returns (outputs, outer, inner, f_phi, f_theta).

    ``y``: plant outputs (interface.PLANT_STATE order), ``ref``: reference (interface.REFERENCE),
    ``nominal`` = (m, g, J1/l, J2/l, J3/c), ``decay`` = filter_decay(omega, h). ``outputs`` are
    (U1, U2_phi, U2_theta, U2_psi) and (phi_d, theta_d, phi_d_dot, theta_d_dot, u1_x, u1_y,
    u1_z), interface order.
    """
    (x, yy, z, vx, vy, vz, ax, ay, az, phi, theta, psi,
     phi_dot, theta_dot, psi_dot, phi_dd, theta_dd, psi_dd) = y
    (xd, yd, zd, psid, xd_dot, yd_dot, zd_dot, psid_dot,
     xd_dd, yd_dd, zd_dd, psid_dd) = ref
    m, g, kt_phi, kt_theta, kt_psi = nominal

    elapsed = t - t_prev  # since the previous sample; unused on the first call
    outer = law.update(outer, (x - xd, yy - yd, z - zd), (vx - xd_dot, vy - yd_dot, vz - zd_dot),
                       (ax - xd_dd, ay - yd_dd, az - zd_dd), elapsed, k_outer)
    U1, phi_c, theta_c = desired_attitude(outer[0], outer[1], outer[2], psid, m, g)

    if f_phi[3] == 0.0:  # start on the first command: no start-up transient
        f_phi = filter_start(phi_c)
        f_theta = filter_start(theta_c)
    phi_d, theta_d = f_phi[0], f_theta[0]
    phi_d_dot, theta_d_dot = f_phi[1], f_theta[1]
    inner = law.update(inner, (phi - phi_d, theta - theta_d, psi - psid),
                       (phi_dot - phi_d_dot, theta_dot - theta_d_dot, psi_dot - psid_dot),
                       (phi_dd - filter_accel(f_phi, omega),
                        theta_dd - filter_accel(f_theta, omega), psi_dd - psid_dd),
                       elapsed, k_inner)
    f_phi = filter_advance(f_phi, phi_c, h, omega, decay)
    f_theta = filter_advance(f_theta, theta_c, h, omega, decay)
    out = (U1, kt_phi * inner[0], kt_theta * inner[1], kt_psi * inner[2],
           phi_d, theta_d, phi_d_dot, theta_d_dot, outer[0], outer[1], outer[2])
    return out, outer, inner, f_phi, f_theta


def initial_output(nominal) -> tuple:
    """Outputs before the first update: the hover command (U1 = m g, no torque)."""
    return (nominal[0] * nominal[1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
