"""The modified RISE law of the letter, eq. (16) (outer loop) and (31) (inner loop).

With the errors of eq. (10)-(11) (and (18), (22) for the attitude loop),

    e2 = e1_dot + alpha_a e1,    r = e2_dot + alpha_b e2
       = e1_ddot + (alpha_a + alpha_b) e1_dot + alpha_a alpha_b e1,

the command u is a state whose rate is

    u_dot = -k_u ||u|| sgn(r) - (k_s + 1) r - beta sgn(r)                  (16), (31)

with sgn(s) replaced by tanh(s / eps) (Section V). The letter's text speaks of
sgn(r_dot), but every equation uses sgn(r): so does this code. The robust term
needs the measured acceleration e1_ddot (an ideal accelerometer in our plant);
the linear term is integrated exactly and needs none (see ``sampled_law``).
"""

from __future__ import annotations

from ..kernels import law as kernel
from .sampled_law import SampledRiseLaw


class MriseLaw(SampledRiseLaw):
    """Eq. (16)/(31) for one loop: rho = (k_u ||u|| + beta) tanh(r / eps)."""

    kind = kernel.MRISE
