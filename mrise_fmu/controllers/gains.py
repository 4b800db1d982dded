"""Control gains named as in the letter, and the two presets.

``paper`` is exactly Section V's set. ``tuned`` is our set for the same
scenario (see docs/RESULTS.md and ``mrise gains``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields, replace

from ..errors import ParameterError
from ..params import check_gain_fields


@dataclass(frozen=True)
class Gains:
    """Gains of eq. (11), (16) (outer loop) and (22), (31) (inner loop).

    ``eps`` is the width of tanh(s/eps), the smooth sgn of Section V (eps = 1
    reproduces the letter); ``omega_f`` [rad/s] is the natural frequency of
    the critically damped command filter giving phi_d, theta_d derivatives.
    """

    k_u1: float = 0.01
    k_s1: float = 2.0
    beta1: float = 0.5
    alpha1: float = 5.0
    alpha2: float = 2.5
    k_u2: float = 0.01
    k_s2: float = 5.0
    beta2: float = 2.0
    alpha3: float = 10.0
    alpha4: float = 9.0
    eps: float = 1.0
    omega_f: float = 40.0

    # k_u and beta may be zero (that switches a robust term off); the rest must be > 0.
    _MAY_BE_ZERO = ("k_u1", "beta1", "k_u2", "beta2")

    def __post_init__(self) -> None:
        check_gain_fields(self, self._MAY_BE_ZERO)

    @classmethod
    def preset(cls, name: str) -> Gains:
        try:
            return PRESETS[name]
        except KeyError:
            raise ParameterError("preset", f"must be one of {', '.join(PRESETS)}, "
                                 f"got {name!r}") from None

    @classmethod
    def from_mapping(cls, values: Mapping[str, float], base: Gains | None = None) -> Gains:
        names = {f.name for f in fields(cls)}
        unknown = set(values) - names
        if unknown:
            raise ParameterError(sorted(unknown)[0], "is not a gain")
        return replace(base or PRESETS["tuned"], **values)

    def to_mapping(self) -> dict[str, float]:
        return asdict(self)


PAPER = Gains()

# Only the two k_s change; chosen by pole placement (``mrise gains``: both loops
# damped >= 0.3, the inner loop's slowest pole several times faster than the
# outer loop's) and confirmed over the letter's whole grid by
# scripts/check_preset.py (140 of 140 runs track, MRISE and RISE alike).
TUNED = replace(PAPER, k_s1=5.0, k_s2=50.0)

PRESETS: dict[str, Gains] = {"paper": PAPER, "tuned": TUNED}
