"""The traditional RISE baseline (Xian, Dawson, de Queiroz, Chen, IEEE TAC 2004).

In the letter's sign convention (e = actual - desired) the law is

    u_dot = -(k_s + 1) r - beta sgn(e2),     e2 = e1_dot + alpha_a e1

with sgn replaced by tanh(s / eps). Its robust term needs no acceleration, and
its linear term is the same as MRISE's and integrated the same exact way (see
``sampled_law``), so RISE needs no acceleration at all. The same gains as MRISE
are used; k_u does not appear.
"""

from __future__ import annotations

from ..kernels import law as kernel
from .sampled_law import SampledRiseLaw


class RiseLaw(SampledRiseLaw):
    """The RISE law for one loop: rho = beta tanh(e2 / eps)."""

    kind = kernel.RISE
