"""The plant's right-hand side, eq. (1)-(2), and its fixed-step RK4.

    m * Lambda_ddot = -K1 * Lambda_dot - [0, 0, m g] + G1(Gamma) * U1 + d_Lambda     (1)
    J * Gamma_ddot  = -K2 * Gamma_dot  + G2 * U2 + d_Gamma                            (2)

with G2 = diag(l, l, c) and the standard G1 (the printed y-component is a typo,
see the README's "Reproducing the paper"):

    G1 = [c(psi)s(theta)c(phi) + s(psi)s(phi),
          s(psi)s(theta)c(phi) - c(psi)s(phi),
          c(theta)c(phi)]

State order: x y z vx vy vz phi theta psi phi_dot theta_dot psi_dot. The
coefficients are divided through by m and J once (``coefficients``), and the
input terms once per step (``input_terms``), not once per RK4 stage.
"""

from __future__ import annotations

import math
from math import cos, sin  # one lookup, not two, in the 30 calls per step

HALF_PI = 0.5 * math.pi

# domain_status codes
IN_DOMAIN = 0
NOT_FINITE = 1
FLIPPED = 2


def coefficients(m: float, g: float, l: float, c: float, J1: float, J2: float, J3: float,  # noqa: E741
                 k_x: float, k_y: float, k_z: float, k_phi: float, k_theta: float,
                 k_psi: float) -> tuple:
    """(damping, gains) of eq. (1)-(2) pre-divided by m and J:
    damping = (K1/m, K2/J), gains = (1/m, g, l/J1, l/J2, c/J3, 1/J1, 1/J2, 1/J3)."""
    inv_m = 1.0 / m
    damping = (k_x * inv_m, k_y * inv_m, k_z * inv_m, k_phi / J1, k_theta / J2, k_psi / J3)
    gains = (inv_m, g, l / J1, l / J2, c / J3, 1.0 / J1, 1.0 / J2, 1.0 / J3)
    return damping, gains


def input_terms(U, d, gains) -> tuple:
    """The terms of eq. (1)-(2) that depend on the inputs only, pre-divided by m and J:
    (U1/m, d_Lambda/m - g e3, G2 U2/J + d_Gamma/J). Constant while the inputs are held."""
    inv_m, g, lJ1, lJ2, cJ3, iJ1, iJ2, iJ3 = gains
    return (U[0] * inv_m, d[0] * inv_m, d[1] * inv_m, d[2] * inv_m - g,
            lJ1 * U[1] + d[3] * iJ1, lJ2 * U[2] + d[4] * iJ2, cJ3 * U[3] + d[5] * iJ3)


def accelerations(vx: float, vy: float, vz: float, phi: float, theta: float, psi: float,
                  p: float, q: float, r: float, inputs, damping) -> tuple:
    """Linear and angular accelerations of eq. (1)-(2), ``inputs`` from ``input_terms``."""
    u1, fx, fy, fz, tp, tq, tr = inputs
    kx, ky, kz, kphi, ktheta, kpsi = damping
    cphi, sphi = cos(phi), sin(phi)
    cth, sth = cos(theta), sin(theta)
    cpsi, spsi = cos(psi), sin(psi)
    return (
        fx - kx * vx + (cpsi * sth * cphi + spsi * sphi) * u1,
        fy - ky * vy + (spsi * sth * cphi - cpsi * sphi) * u1,
        fz - kz * vz + cth * cphi * u1,
        tp - kphi * p,
        tq - ktheta * q,
        tr - kpsi * r,
    )


def rhs(s, inputs, damping) -> tuple:
    """d(state)/dt of eq. (1)-(2) for inputs held (``inputs`` from ``input_terms``)."""
    a = accelerations(s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11], inputs, damping)
    return (s[3], s[4], s[5], a[0], a[1], a[2], s[9], s[10], s[11], a[3], a[4], a[5])


def rk4_step(s, inputs, damping, h: float, substeps: int) -> tuple:
    """Classical RK4 over ``h`` in ``substeps`` sub-steps with the inputs held.

    Returns (state at t + h, accelerations at t + h). Unrolled on scalars: the
    kinematic half of the state (positions, angles) has the velocities as
    derivatives, so only the accelerations are evaluated per stage.
    """
    acc = accelerations  # a local: CPython looks it up once, not five times
    hs = h / substeps
    h2, h6 = 0.5 * hs, hs / 6.0
    x, y, z, vx, vy, vz, phi, th, psi, p, q, r = s
    for _ in range(substeps):
        a1 = acc(vx, vy, vz, phi, th, psi, p, q, r, inputs, damping)
        vx2, vy2, vz2 = vx + h2 * a1[0], vy + h2 * a1[1], vz + h2 * a1[2]
        p2, q2, r2 = p + h2 * a1[3], q + h2 * a1[4], r + h2 * a1[5]
        a2 = acc(vx2, vy2, vz2, phi + h2 * p, th + h2 * q, psi + h2 * r, p2, q2, r2,
                           inputs, damping)
        vx3, vy3, vz3 = vx + h2 * a2[0], vy + h2 * a2[1], vz + h2 * a2[2]
        p3, q3, r3 = p + h2 * a2[3], q + h2 * a2[4], r + h2 * a2[5]
        a3 = acc(vx3, vy3, vz3, phi + h2 * p2, th + h2 * q2, psi + h2 * r2,
                           p3, q3, r3, inputs, damping)
        vx4, vy4, vz4 = vx + hs * a3[0], vy + hs * a3[1], vz + hs * a3[2]
        p4, q4, r4 = p + hs * a3[3], q + hs * a3[4], r + hs * a3[5]
        a4 = acc(vx4, vy4, vz4, phi + hs * p3, th + hs * q3, psi + hs * r3,
                           p4, q4, r4, inputs, damping)
        x += h6 * (vx + 2.0 * (vx2 + vx3) + vx4)
        y += h6 * (vy + 2.0 * (vy2 + vy3) + vy4)
        z += h6 * (vz + 2.0 * (vz2 + vz3) + vz4)
        phi += h6 * (p + 2.0 * (p2 + p3) + p4)
        th += h6 * (q + 2.0 * (q2 + q3) + q4)
        psi += h6 * (r + 2.0 * (r2 + r3) + r4)
        vx += h6 * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0])
        vy += h6 * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1])
        vz += h6 * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2])
        p += h6 * (a1[3] + 2.0 * (a2[3] + a3[3]) + a4[3])
        q += h6 * (a1[4] + 2.0 * (a2[4] + a3[4]) + a4[4])
        r += h6 * (a1[5] + 2.0 * (a2[5] + a3[5]) + a4[5])
    return ((x, y, z, vx, vy, vz, phi, th, psi, p, q, r),
            acc(vx, vy, vz, phi, th, psi, p, q, r, inputs, damping))


def domain_status(s) -> int:
    """IN_DOMAIN, NOT_FINITE (any NaN or inf, or a sum so large it overflows: diverged
    as well) or FLIPPED (|phi| or |theta| reached pi/2)."""
    if not math.isfinite(sum(s)):
        return NOT_FINITE
    if abs(s[6]) >= HALF_PI or abs(s[7]) >= HALF_PI:
        return FLIPPED
    return IN_DOMAIN


def outputs(s, a) -> tuple:
    """Plant outputs in interface.PLANT_STATE order: x y z, v, a, angles, rates, ang. acc."""
    return (s[0], s[1], s[2], s[3], s[4], s[5], a[0], a[1], a[2],
            s[6], s[7], s[8], s[9], s[10], s[11], a[3], a[4], a[5])
