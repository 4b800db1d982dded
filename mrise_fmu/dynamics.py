"""The quadrotor plant: eq. (1)-(2) of the letter, integrated by fixed-step RK4.

    m * Lambda_ddot = -K1 * Lambda_dot - [0, 0, m g] + G1(Gamma) * U1 + d_Lambda     (1)
    J * Gamma_ddot  = -K2 * Gamma_dot  + G2 * U2 + d_Gamma                            (2)

with G2 = diag(l, l, c) and the standard G1 (the printed y-component is a typo,
see the README's "Reproducing the paper"):

    G1 = [c(psi)s(theta)c(phi) + s(psi)s(phi),
          s(psi)s(theta)c(phi) - c(psi)s(phi),
          c(theta)c(phi)]

State order: x y z vx vy vz phi theta psi phi_dot theta_dot psi_dot.
Everything is scalar float arithmetic: for a 12-state model it is several
times faster than small numpy arrays, and this is the co-simulation's hot path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .errors import DomainError, ParameterError
from .params import QuadrotorParams

HALF_PI = 0.5 * math.pi
N_STATE = 12


def derivatives(s: Sequence[float], U1: float, U2_phi: float, U2_theta: float, U2_psi: float,
                d: Sequence[float], p: QuadrotorParams) -> tuple[float, ...]:
    """Right-hand side of eq. (1)-(2): d(state)/dt for inputs held constant.

    Reference implementation in the letter's symbols; ``QuadrotorDynamics``
    evaluates the same expressions with precomputed coefficients.
    """
    x, y, z, vx, vy, vz, phi, theta, psi, p_, q_, r_ = s
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    G1 = (cpsi * sth * cphi + spsi * sphi, spsi * sth * cphi - cpsi * sphi, cth * cphi)
    k_x, k_y, k_z = p.K1
    k_phi, k_theta, k_psi = p.K2
    J1, J2, J3 = p.J
    ax = (-k_x * vx + G1[0] * U1 + d[0]) / p.m
    ay = (-k_y * vy + G1[1] * U1 + d[1]) / p.m
    az = (-k_z * vz - p.m * p.g + G1[2] * U1 + d[2]) / p.m
    phi_dd = (-k_phi * p_ + p.l * U2_phi + d[3]) / J1
    theta_dd = (-k_theta * q_ + p.l * U2_theta + d[4]) / J2
    psi_dd = (-k_psi * r_ + p.c * U2_psi + d[5]) / J3
    return (vx, vy, vz, ax, ay, az, p_, q_, r_, phi_dd, theta_dd, psi_dd)


class QuadrotorDynamics:
    """Plant state and a fixed-step RK4 integrator with inputs held over the step.

    ``params`` are the *true* plant parameters (nominal*(1+unc) in Section V).
    """

    def __init__(self, params: QuadrotorParams, substeps: int = 1,
                 initial: Sequence[float] = (0.0, 0.0, 0.0, 0.0)) -> None:
        if int(substeps) != substeps or substeps < 1:
            raise ParameterError("substeps", f"must be an integer >= 1, got {substeps!r}")
        self.params = params
        self.substeps = int(substeps)
        self.initial = tuple(float(v) for v in initial)
        J1, J2, J3 = params.J
        inv_m = 1.0 / params.m
        # Coefficients of eq. (1)-(2) divided through by m and J once, not per evaluation.
        self._lin = (inv_m, params.K1[0] * inv_m, params.K1[1] * inv_m, params.K1[2] * inv_m,
                     params.g)
        self._ang = (params.K2[0] / J1, params.K2[1] / J2, params.K2[2] / J3,
                     params.l / J1, params.l / J2, params.c / J3, 1.0 / J1, 1.0 / J2, 1.0 / J3)
        self.reset()

    def reset(self) -> None:
        x0, y0, z0, psi0 = self.initial
        self.state = [x0, y0, z0, 0.0, 0.0, 0.0, 0.0, 0.0, psi0, 0.0, 0.0, 0.0]
        # The letter starts from hover (u1 = 0): the acceleration output before the
        # first step is zero, not the free-fall value of an unpowered vehicle.
        self.accel = [0.0] * 6
        self.time = 0.0

    def _accelerations(self, s: Sequence[float], U: Sequence[float],
                       d: Sequence[float]) -> tuple[float, ...]:
        inv_m, kx, ky, kz, g = self._lin
        kphi, ktheta, kpsi, lJ1, lJ2, cJ3, iJ1, iJ2, iJ3 = self._ang
        U1 = U[0]
        phi, theta, psi = s[6], s[7], s[8]
        cphi, sphi = math.cos(phi), math.sin(phi)
        cth, sth = math.cos(theta), math.sin(theta)
        cpsi, spsi = math.cos(psi), math.sin(psi)
        return (
            -kx * s[3] + ((cpsi * sth * cphi + spsi * sphi) * U1 + d[0]) * inv_m,
            -ky * s[4] + ((spsi * sth * cphi - cpsi * sphi) * U1 + d[1]) * inv_m,
            -kz * s[5] + (cth * cphi * U1 + d[2]) * inv_m - g,
            -kphi * s[9] + lJ1 * U[1] + d[3] * iJ1,
            -ktheta * s[10] + lJ2 * U[2] + d[4] * iJ2,
            -kpsi * s[11] + cJ3 * U[3] + d[5] * iJ3,
        )

    def _rhs(self, s: Sequence[float], U: Sequence[float], d: Sequence[float]) -> list[float]:
        a = self._accelerations(s, U, d)
        return [s[3], s[4], s[5], a[0], a[1], a[2], s[9], s[10], s[11], a[3], a[4], a[5]]

    def step(self, h: float, commands: Sequence[float], disturbance: Sequence[float]) -> None:
        """Advance by ``h`` with ``commands`` (U1, U2_phi, U2_theta, U2_psi) and the
        disturbance (d_x .. d_psi) held; classical RK4, ``substeps`` sub-steps.

        Raises DomainError when the state becomes non-finite or |phi|, |theta| reach pi/2.
        """
        hs = h / self.substeps
        s = self.state
        rhs = self._rhs
        for _ in range(self.substeps):
            k1 = rhs(s, commands, disturbance)
            k2 = rhs([si + 0.5 * hs * ki for si, ki in zip(s, k1)], commands, disturbance)
            k3 = rhs([si + 0.5 * hs * ki for si, ki in zip(s, k2)], commands, disturbance)
            k4 = rhs([si + hs * ki for si, ki in zip(s, k3)], commands, disturbance)
            s = [si + hs / 6.0 * (a + 2.0 * b + 2.0 * c + e)
                 for si, a, b, c, e in zip(s, k1, k2, k3, k4)]
        self.time += h
        self.check_domain(s)
        self.state = s
        self.accel = list(self._accelerations(s, commands, disturbance))

    def check_domain(self, s: Sequence[float]) -> None:
        if not all(math.isfinite(v) for v in s):
            raise DomainError("plant state is not finite (diverged)", self.time)
        if abs(s[6]) >= HALF_PI or abs(s[7]) >= HALF_PI:
            raise DomainError(f"roll or pitch reached pi/2 (phi={s[6]:.4g}, theta={s[7]:.4g} rad):"
                              " the vehicle flipped (diverged)", self.time)

    def outputs(self) -> tuple[float, ...]:
        """Plant outputs in interface.PLANT_STATE order: x y z, v, a, angles, rates, ang. acc."""
        s, a = self.state, self.accel
        return (s[0], s[1], s[2], s[3], s[4], s[5], a[0], a[1], a[2],
                s[6], s[7], s[8], s[9], s[10], s[11], a[3], a[4], a[5])

    def get_state(self) -> list[float]:
        return [*self.state, *self.accel, self.time]

    def set_state(self, values: Sequence[float]) -> None:
        values = [float(v) for v in values]
        if len(values) != N_STATE + 7:
            raise ValueError(f"plant state needs {N_STATE + 7} values, got {len(values)}")
        self.state, self.accel, self.time = values[:12], values[12:18], values[18]
