"""Thrust and desired roll/pitch from the outer loop's virtual acceleration, eq. (19)-(21).

The outer loop commands u1 = G1 U1 / m - [0, 0, g] (eq. 7). Inverting it for
a given desired yaw psi_d:

    U1      = m sqrt(u1x^2 + u1y^2 + (u1z + g)^2)                          (21)
    phi_d   = asin( m/U1 (u1x sin psi_d - u1y cos psi_d) )                 (19)
    theta_d = atan2( u1x cos psi_d + u1y sin psi_d, u1z + g )              (20)

atan2 replaces the printed tan^-1 so that theta_d keeps its quadrant; the
caller keeps u1z + g > 0 (a quadrotor cannot pull down).
"""

from __future__ import annotations

import math


def desired_attitude(u1x: float, u1y: float, u1z: float, psi_d: float,
                     m: float, g: float) -> tuple[float, float, float]:
    """Return (U1, phi_d, theta_d) for the virtual acceleration u1 and yaw psi_d."""
    az = u1z + g
    U1 = m * math.sqrt(u1x * u1x + u1y * u1y + az * az)
    sp, cp = math.sin(psi_d), math.cos(psi_d)
    # Clamp: |m/U1 (...)| <= 1 holds exactly, round-off may push it past.
    arg = (u1x * sp - u1y * cp) * m / U1
    phi_d = math.asin(max(-1.0, min(1.0, arg)))
    theta_d = math.atan2(u1x * cp + u1y * sp, az)
    return U1, phi_d, theta_d
