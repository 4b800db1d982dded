"""The traditional RISE baseline (Xian, Dawson, de Queiroz, Chen, IEEE TAC 2004).

In the letter's sign convention (e = actual - desired) the law is

    u_dot = -(k_s + 1) r - beta sgn(e2)

which needs no acceleration when integrated once:

    u(t) = u(0) - (k_s + 1) (e2(t) - e2(0))
           - integral_0^t [ (k_s + 1) alpha_b e2 + beta sgn(e2) ] dtau

with e2 = e1_dot + alpha_a e1 and sgn replaced by tanh(s / eps). The same
gains as MRISE are used so the comparison is fair; k_u does not appear.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class RiseLaw:
    """The RISE law for one loop (three axes); the integral by forward Euler."""

    def __init__(self, k_u: float, k_s: float, beta: float, alpha_a: float, alpha_b: float,
                 eps: float, z_floor: float | None = None) -> None:
        del k_u  # same signature as MriseLaw; RISE has no ||u|| term
        self.k_s1, self.beta, self.alpha_a, self.alpha_b = k_s + 1.0, beta, alpha_a, alpha_b
        self.inv_eps = 1.0 / eps
        self.z_floor = z_floor
        self.reset()

    def reset(self) -> None:
        self.integral = [0.0, 0.0, 0.0]
        self.e2_0 = [0.0, 0.0, 0.0]
        self.started = False

    def command(self, e: Sequence[float], e_dot: Sequence[float], e_ddot: Sequence[float],
                h: float) -> list[float]:
        """Advance the integral from t to t + h with the errors at t; return u."""
        del e_ddot  # RISE needs no acceleration
        e2 = [e_dot[i] + self.alpha_a * e[i] for i in range(3)]
        if not self.started:
            self.e2_0, self.started = e2, True
        ks1, b, beta, ie, integral = self.k_s1, self.alpha_b, self.beta, self.inv_eps, self.integral
        u = [0.0, 0.0, 0.0]
        for i in range(3):
            integral[i] += h * (ks1 * b * e2[i] + beta * math.tanh(e2[i] * ie))
            u[i] = -ks1 * (e2[i] - self.e2_0[i]) - integral[i]
        if self.z_floor is not None and u[2] < self.z_floor:
            u[2] = self.z_floor
        return u

    def get_state(self) -> list[float]:
        return [*self.integral, *self.e2_0, float(self.started)]

    def set_state(self, values: Sequence[float]) -> None:
        v = [float(x) for x in values]
        self.integral, self.e2_0, self.started = v[0:3], v[3:6], bool(v[6])
