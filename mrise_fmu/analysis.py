"""Gain analysis: linearised closed-loop poles and the letter's gain conditions (33)-(35).

Linearisation. Each loop acts on a double integrator (e_ddot = u plus terms the
laws treat as disturbances; damping K1, K2 is negligible here), tanh(s/eps)
has slope 1/eps at zero and ||u|| is small near hover, so with K = k_s + 1 and
B = beta/eps:

- MRISE (16), (31):  u_dot = -(K + B) r,  r = e_ddot + (a+b) e_dot + a b e
      s^3 + (K+B) s^2 + (K+B)(a+b) s + (K+B) a b = 0
- RISE:  u_dot = -K r - B e2,  e2 = e_dot + a e
      s^3 + K s^2 + (K(a+b) + B) s + (K a b + B a) = 0

(with (a, b) = (alpha1, alpha2) outside, (alpha3, alpha4) inside). Setting B = 0
leaves the tanh slope out (docs/RESULTS.md gives both). The command filter and the sampling are
left out; the inner loop must be clearly faster than the outer loop for the
cascade to behave as designed.

Gain conditions. (33)-(34) need the bounding function rho, which the letter
does not give: we report eta = min(alpha_a - 1/2, alpha_b - 1/2, 1) and the
largest rho that (33)-(34) would admit, sqrt(4 eta k_s). (35) needs
zeta_N1d >= ||N1d|| = ||d2_dot - X1d_ddot|| (14) and zeta_N2d >= ||N2d|| =
||d4_dot - X3d_ddot|| (26); we evaluate them for the letter's scenario (helix,
disturbance of magnitude i, true parameters) by sampling the signals, with
X3d_ddot taken from psi_d only (phi_d, theta_d depend on the closed loop).
epsilon_1, epsilon_2 are only bounded by 1 in (15), (25): k_u >= 1 satisfies
them for any admissible bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .controllers import Gains
from .disturbances import make_disturbance
from .params import QuadrotorParams
from .references import make_reference

LIGHT_DAMPING = 0.3  # below this a loop counts as lightly damped
SEPARATION = 3.0  # the inner loop's slowest decay rate / the outer loop's


@dataclass(frozen=True)
class LoopPoles:
    loop: str  # "outer" or "inner"
    law: str  # "mrise" or "rise"
    poles: tuple[complex, ...]

    @property
    def damping(self) -> float:
        """Smallest damping ratio -Re(p)/|p| of the poles."""
        return min(-p.real / abs(p) for p in self.poles)

    @property
    def slowest_rate(self) -> float:
        """Smallest decay rate -Re(p) [1/s]."""
        return min(-p.real for p in self.poles)

    @property
    def stable(self) -> bool:
        return all(p.real < 0 for p in self.poles)


def characteristic_polynomial(law: str, k_s: float, beta: float, a: float, b: float,
                              eps: float) -> tuple[float, float, float, float]:
    K, B = k_s + 1.0, beta / eps
    if law == "mrise":
        return (1.0, K + B, (K + B) * (a + b), (K + B) * a * b)
    if law == "rise":
        return (1.0, K, K * (a + b) + B, K * a * b + B * a)
    raise ValueError(f"unknown law {law!r}")


def loop_poles(gains: Gains, law: str) -> tuple[LoopPoles, LoopPoles]:
    g = gains
    outer = characteristic_polynomial(law, g.k_s1, g.beta1, g.alpha1, g.alpha2, g.eps)
    inner = characteristic_polynomial(law, g.k_s2, g.beta2, g.alpha3, g.alpha4, g.eps)
    return (LoopPoles("outer", law, tuple(sorted(np.roots(outer), key=lambda p: p.real))),
            LoopPoles("inner", law, tuple(sorted(np.roots(inner), key=lambda p: p.real))))


def warnings_for(outer: LoopPoles, inner: LoopPoles) -> list[str]:
    """Plain-language warnings about a pair of loops."""
    out = []
    for loop in (outer, inner):
        if not loop.stable:
            out.append(f"{loop.law} {loop.loop} loop is unstable when linearised")
        elif loop.damping < LIGHT_DAMPING:
            out.append(f"{loop.law} {loop.loop} loop is lightly damped "
                       f"(damping {loop.damping:.2f} < {LIGHT_DAMPING})")
    if inner.slowest_rate < SEPARATION * outer.slowest_rate:
        out.append(f"{inner.law} inner loop is not clearly faster than the outer loop "
                   f"(slowest decay {inner.slowest_rate:.2f} vs {outer.slowest_rate:.2f} 1/s, "
                   f"want a ratio >= {SEPARATION:g})")
    return out


@dataclass(frozen=True)
class GainConditions:
    eta1: float
    eta2: float
    rho1_max: float  # largest rho admitted by (33)
    rho2_max: float  # largest rho admitted by (34)
    zeta_N1d: float  # max ||N1d|| over the scenario (14)
    zeta_N2d: float  # max ||N2d|| over the scenario (26)
    beta1_ok: bool  # (35): beta1 >= zeta_N1d
    beta2_ok: bool  # (35): beta2 >= zeta_N2d
    k_u_ok: bool  # (35) for any admissible epsilon < 1


def gain_conditions(gains: Gains, magnitude: float = 10.0, unc: float = 0.2,
                    stop_time: float = 50.0, speed: float = 1.0) -> GainConditions:
    """Evaluate (33)-(35) for the letter's helix and sinusoidal disturbance."""
    g = gains
    eta1 = min(g.alpha1 - 0.5, g.alpha2 - 0.5, 1.0)
    eta2 = min(g.alpha3 - 0.5, g.alpha4 - 0.5, 1.0)
    true = QuadrotorParams().with_uncertainty(unc)
    ref = make_reference("helix", speed)
    dist = make_disturbance("sinusoid", magnitude, t_on=0.0)
    times = np.linspace(0.0, stop_time, int(stop_time * 200) + 1)
    dt = 1e-6
    N1, N2 = [], []
    for t in times:
        d0, d1 = np.array(dist.evaluate(t)), np.array(dist.evaluate(t + dt))
        d_dot = (d1 - d0) / dt
        r = ref.evaluate(t)
        # d2 = (d_Lambda - K1_delta Lambda_dot)/m: the velocity part is second order
        # in tracking error and small; the external part dominates.
        N1.append(np.linalg.norm(d_dot[:3] / true.m - np.array(r[8:11])))
        N2.append(np.linalg.norm(d_dot[3:] / np.array(true.J) - np.array([0.0, 0.0, r[11]])))
    zeta1, zeta2 = float(max(N1)), float(max(N2))
    return GainConditions(
        eta1, eta2,
        math.sqrt(4 * eta1 * g.k_s1) if eta1 > 0 else 0.0,
        math.sqrt(4 * eta2 * g.k_s2) if eta2 > 0 else 0.0,
        zeta1, zeta2, g.beta1 >= zeta1, g.beta2 >= zeta2, min(g.k_u1, g.k_u2) >= 1.0)
