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

The update is written once in ``mrise_fmu.kernels.law``; this class holds its state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import ClassVar

from ..kernels import law as kernel


class SampledRiseLaw:
    """u_dot = -(k_s + 1) r - rho for one loop (three axes), sampled as described above.

    Subclasses set ``kind`` (``kernels.law.MRISE`` or ``RISE``): which robust term rho is.
    """

    kind: ClassVar[float]

    def __init__(self, k_u: float, k_s: float, beta: float, alpha_a: float, alpha_b: float,
                 eps: float, z_floor: float | None = None) -> None:
        self.k_u, self.k_s, self.beta = k_u, k_s, beta
        self.alpha_a, self.alpha_b = alpha_a, alpha_b
        self.eps, self.z_floor = eps, z_floor
        self.constants = kernel.constants(self.kind, k_u, k_s, beta, alpha_a, alpha_b, eps,
                                          -math.inf if z_floor is None else z_floor)
        self.reset()

    def reset(self) -> None:
        self.state: tuple[float, ...] = kernel.INITIAL_STATE

    @property
    def u(self) -> list[float]:
        return list(self.state[0:3])

    def robust(self, e: Sequence[float], e_dot: Sequence[float], e_ddot: Sequence[float],
               norm_u: float) -> list[float]:
        """The three components of rho."""
        return list(kernel.robust(e, e_dot, e_ddot, norm_u, self.constants))

    def command(self, e: Sequence[float], e_dot: Sequence[float], e_ddot: Sequence[float],
                h: float) -> list[float]:
        """u at this sample, h after the previous one (h is ignored on the first call)."""
        self.state = kernel.update(self.state, e, e_dot, e_ddot, h, self.constants)
        return list(self.state[0:3])

    def get_state(self) -> list[float]:
        return list(self.state)

    def set_state(self, values: Sequence[float]) -> None:
        state = tuple(float(x) for x in values)
        if len(state) != kernel.N_STATE:
            raise ValueError(f"law state needs {kernel.N_STATE} values, got {len(state)}")
        self.state = state
