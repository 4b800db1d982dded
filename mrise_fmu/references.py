"""Reference trajectories X1d(t), psi_d(t) with first and second derivatives.

Each reference is stateless: ``evaluate(t)`` returns the 12 values of
interface.REFERENCE (xd yd zd psid, their rates, their accelerations).
``speed`` scales time (the letter's "trajectories of varying speeds"):
a reference f(t) becomes f(speed*t), so velocities scale by speed and
accelerations by speed**2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ParameterError
from .params import require_positive

Sample = tuple[float, ...]


@dataclass(frozen=True)
class Helix:
    """Eq. (46): [4 sin t, 4 cos t, t, sin t] with radius 4 m and climb rate 1 m/s."""

    speed: float = 1.0
    radius: float = 4.0
    climb_rate: float = 1.0

    def evaluate(self, t: float) -> Sample:
        w, R, vz = self.speed, self.radius, self.climb_rate
        s, c = math.sin(w * t), math.cos(w * t)
        return (R * s, R * c, vz * w * t, s,
                R * w * c, -R * w * s, vz * w, w * c,
                -R * w * w * s, -R * w * w * c, 0.0, -w * w * s)


@dataclass(frozen=True)
class FigureEight:
    """Lemniscate of Gerono in the horizontal plane; the height rises smoothly to
    2 * climb_rate in 2/speed s and is then held; yaw held at zero."""

    speed: float = 1.0
    radius: float = 4.0
    climb_rate: float = 1.0

    def evaluate(self, t: float) -> Sample:
        w, R = self.speed, self.radius
        s, c = math.sin(w * t), math.cos(w * t)
        s2, c2 = math.sin(2 * w * t), math.cos(2 * w * t)
        z, (vz, az) = _smooth_climb(w * t, self.climb_rate, 2.0)
        return (R * s, 0.5 * R * s2, z, 0.0,
                R * w * c, R * w * c2, w * vz, 0.0,
                -R * w * w * s, -2.0 * R * w * w * s2, w * w * az, 0.0)


@dataclass(frozen=True)
class HoverToPoint:
    """A quintic rise from the origin to ``target`` over 5/speed s, then hover."""

    speed: float = 1.0
    target: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def evaluate(self, t: float) -> Sample:
        T = 5.0 / self.speed
        tau = min(max(t / T, 0.0), 1.0)
        # Quintic 10 tau^3 - 15 tau^4 + 6 tau^5: zero velocity and acceleration at both ends.
        p = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        dp = 30.0 * tau * tau * (1.0 - tau) ** 2 / T
        ddp = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (T * T)
        xt, yt, zt = self.target
        return (xt * p, yt * p, zt * p, 0.0,
                xt * dp, yt * dp, zt * dp, 0.0,
                xt * ddp, yt * ddp, zt * ddp, 0.0)


def _smooth_climb(t: float, rate: float, duration: float) -> tuple[float, tuple[float, float]]:
    """Height climbing to rate*duration with a cubic blend; returns z and (z_dot, z_ddot)."""
    H = rate * duration
    if t >= duration:
        return H, (0.0, 0.0)
    tau = max(t / duration, 0.0)
    z = H * tau * tau * (3.0 - 2.0 * tau)
    return z, (6.0 * H * tau * (1.0 - tau) / duration,
               6.0 * H * (1.0 - 2.0 * tau) / duration ** 2)


TRAJECTORIES = ("helix", "figure8", "hover")


def make_reference(trajectory: str = "helix", speed: float = 1.0, radius: float = 4.0,
                   climb_rate: float = 1.0,
                   target: tuple[float, float, float] = (1.0, 1.0, 1.0)):
    """Build a reference by name (interface.TRAJECTORY_PARAMETERS)."""
    speed = require_positive("speed", speed)
    radius = require_positive("radius", radius)
    climb_rate = float(climb_rate)
    if not math.isfinite(climb_rate):
        raise ParameterError("climb_rate", f"must be finite, got {climb_rate!r}")
    if not all(math.isfinite(float(v)) for v in target):
        raise ParameterError("target", f"must be finite, got {target!r}")
    if trajectory == "helix":
        return Helix(speed, radius, climb_rate)
    if trajectory == "figure8":
        return FigureEight(speed, radius, climb_rate)
    if trajectory == "hover":
        return HoverToPoint(speed, tuple(float(v) for v in target))
    raise ParameterError("trajectory", f"must be one of {', '.join(TRAJECTORIES)}, "
                         f"got {trajectory!r}")
