"""The external disturbances d_Lambda (N), d_Gamma (N m): the six values of
interface.DISTURBANCES at t (models described, and registered as signals, in
``mrise_fmu.disturbances``)."""

from __future__ import annotations

import math


def sinusoid(t: float, i: float, t_on: float) -> tuple:
    """Section V: i [s(t), c(t), s(t)c(t)] and i [s(.5t), c(.5t), s(.5t)c(.5t)] from t_on on."""
    if t < t_on:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    s, c = math.sin(t), math.cos(t)
    sh, ch = math.sin(0.5 * t), math.cos(0.5 * t)
    return (i * s, i * c, i * s * c, i * sh, i * ch, i * sh * ch)


def step(t: float, i: float, t_on: float) -> tuple:
    """i [1, 1, 1] N and i [1, 1, 1] N m from t_on on."""
    if t < t_on:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return (i, i, i, i, i, i)


def none(t: float) -> tuple:
    """No disturbance."""
    return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
