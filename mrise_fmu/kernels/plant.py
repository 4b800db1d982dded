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
    """(damping, input_gains) of eq. (1)-(2) pre-divided by m and J:
    damping = (K1/m, K2/J), input_gains = (1/m, g, l/J1, l/J2, c/J3, 1/J1, 1/J2, 1/J3)."""
    inv_m = 1.0 / m
    damping = (k_x * inv_m, k_y * inv_m, k_z * inv_m, k_phi / J1, k_theta / J2, k_psi / J3)
    input_gains = (inv_m, g, l / J1, l / J2, c / J3, 1.0 / J1, 1.0 / J2, 1.0 / J3)
    return damping, input_gains


def input_terms(U, d, input_gains) -> tuple:
    """The terms of eq. (1)-(2) that depend on the inputs only, pre-divided by m and J:
    (U1/m, d_Lambda/m - g e3, G2 U2/J + d_Gamma/J). Constant while the inputs are held."""
    inv_m, g, lJ1, lJ2, cJ3, iJ1, iJ2, iJ3 = input_gains
    return (U[0] * inv_m, d[0] * inv_m, d[1] * inv_m, d[2] * inv_m - g,
            lJ1 * U[1] + d[3] * iJ1, lJ2 * U[2] + d[4] * iJ2, cJ3 * U[3] + d[5] * iJ3)


def attitude_column(phi: float, theta: float, psi: float) -> tuple:
    """G1(Gamma) of eq. (1), the thrust's direction in the inertial frame."""
    return thrust_direction(sin(phi), cos(phi), sin(theta), cos(theta), sin(psi), cos(psi))


def thrust_direction(sphi: float, cphi: float, sth: float, cth: float, spsi: float,
                     cpsi: float) -> tuple:
    """G1 of eq. (1) from the sines and cosines of phi, theta and psi."""
    return (cpsi * sth * cphi + spsi * sphi, spsi * sth * cphi - cpsi * sphi, cth * cphi)


def accelerations(vx: float, vy: float, vz: float, p: float, q: float, r: float, g1,
                  inputs, damping) -> tuple:
    """Linear and angular accelerations of eq. (1)-(2); ``g1`` = attitude_column(angles)
    (its first three values: the batch engine's carries more), ``inputs`` from
    ``input_terms``."""
    u1, fx, fy, fz, tp, tq, tr = inputs
    kx, ky, kz, kphi, ktheta, kpsi = damping
    gx, gy, gz = g1[0], g1[1], g1[2]
    return (
        fx - kx * vx + gx * u1,
        fy - ky * vy + gy * u1,
        fz - kz * vz + gz * u1,
        tp - kphi * p,
        tq - ktheta * q,
        tr - kpsi * r,
    )


def rhs(s, inputs, damping) -> tuple:
    """d(state)/dt of eq. (1)-(2) for inputs held (``inputs`` from ``input_terms``)."""
    a = accelerations(s[3], s[4], s[5], s[9], s[10], s[11], attitude_column(s[6], s[7], s[8]),
                      inputs, damping)
    return (s[3], s[4], s[5], a[0], a[1], a[2], s[9], s[10], s[11], a[3], a[4], a[5])


def rk4_step(s, g1, inputs, damping, h: float, substeps: int) -> tuple:
    """Classical RK4 over ``h`` in ``substeps`` sub-steps with the inputs held, from the
    state ``s`` whose attitude_column is ``g1``.

    Returns (state at t + h, accelerations at t + h, attitude_column at t + h). Unrolled on
    scalars: the kinematic half of the state (positions, angles) has the velocities as
    derivatives, so only the accelerations are evaluated per stage. The first stage of a
    step is at the state the previous step ended in, whose G1 that step has computed (for
    its accelerations at t + h): passed on, its trigonometry is paid once, not twice.
    """
    acc, col = accelerations, attitude_column  # locals: CPython looks each up once
    hs = h / substeps
    h2, h6 = 0.5 * hs, hs / 6.0
    x, y, z, vx, vy, vz, phi, th, psi, p, q, r = s
    for _ in range(substeps):
        # Unpacked once each: CPython indexes a tuple slower than it reads a local.
        ax1, ay1, az1, ap1, aq1, ar1 = acc(vx, vy, vz, p, q, r, g1, inputs, damping)
        vx2, vy2, vz2 = vx + h2 * ax1, vy + h2 * ay1, vz + h2 * az1
        p2, q2, r2 = p + h2 * ap1, q + h2 * aq1, r + h2 * ar1
        ax2, ay2, az2, ap2, aq2, ar2 = acc(
            vx2, vy2, vz2, p2, q2, r2, col(phi + h2 * p, th + h2 * q, psi + h2 * r), inputs,
            damping)
        vx3, vy3, vz3 = vx + h2 * ax2, vy + h2 * ay2, vz + h2 * az2
        p3, q3, r3 = p + h2 * ap2, q + h2 * aq2, r + h2 * ar2
        ax3, ay3, az3, ap3, aq3, ar3 = acc(
            vx3, vy3, vz3, p3, q3, r3, col(phi + h2 * p2, th + h2 * q2, psi + h2 * r2), inputs,
            damping)
        vx4, vy4, vz4 = vx + hs * ax3, vy + hs * ay3, vz + hs * az3
        p4, q4, r4 = p + hs * ap3, q + hs * aq3, r + hs * ar3
        ax4, ay4, az4, ap4, aq4, ar4 = acc(
            vx4, vy4, vz4, p4, q4, r4, col(phi + hs * p3, th + hs * q3, psi + hs * r3), inputs,
            damping)
        x += h6 * (vx + 2.0 * (vx2 + vx3) + vx4)
        y += h6 * (vy + 2.0 * (vy2 + vy3) + vy4)
        z += h6 * (vz + 2.0 * (vz2 + vz3) + vz4)
        phi += h6 * (p + 2.0 * (p2 + p3) + p4)
        th += h6 * (q + 2.0 * (q2 + q3) + q4)
        psi += h6 * (r + 2.0 * (r2 + r3) + r4)
        vx += h6 * (ax1 + 2.0 * (ax2 + ax3) + ax4)
        vy += h6 * (ay1 + 2.0 * (ay2 + ay3) + ay4)
        vz += h6 * (az1 + 2.0 * (az2 + az3) + az4)
        p += h6 * (ap1 + 2.0 * (ap2 + ap3) + ap4)
        q += h6 * (aq1 + 2.0 * (aq2 + aq3) + aq4)
        r += h6 * (ar1 + 2.0 * (ar2 + ar3) + ar4)
        g1 = col(phi, th, psi)
    return ((x, y, z, vx, vy, vz, phi, th, psi, p, q, r),
            acc(vx, vy, vz, p, q, r, g1, inputs, damping), g1)


def rk4_varying(s, stage_inputs, damping, h: float) -> tuple:
    """Classical RK4 over ``h`` with inputs that change over the step (the rotor model's
    lagging thrust, mrise_fmu.actuation): ``stage_inputs`` are the input_terms at the
    start, middle and end of each sub-step, 2 n + 1 values for n sub-steps (an end is the
    next start). Returns what rk4_step returns. A step split in two integrates the same
    input path, so the split changes the result by RK4's truncation error only. Written on
    tuples: the compiled loop, which has no rotor model, never runs it."""
    n = (len(stage_inputs) - 1) // 2
    hs = h / n
    for j in range(n):
        start, middle, end = stage_inputs[2 * j], stage_inputs[2 * j + 1], stage_inputs[2 * j + 2]
        k1 = rhs(s, start, damping)
        k2 = rhs(tuple(x + 0.5 * hs * d for x, d in zip(s, k1)), middle, damping)
        k3 = rhs(tuple(x + 0.5 * hs * d for x, d in zip(s, k2)), middle, damping)
        k4 = rhs(tuple(x + hs * d for x, d in zip(s, k3)), end, damping)
        s = tuple(x + hs / 6.0 * (a + 2.0 * (b + c) + d)
                  for x, a, b, c, d in zip(s, k1, k2, k3, k4))
    g1 = attitude_column(s[6], s[7], s[8])
    return s, accelerations(s[3], s[4], s[5], s[9], s[10], s[11], g1, stage_inputs[-1],
                            damping), g1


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
