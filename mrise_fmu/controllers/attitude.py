"""Thrust and desired roll/pitch from the outer loop's virtual acceleration, eq. (19)-(21).

The outer loop commands u1 = G1 U1 / m - [0, 0, g] (eq. 7). Inverting it for
a given desired yaw psi_d:

    U1      = m sqrt(u1x^2 + u1y^2 + (u1z + g)^2)                          (21)
    phi_d   = asin( m/U1 (u1x sin psi_d - u1y cos psi_d) )                 (19)
    theta_d = atan2( u1x cos psi_d + u1y sin psi_d, u1z + g )              (20)

atan2 replaces the printed tan^-1 so that theta_d keeps its quadrant; the
caller keeps u1z + g > 0 (a quadrotor cannot pull down). The equations are in
``mrise_fmu.kernels.cascade``.
"""

from __future__ import annotations

from ..kernels.cascade import desired_attitude

__all__ = ["desired_attitude"]
