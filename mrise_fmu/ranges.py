"""The valid values of a number: a range, and the ranges the ports and signals use."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Range:
    """The valid values of a number: finite, between ``min`` and ``max`` (None: unbounded).

    FMI 2.0's ``min``/``max`` are closed bounds; an open end (``> 0``) is written
    as the closed one and also stated in the port's description.
    """

    min: float | None = None
    max: float | None = None
    min_open: bool = False
    max_open: bool = False

    def admits(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        if self.min is not None and (value <= self.min if self.min_open else value < self.min):
            return False
        return self.max is None or (value < self.max if self.max_open else value <= self.max)

    def __str__(self) -> str:
        if self.min is not None and self.max is not None:
            return (f"in {'(' if self.min_open else '['}{self.min:g}, "
                    f"{self.max:g}{')' if self.max_open else ']'}")
        if self.min is not None:
            return f"{'>' if self.min_open else '>='} {self.min:g}"
        if self.max is not None:
            return f"{'<' if self.max_open else '<='} {self.max:g}"
        return "finite"

    def rule_broken(self, value: object, integer: bool = False) -> str | None:
        """Why ``value`` is not a number of this range (an integer if ``integer``), as the
        core's ParameterError states it, or None."""
        try:
            number = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            number = None
        if number is None or isinstance(value, (str, bytes)):
            return f"takes a number, got {value!r}"
        if integer and math.isfinite(number) and int(number) != number:
            return f"must be an integer, got {value!r}"
        if not self.admits(number):
            kind = "an integer" if integer else "a finite number"
            rule = "" if self == ANY else f" {self}"
            return f"must be {kind}{rule}, got {value!r}"
        return None


ANY = Range()
POSITIVE = Range(0.0, min_open=True)
NONNEGATIVE = Range(0.0)
FRACTION = Range(0.0, 1.0, max_open=True)  # unc: a relative change below 100 %
AT_LEAST_ONE = Range(1.0)
