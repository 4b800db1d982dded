"""The cascaded position/attitude structure shared by MRISE and RISE (Section III).

Outer loop (III-A): position errors e1 (10) -> law -> virtual acceleration u1 (7).
Eq. (19)-(21): u1 and psi_d -> thrust U1 and desired phi_d, theta_d, passed
through a command filter for their derivatives.
Inner loop (III-B): attitude errors e3 (18) -> law -> angular acceleration u2;
torques from the nominal parameters, U2 = G2_nom^-1 J_nom u2 (eq. 8).

Sampled-data contract: ``update(t, h, measurement, reference)`` reads the plant
outputs and the reference at t and returns the command to hold over [t, t+h].
The laws' states are u(t), integrated up to t from the samples at t and at the
previous call (``sampled_law``); the command filter then advances to t + h with
its input held. Every acceleration the laws read is the one just before t: the
plant's (produced by the command held over the step that ends at t), the
reference's (continuous) and the command filter's (``CommandFilter.accel``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from ..params import QuadrotorParams
from .attitude import desired_attitude
from .command_filter import CommandFilter
from .gains import Gains

# Smallest vertical specific thrust u1z + g, as a fraction of g: keeps U1 > 0
# and eq. (20) well defined (a quadrotor cannot pull down).
MIN_LIFT_FRACTION = 0.1


class Law(Protocol):
    def reset(self) -> None: ...

    def command(self, e: Sequence[float], e_dot: Sequence[float], e_ddot: Sequence[float],
                h: float) -> list[float]: ...

    def get_state(self) -> list[float]: ...

    def set_state(self, values: Sequence[float]) -> None: ...


LawFactory = type  # a class with MriseLaw's constructor signature


class CascadeController:
    """Position loop, desired attitude extraction and attitude loop, for one law."""

    def __init__(self, law: LawFactory, gains: Gains, nominal: QuadrotorParams) -> None:
        self.gains, self.nominal = gains, nominal
        g = gains
        self.outer: Law = law(g.k_u1, g.k_s1, g.beta1, g.alpha1, g.alpha2, g.eps,
                              z_floor=(MIN_LIFT_FRACTION - 1.0) * nominal.g)
        self.inner: Law = law(g.k_u2, g.k_s2, g.beta2, g.alpha3, g.alpha4, g.eps)
        self.filters = (CommandFilter(g.omega_f), CommandFilter(g.omega_f))
        J1, J2, J3 = nominal.J
        self._torque = (J1 / nominal.l, J2 / nominal.l, J3 / nominal.c)
        self.t_prev = 0.0

    def reset(self) -> None:
        self.outer.reset()
        self.inner.reset()
        for f in self.filters:
            f.reset()
        self.t_prev = 0.0

    def initial_output(self) -> tuple[float, ...]:
        """Outputs before the first update: the hover command (U1 = m g, no torque)."""
        return (self.nominal.m * self.nominal.g, 0.0, 0.0, 0.0,
                0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)

    def update(self, t: float, h: float, measurement: Sequence[float],
               reference: Sequence[float]) -> tuple[float, ...]:
        """Commands (U1, U2_phi, U2_theta, U2_psi) and diagnostics (phi_d, theta_d,
        phi_d_dot, theta_d_dot, u1_x, u1_y, u1_z), interface order."""
        (x, y, z, vx, vy, vz, ax, ay, az, phi, theta, psi,
         phi_dot, theta_dot, psi_dot, phi_dd, theta_dd, psi_dd) = measurement
        (xd, yd, zd, psid, xd_dot, yd_dot, zd_dot, psid_dot,
         xd_dd, yd_dd, zd_dd, psid_dd) = reference

        elapsed = t - self.t_prev  # since the previous sample; unused on the first call
        self.t_prev = t
        u1 = self.outer.command((x - xd, y - yd, z - zd),
                                (vx - xd_dot, vy - yd_dot, vz - zd_dot),
                                (ax - xd_dd, ay - yd_dd, az - zd_dd), elapsed)
        U1, phi_c, theta_c = desired_attitude(u1[0], u1[1], u1[2], psid,
                                              self.nominal.m, self.nominal.g)

        f_phi, f_theta = self.filters
        if not f_phi.started:  # start on the first command: no start-up transient
            f_phi.start(phi_c)
            f_theta.start(theta_c)
        phi_d, theta_d = f_phi.value, f_theta.value
        phi_d_dot, theta_d_dot = f_phi.rate, f_theta.rate
        u2 = self.inner.command(
            (phi - phi_d, theta - theta_d, psi - psid),
            (phi_dot - phi_d_dot, theta_dot - theta_d_dot, psi_dot - psid_dot),
            (phi_dd - f_phi.accel(), theta_dd - f_theta.accel(), psi_dd - psid_dd),
            elapsed)
        f_phi.advance(phi_c, h)
        f_theta.advance(theta_c, h)

        kt = self._torque
        return (U1, kt[0] * u2[0], kt[1] * u2[1], kt[2] * u2[2],
                phi_d, theta_d, phi_d_dot, theta_d_dot, u1[0], u1[1], u1[2])

    def get_state(self) -> list[float]:
        return [*self.outer.get_state(), *self.inner.get_state(),
                *self.filters[0].get_state(), *self.filters[1].get_state(), self.t_prev]

    def set_state(self, values: Sequence[float]) -> None:
        values = list(values)
        n_outer = len(self.outer.get_state())
        n_inner = len(self.inner.get_state())
        self.outer.set_state(values[:n_outer])
        self.inner.set_state(values[n_outer:n_outer + n_inner])
        rest = values[n_outer + n_inner:]
        n_filter = len(self.filters[0].get_state())
        self.filters[0].set_state(rest[0:n_filter])
        self.filters[1].set_state(rest[n_filter:2 * n_filter])
        self.t_prev = float(rest[2 * n_filter])
