"""The modified RISE law of the letter, eq. (16) (outer loop) and (31) (inner loop).

With the errors of eq. (10)-(11) (and (18), (22) for the attitude loop),

    e2 = e1_dot + alpha_a e1,    r = e2_dot + alpha_b e2
       = e1_ddot + (alpha_a + alpha_b) e1_dot + alpha_a alpha_b e1,

the command u is a state whose rate is

    u_dot = -k_u ||u|| sgn(r) - (k_s + 1) r - beta sgn(r)                  (16), (31)

with sgn(s) replaced by tanh(s / eps) (Section V). The letter's text speaks of
sgn(r_dot), but every equation uses sgn(r): so does this code. r needs the
measured acceleration e1_ddot (an ideal accelerometer in our plant).
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class MriseLaw:
    """Eq. (16)/(31) for one loop (three axes), integrated by forward Euler."""

    def __init__(self, k_u: float, k_s: float, beta: float, alpha_a: float, alpha_b: float,
                 eps: float, z_floor: float | None = None) -> None:
        self.k_u, self.k_s1, self.beta = k_u, k_s + 1.0, beta
        self.c1, self.c0 = alpha_a + alpha_b, alpha_a * alpha_b
        self.inv_eps = 1.0 / eps
        # Lower bound on the third component (thrust must stay positive); the
        # state itself is clamped so that the integrator does not wind up.
        self.z_floor = z_floor
        self.reset()

    def reset(self) -> None:
        self.u = [0.0, 0.0, 0.0]  # u(0) = 0: hover

    def command(self, e: Sequence[float], e_dot: Sequence[float], e_ddot: Sequence[float],
                h: float) -> list[float]:
        """Advance u from t to t + h with the errors at t; return u(t + h)."""
        u = self.u
        robust = self.k_u * math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) + self.beta
        c1, c0, ks1, ie = self.c1, self.c0, self.k_s1, self.inv_eps
        for i in range(3):
            r = e_ddot[i] + c1 * e_dot[i] + c0 * e[i]
            u[i] += h * (-robust * math.tanh(r * ie) - ks1 * r)
        if self.z_floor is not None and u[2] < self.z_floor:
            u[2] = self.z_floor
        return u

    def get_state(self) -> list[float]:
        return list(self.u)

    def set_state(self, values: Sequence[float]) -> None:
        self.u = [float(v) for v in values[:3]]
