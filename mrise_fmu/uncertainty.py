"""The uncertainty models: how a true plant differs from the nominal one (Section V and ours).

``letter``: the letter's Section V scales m, J, l, c, K1 and K2 by (1 + unc)
together (g unchanged). What that does and does not perturb: the attitude
dynamics of eq. (2) depend on the ratios l/J1, l/J2, c/J3 and K2/J, and the
translational damping on K1/m, all of which the common factor cancels, so the
inner (attitude) loop sees no parametric uncertainty at all; only the thrust
effectiveness 1/m, i.e. 1/(1 + unc) of the nominal, changes in the outer loop.

``independent``: each of the same 12 parameters drawn independently and
uniformly in nominal (1 +/- unc), so l/J, c/J3, K2/J and K1/m change too and the
inner loop is uncertain. Draw k of seed s depends on (s, k) only (numpy's
PCG64 seeded with [s, k]): the same draw whatever the number of draws, the same
normalised factors at every level, and the same plants for every controller
(common random numbers).
"""

from __future__ import annotations

import numpy as np

from .errors import ParameterError
from .params import QuadrotorParams

MODELS = ("letter", "independent")
# Every parameter of Table I but g, in QuadrotorParams' flat order.
UNCERTAIN_PARAMETERS = tuple(n for n in QuadrotorParams.FLAT_NAMES if n != "g")


def independent_factors(unc: float, seed: int, draw: int = 0) -> dict[str, float]:
    """Draw ``draw`` of ``seed``: one factor 1 + unc U(-1, 1) per uncertain parameter."""
    if seed < 0 or draw < 0:
        raise ParameterError("seed" if seed < 0 else "draw",
                             f"must be an integer >= 0, got {seed if seed < 0 else draw!r}")
    rng = np.random.default_rng([seed, draw])
    unit = rng.uniform(-1.0, 1.0, size=len(UNCERTAIN_PARAMETERS))
    return {name: 1.0 + unc * float(f) for name, f in zip(UNCERTAIN_PARAMETERS, unit)}


def true_plant(nominal: QuadrotorParams, unc: float, model: str = "letter",
               seed: int = 0, draw: int = 0) -> QuadrotorParams:
    """The true plant at uncertainty level ``unc`` under ``model``."""
    if model == "letter":
        return nominal.with_uncertainty(unc)
    if model == "independent":
        return nominal.scaled(independent_factors(unc, seed, draw))
    raise ParameterError("uncertainty", f"must be one of {', '.join(MODELS)}, got {model!r}")
