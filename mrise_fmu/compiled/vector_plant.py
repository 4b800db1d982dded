"""The plant's RK4 step as the batch engine runs it: the same stages, every attitude column
by rotation from sines and cosines carried from step to step.

``kernels.plant.rk4_step`` evaluates G1 (eq. 1) at four angles per sub-step: the state's,
then phi + h/2 p, phi + h/2 p2 and phi + h p3 (and theta, psi likewise), each with three
sines and three cosines, and at the sub-step's end. Here the ``g1`` the loop carries holds
the column and the sines and cosines it was made of (``attitude_state``): each shifted
angle's sine and cosine come by the angle-sum rule from those and the small shift's
(``vector_math.sincos_small``: no reduction, no quadrant), and so do the sub-step's end's
(the rotation by its increment): no argument reduction in a step. The rest is the same
arithmetic in the same order.

The rotated sines and cosines are those of phi + dphi, not of its rounding, and their own
round-off adds up from step to step: the batch engine computes them again from the angles
every ``RESYNC`` steps (``attitude_state``), so what is carried stays within ~RESYNC ulp.
The columns agree with ``kernels.plant``'s to round-off while a sub-step turns an angle by
at most ``vector_math.SMALL_ANGLE`` (|rate| h / substeps: 400 rad/s at 0.25 ms; tests);
beyond, as ``sincos_small`` (the batch runner checks such a draw on the compiled engine).
The batch engine's copies of the kernels take ``rk4_step`` for ``plant.rk4_step`` and
``attitude_state`` for ``plant.attitude_column`` (``vector_kernels``): the compiled engine
and the FMUs never run them.
"""

from __future__ import annotations

from ..kernels.plant import accelerations, thrust_direction
from .vector_math import sincos, sincos_small

RESYNC = 64  # steps between two computations of the carried sines and cosines


def attitude_state(phi: float, theta: float, psi: float) -> tuple:
    """The ``g1`` the batch engine carries: G1 (eq. 1) at the angles, then their sines and
    cosines (the plant's accelerations read the first three)."""
    sphi, cphi = sincos(phi)
    sth, cth = sincos(theta)
    spsi, cpsi = sincos(psi)
    return with_column((sphi, cphi, sth, cth, spsi, cpsi))


def with_column(trig) -> tuple:
    """(G1 from ``trig``, then ``trig``): an ``attitude_state``."""
    gx, gy, gz = thrust_direction(*trig)
    return (gx, gy, gz, trig[0], trig[1], trig[2], trig[3], trig[4], trig[5])


def rotated(trig, dphi: float, dtheta: float, dpsi: float) -> tuple:
    """The sines and cosines of the angles of ``trig``, each shifted by its small d: the
    angle-sum rule sin(a + d) = sin a cos d + cos a sin d, cos(a + d) = cos a cos d -
    sin a sin d."""
    sp0, cp0, st0, ct0, ss0, cs0 = trig
    sd, cd = sincos_small(dphi)
    sphi, cphi = sp0 * cd + cp0 * sd, cp0 * cd - sp0 * sd
    sd, cd = sincos_small(dtheta)
    sth, cth = st0 * cd + ct0 * sd, ct0 * cd - st0 * sd
    sd, cd = sincos_small(dpsi)
    spsi, cpsi = ss0 * cd + cs0 * sd, cs0 * cd - ss0 * sd
    return (sphi, cphi, sth, cth, spsi, cpsi)


def rk4_step(s, g1, inputs, damping, h: float, substeps: int) -> tuple:
    """``kernels.plant.rk4_step``'s classical RK4 (its arguments, its result, ``g1`` an
    ``attitude_state``), every column by ``rotated``."""
    acc = accelerations
    hs = h / substeps
    h2, h6 = 0.5 * hs, hs / 6.0
    x, y, z, vx, vy, vz, phi, th, psi, p, q, r = s
    trig = (g1[3], g1[4], g1[5], g1[6], g1[7], g1[8])
    for _ in range(substeps):
        ax1, ay1, az1, ap1, aq1, ar1 = acc(vx, vy, vz, p, q, r, g1, inputs, damping)
        vx2, vy2, vz2 = vx + h2 * ax1, vy + h2 * ay1, vz + h2 * az1
        p2, q2, r2 = p + h2 * ap1, q + h2 * aq1, r + h2 * ar1
        g = thrust_direction(*rotated(trig, h2 * p, h2 * q, h2 * r))
        ax2, ay2, az2, ap2, aq2, ar2 = acc(vx2, vy2, vz2, p2, q2, r2, g, inputs, damping)
        vx3, vy3, vz3 = vx + h2 * ax2, vy + h2 * ay2, vz + h2 * az2
        p3, q3, r3 = p + h2 * ap2, q + h2 * aq2, r + h2 * ar2
        g = thrust_direction(*rotated(trig, h2 * p2, h2 * q2, h2 * r2))
        ax3, ay3, az3, ap3, aq3, ar3 = acc(vx3, vy3, vz3, p3, q3, r3, g, inputs, damping)
        vx4, vy4, vz4 = vx + hs * ax3, vy + hs * ay3, vz + hs * az3
        p4, q4, r4 = p + hs * ap3, q + hs * aq3, r + hs * ar3
        g = thrust_direction(*rotated(trig, hs * p3, hs * q3, hs * r3))
        ax4, ay4, az4, ap4, aq4, ar4 = acc(vx4, vy4, vz4, p4, q4, r4, g, inputs, damping)
        x += h6 * (vx + 2.0 * (vx2 + vx3) + vx4)
        y += h6 * (vy + 2.0 * (vy2 + vy3) + vy4)
        z += h6 * (vz + 2.0 * (vz2 + vz3) + vz4)
        dphi = h6 * (p + 2.0 * (p2 + p3) + p4)
        dth = h6 * (q + 2.0 * (q2 + q3) + q4)
        dpsi = h6 * (r + 2.0 * (r2 + r3) + r4)
        phi += dphi
        th += dth
        psi += dpsi
        vx += h6 * (ax1 + 2.0 * (ax2 + ax3) + ax4)
        vy += h6 * (ay1 + 2.0 * (ay2 + ay3) + ay4)
        vz += h6 * (az1 + 2.0 * (az2 + az3) + az4)
        p += h6 * (ap1 + 2.0 * (ap2 + ap3) + ap4)
        q += h6 * (aq1 + 2.0 * (aq2 + aq3) + aq4)
        r += h6 * (ar1 + 2.0 * (ar2 + ar3) + ar4)
        trig = rotated(trig, dphi, dth, dpsi)
        g1 = with_column(trig)
    return ((x, y, z, vx, vy, vz, phi, th, psi, p, q, r),
            acc(vx, vy, vz, p, q, r, g1, inputs, damping), g1)
