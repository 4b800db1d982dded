"""The reference trajectories: X1d(t), psi_d(t), their rates and accelerations.

Each returns the 12 values of interface.REFERENCE (xd yd zd psid, their rates, their
accelerations) at t; ``w`` is the speed factor (f(t) becomes f(w t)). The models are
described, and registered as signals, in ``mrise_fmu.references``.
"""

from __future__ import annotations

import math


def helix(t: float, w: float, R: float, vz: float) -> tuple:
    """Eq. (46): [R sin t, R cos t, vz t, sin t] at w t."""
    s, c = math.sin(w * t), math.cos(w * t)
    Rw, vzw = R * w, vz * w  # the products R w ... evaluate left to right: same rounding
    Rww = -Rw * w
    return (R * s, R * c, vzw * t, s,
            Rw * c, -Rw * s, vzw, w * c,
            Rww * s, Rww * c, 0.0, -w * w * s)


def smooth_climb(t: float, rate: float, duration: float) -> tuple:
    """Height climbing to rate*duration with a cubic blend: (z, z_dot, z_ddot)."""
    H = rate * duration
    if t >= duration:
        return H, 0.0, 0.0
    tau = max(t / duration, 0.0)
    return (H * tau * tau * (3.0 - 2.0 * tau), 6.0 * H * tau * (1.0 - tau) / duration,
            6.0 * H * (1.0 - 2.0 * tau) / (duration * duration))


def figure_eight(t: float, w: float, R: float, climb_rate: float) -> tuple:
    """Lemniscate of Gerono; height rising to 2 climb_rate in 2/w s, yaw zero."""
    s, c = math.sin(w * t), math.cos(w * t)
    s2, c2 = math.sin(2 * w * t), math.cos(2 * w * t)
    z, vz, az = smooth_climb(w * t, climb_rate, 2.0)
    return (R * s, 0.5 * R * s2, z, 0.0,
            R * w * c, R * w * c2, w * vz, 0.0,
            -R * w * w * s, -2.0 * R * w * w * s2, w * w * az, 0.0)


def hover_to_point(t: float, w: float, xt: float, yt: float, zt: float) -> tuple:
    """A quintic rise from the origin to (xt, yt, zt) over 5/w s, then hover."""
    T = 5.0 / w
    tau = min(max(t / T, 0.0), 1.0)
    # Quintic 10 tau^3 - 15 tau^4 + 6 tau^5: zero velocity and acceleration at both ends.
    # Products, not powers: CPython and numba compute x**n differently.
    p = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    dp = 30.0 * tau * tau * ((1.0 - tau) * (1.0 - tau)) / T
    ddp = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (T * T)
    return (xt * p, yt * p, zt * p, 0.0,
            xt * dp, yt * dp, zt * dp, 0.0,
            xt * ddp, yt * ddp, zt * ddp, 0.0)


def ramp_in(r, t: float, T: float) -> tuple:
    """The reference r (12 values) blended in from rest at the origin over T s:
    sigma(t) r(t), sigma = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t/T, with the product rule's
    rates and accelerations (sigma, sigma_dot, sigma_ddot are 0 at t = 0: the reference
    starts where the letter's vehicle rests). From T on, r itself."""
    if t >= T:
        return r
    tau = max(t / T, 0.0)
    s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau)
    ds = 30.0 * tau * tau * ((1.0 - tau) * (1.0 - tau)) / T
    dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (T * T)
    return (s * r[0], s * r[1], s * r[2], s * r[3],
            s * r[4] + ds * r[0], s * r[5] + ds * r[1], s * r[6] + ds * r[2],
            s * r[7] + ds * r[3],
            s * r[8] + 2.0 * ds * r[4] + dds * r[0], s * r[9] + 2.0 * ds * r[5] + dds * r[1],
            s * r[10] + 2.0 * ds * r[6] + dds * r[2], s * r[11] + 2.0 * ds * r[7] + dds * r[3])


def with_ramp(r, t: float, ramp: float) -> tuple:
    """The reference r at t blended in over ``ramp`` s (``ramp_in``); ramp 0: r itself."""
    return ramp_in(r, t, ramp) if ramp > 0.0 else r
