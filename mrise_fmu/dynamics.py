"""The quadrotor plant: eq. (1)-(2) of the letter, integrated by fixed-step RK4.

    m * Lambda_ddot = -K1 * Lambda_dot - [0, 0, m g] + G1(Gamma) * U1 + d_Lambda     (1)
    J * Gamma_ddot  = -K2 * Gamma_dot  + G2 * U2 + d_Gamma                            (2)

with G2 = diag(l, l, c) and the standard G1 (the printed y-component is a typo,
see docs/MODEL.md):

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
from math import cos, sin  # one lookup, not two, in the 30 calls per step

from .actuation import NO_STEP, RotorActuation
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
    ``actuation`` (optional, see mrise_fmu.actuation) turns the commands into
    the (U1, U2) of the rotors it models before each step; None is the
    letter's ideal actuation.
    """

    def __init__(self, params: QuadrotorParams, substeps: int = 1,
                 initial: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
                 actuation: RotorActuation | None = None) -> None:
        if int(substeps) != substeps or substeps < 1:
            raise ParameterError("substeps", f"must be an integer >= 1, got {substeps!r}")
        self.params = params
        self.substeps = int(substeps)
        self.initial = tuple(float(v) for v in initial)
        self.actuation = actuation
        J1, J2, J3 = params.J
        inv_m = 1.0 / params.m
        # Coefficients of eq. (1)-(2) divided through by m and J once, not per evaluation.
        self._damping = (params.K1[0] * inv_m, params.K1[1] * inv_m, params.K1[2] * inv_m,
                         params.K2[0] / J1, params.K2[1] / J2, params.K2[2] / J3)
        self._gains = (inv_m, params.g, params.l / J1, params.l / J2, params.c / J3,
                       1.0 / J1, 1.0 / J2, 1.0 / J3)
        self.reset()

    def reset(self) -> None:
        x0, y0, z0, psi0 = self.initial
        self.state = [x0, y0, z0, 0.0, 0.0, 0.0, 0.0, 0.0, psi0, 0.0, 0.0, 0.0]
        # Zero until the inputs are known: hold() gives the start value.
        self.accel: tuple[float, ...] = (0.0,) * 6
        self.time = 0.0
        if self.actuation is not None:
            self.actuation.reset()

    def hold(self, commands: Sequence[float], disturbance: Sequence[float]) -> None:
        """Set the acceleration outputs to eq. (1)-(2) at the current state for the
        inputs held from now on: the outputs at the start time, before the first step.
        With rotors, the thrusts they deliver now (their state) act, not the command."""
        if self.actuation is not None:
            commands = self.actuation.mix(self.actuation.thrust)
        _, _, _, vx, vy, vz, phi, th, psi, p, q, r = self.state
        self.accel = self._accelerations(vx, vy, vz, phi, th, psi, p, q, r,
                                         self._input_terms(commands, disturbance))

    def _input_terms(self, U: Sequence[float], d: Sequence[float]) -> tuple[float, ...]:
        """The terms of eq. (1)-(2) that depend on the inputs only, pre-divided by m and J:
        (U1/m, d_Lambda/m - g e3, G2 U2/J + d_Gamma/J). Constant while the inputs are held,
        so computed once per step, not once per RK4 stage."""
        inv_m, g, lJ1, lJ2, cJ3, iJ1, iJ2, iJ3 = self._gains
        return (U[0] * inv_m, d[0] * inv_m, d[1] * inv_m, d[2] * inv_m - g,
                lJ1 * U[1] + d[3] * iJ1, lJ2 * U[2] + d[4] * iJ2, cJ3 * U[3] + d[5] * iJ3)

    def _accelerations(self, vx: float, vy: float, vz: float, phi: float, theta: float,
                       psi: float, p: float, q: float, r: float, inputs: tuple[float, ...]
                       ) -> tuple[float, float, float, float, float, float]:
        """Linear and angular accelerations of eq. (1)-(2) (``derivatives``, pre-divided),
        with ``inputs`` from ``_input_terms``."""
        u1, fx, fy, fz, tp, tq, tr = inputs
        kx, ky, kz, kphi, ktheta, kpsi = self._damping
        cphi, sphi = cos(phi), sin(phi)
        cth, sth = cos(theta), sin(theta)
        cpsi, spsi = cos(psi), sin(psi)
        return (
            fx - kx * vx + (cpsi * sth * cphi + spsi * sphi) * u1,
            fy - ky * vy + (spsi * sth * cphi - cpsi * sphi) * u1,
            fz - kz * vz + cth * cphi * u1,
            tp - kphi * p,
            tq - ktheta * q,
            tr - kpsi * r,
        )

    def _rhs(self, s: Sequence[float], U: Sequence[float], d: Sequence[float]) -> list[float]:
        """d(state)/dt as a list (used by tests; ``step`` unrolls it)."""
        a = self._accelerations(s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11],
                                self._input_terms(U, d))
        return [s[3], s[4], s[5], a[0], a[1], a[2], s[9], s[10], s[11], a[3], a[4], a[5]]

    def step(self, h: float, commands: Sequence[float], disturbance: Sequence[float]) -> None:
        """Advance by ``h`` with ``commands`` (U1, U2_phi, U2_theta, U2_psi) and the
        disturbance (d_x .. d_psi) held; classical RK4, ``substeps`` sub-steps.

        Raises DomainError when the state becomes non-finite or |phi|, |theta| reach pi/2.
        """
        # RK4 unrolled on scalars: the kinematic half of the state (positions,
        # angles) has the velocities as derivatives, so only the accelerations
        # are evaluated per stage. This is the co-simulation's hot path.
        if self.actuation is not None:
            commands = self.actuation.apply(h, commands)
        acc, c = self._accelerations, self._input_terms(commands, disturbance)
        hs = h / self.substeps
        h2, h6 = 0.5 * hs, hs / 6.0
        x, y, z, vx, vy, vz, phi, th, psi, p, q, r = self.state
        for _ in range(self.substeps):
            a1 = acc(vx, vy, vz, phi, th, psi, p, q, r, c)
            vx2, vy2, vz2 = vx + h2 * a1[0], vy + h2 * a1[1], vz + h2 * a1[2]
            p2, q2, r2 = p + h2 * a1[3], q + h2 * a1[4], r + h2 * a1[5]
            a2 = acc(vx2, vy2, vz2, phi + h2 * p, th + h2 * q, psi + h2 * r, p2, q2, r2, c)
            vx3, vy3, vz3 = vx + h2 * a2[0], vy + h2 * a2[1], vz + h2 * a2[2]
            p3, q3, r3 = p + h2 * a2[3], q + h2 * a2[4], r + h2 * a2[5]
            a3 = acc(vx3, vy3, vz3, phi + h2 * p2, th + h2 * q2, psi + h2 * r2, p3, q3, r3, c)
            vx4, vy4, vz4 = vx + hs * a3[0], vy + hs * a3[1], vz + hs * a3[2]
            p4, q4, r4 = p + hs * a3[3], q + hs * a3[4], r + hs * a3[5]
            a4 = acc(vx4, vy4, vz4, phi + hs * p3, th + hs * q3, psi + hs * r3, p4, q4, r4, c)
            x += h6 * (vx + 2.0 * (vx2 + vx3) + vx4)
            y += h6 * (vy + 2.0 * (vy2 + vy3) + vy4)
            z += h6 * (vz + 2.0 * (vz2 + vz3) + vz4)
            phi += h6 * (p + 2.0 * (p2 + p3) + p4)
            th += h6 * (q + 2.0 * (q2 + q3) + q4)
            psi += h6 * (r + 2.0 * (r2 + r3) + r4)
            vx += h6 * (a1[0] + 2.0 * (a2[0] + a3[0]) + a4[0])
            vy += h6 * (a1[1] + 2.0 * (a2[1] + a3[1]) + a4[1])
            vz += h6 * (a1[2] + 2.0 * (a2[2] + a3[2]) + a4[2])
            p += h6 * (a1[3] + 2.0 * (a2[3] + a3[3]) + a4[3])
            q += h6 * (a1[4] + 2.0 * (a2[4] + a3[4]) + a4[4])
            r += h6 * (a1[5] + 2.0 * (a2[5] + a3[5]) + a4[5])
        s = [x, y, z, vx, vy, vz, phi, th, psi, p, q, r]
        self.time += h
        self.check_domain(s)
        self.state = s
        self.accel = acc(vx, vy, vz, phi, th, psi, p, q, r, c)  # the outputs at t + h

    def check_domain(self, s: Sequence[float]) -> None:
        # One sum instead of twelve tests: any NaN or inf makes it non-finite (and a
        # finite state so large that it overflows has diverged as well).
        if not math.isfinite(sum(s)):
            raise DomainError("plant state is not finite (diverged)", self.time)
        if abs(s[6]) >= HALF_PI or abs(s[7]) >= HALF_PI:
            raise DomainError(f"roll or pitch reached pi/2 (phi={s[6]:.4g}, theta={s[7]:.4g} rad):"
                              " the vehicle flipped (diverged)", self.time)

    def outputs(self) -> tuple[float, ...]:
        """Plant outputs in interface.PLANT_STATE order: x y z, v, a, angles, rates, ang. acc."""
        s, a = self.state, self.accel
        return (s[0], s[1], s[2], s[3], s[4], s[5], a[0], a[1], a[2],
                s[6], s[7], s[8], s[9], s[10], s[11], a[3], a[4], a[5])

    def actuation_outputs(self) -> tuple[float, ...]:
        """interface.ACTUATION: saturation flag of the last step and rotor thrusts T1..T4
        (zeros without a rotor model)."""
        return NO_STEP if self.actuation is None else self.actuation.outputs()

    def get_state(self) -> list[float]:
        rotors = [] if self.actuation is None else self.actuation.get_state()
        return [*self.state, *self.accel, self.time, *rotors]

    def set_state(self, values: Sequence[float]) -> None:
        values = [float(v) for v in values]
        n = N_STATE + 7 + (0 if self.actuation is None else 6)
        if len(values) != n:
            raise ValueError(f"plant state needs {n} values, got {len(values)}")
        self.state, self.accel, self.time = values[:12], tuple(values[12:18]), values[18]
        if self.actuation is not None:
            self.actuation.set_state(values[19:])
