"""Exceptions that name what is wrong."""

from __future__ import annotations


class ParameterError(ValueError):
    """An invalid parameter; ``name`` is the offending parameter."""

    def __init__(self, name: str, message: str) -> None:
        super().__init__(f"invalid parameter {name!r}: {message}")
        self.name = name
        self.reason = message  # the rule, without the parameter's name


class DomainError(RuntimeError):
    """The plant state left the model's domain (non-finite, or roll/pitch at +/- pi/2)."""

    def __init__(self, message: str, time: float | None = None) -> None:
        super().__init__(message if time is None else f"t = {time:.6g} s: {message}")
        self.time = time
