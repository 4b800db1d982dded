"""The sampled-data integration shared by MRISE (16)/(31) and the RISE baseline.

Both laws are a state u whose rate is a linear term in the filtered error r
plus a robust term:

    u_dot = -(k_s + 1) r - rho,     r = e_ddot + (alpha_a + alpha_b) e_dot + alpha_a alpha_b e

with rho = (k_u ||u|| + beta) tanh(r/eps) for MRISE and rho = beta tanh(e2/eps),
e2 = e_dot + alpha_a e, for RISE. The controller runs at sampling instants
t_0, t_1, ...; at t_n it reads the errors e_n, e_dot_n and (MRISE) e_ddot_n, and
returns u(t_n), which the caller holds over [t_n, t_(n+1)]. The update is

    u_n = u_(n-1) - (k_s + 1) [ (e_dot_n - e_dot_(n-1)) + (alpha_a + alpha_b)(e_n - e_(n-1))
                                + alpha_a alpha_b (h/2)(e_n + e_(n-1)) ]
          - (h/2) (rho_n + rho_(n-1)),                     h = t_n - t_(n-1)

so that:

- the linear term is integrated exactly from measured differences: the
  acceleration inside r is never summed numerically (a Riemann sum of e_ddot
  carries an O(h) error times the attitude acceleration), only the integral
  of e needs a quadrature (the trapezoid rule);
- MRISE needs the acceleration in its robust term only, and with k_u = beta = 0
  both laws are the same discrete law, as they are the same law in continuous
  time;
- the robust term is integrated by the trapezoid rule over the samples at both
  ends (rho_n with ||u_(n-1)||, since u_n is what is being computed).

The first call, at t_0, only records the sample: u(t_0) = 0 (hover, as in the
letter). The third component is kept above ``z_floor`` (the thrust floor) by
clamping the state itself, so neither law winds up against it.
"""

from __future__ import annotations

from collections.abc import Sequence


class SampledRiseLaw:
    """u_dot = -(k_s + 1) r - rho for one loop (three axes), sampled as described above.

    Subclasses define ``robust(e, e_dot, e_ddot, norm_u)``: the three components of rho.
    """

    def __init__(self, k_u: float, k_s: float, beta: float, alpha_a: float, alpha_b: float,
                 eps: float, z_floor: float | None = None) -> None:
        self.k_u, self.k_s, self.beta = k_u, k_s, beta
        self.alpha_a, self.alpha_b = alpha_a, alpha_b
        self.c1, self.c0 = alpha_a + alpha_b, alpha_a * alpha_b
        self.inv_eps = 1.0 / eps
        self.z_floor = z_floor
        self.reset()

    def reset(self) -> None:
        self.u = [0.0, 0.0, 0.0]
        self.e_prev = [0.0, 0.0, 0.0]
        self.e_dot_prev = [0.0, 0.0, 0.0]
        self.rho_prev = [0.0, 0.0, 0.0]
        self.started = False

    def robust(self, e: Sequence[float], e_dot: Sequence[float], e_ddot: Sequence[float],
               norm_u: float) -> list[float]:
        raise NotImplementedError

    def command(self, e: Sequence[float], e_dot: Sequence[float], e_ddot: Sequence[float],
                h: float) -> list[float]:
        """u at this sample, h after the previous one (h is ignored on the first call)."""
        u = self.u
        norm_u = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) ** 0.5
        rho = self.robust(e, e_dot, e_ddot, norm_u)
        if self.started:
            K, c1, half_c0h, half_h = self.k_s + 1.0, self.c1, 0.5 * self.c0 * h, 0.5 * h
            ep, edp, rp = self.e_prev, self.e_dot_prev, self.rho_prev
            for i in range(3):
                linear = (e_dot[i] - edp[i]) + c1 * (e[i] - ep[i]) + half_c0h * (e[i] + ep[i])
                u[i] -= K * linear + half_h * (rho[i] + rp[i])
            if self.z_floor is not None and u[2] < self.z_floor:
                u[2] = self.z_floor
        self.e_prev, self.e_dot_prev, self.rho_prev = list(e), list(e_dot), rho
        self.started = True
        return u

    def get_state(self) -> list[float]:
        return [*self.u, *self.e_prev, *self.e_dot_prev, *self.rho_prev, float(self.started)]

    def set_state(self, values: Sequence[float]) -> None:
        v = [float(x) for x in values]
        self.u, self.e_prev, self.e_dot_prev, self.rho_prev = v[0:3], v[3:6], v[6:9], v[9:12]
        self.started = bool(v[12])
