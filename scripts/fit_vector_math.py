"""Fit the polynomials of the batch engine's asin and atan2 (``mrise_fmu.compiled.vector_math``).

Each is f(z) = (g(sqrt z) / sqrt z - 1) / z on z = x**2, the polynomial P of

    asin x = x + x z P(z),  z in [0, 1/4]  (x up to 1/2; beyond, asin's half-angle form)
    atan t = t + t z P(z),  z in [0, tan(pi/8)**2]  (after atan2's half-angle step)

interpolated at the Chebyshev nodes of its interval in 60-digit arithmetic (mpmath), at the
degree where the interpolant's relative error is below 1e-17, its coefficients rounded to
the nearest double. Prints the two tuples as vector_math has them, and with --check exits 1
unless they are vector_math's.

    .venv/bin/python scripts/fit_vector_math.py [--check]
"""

from __future__ import annotations

import argparse
import sys

import mpmath as mp

mp.mp.dps = 60
DEGREES = {"_ASIN": 12, "_ATAN": 10}


def _asin_ratio(z):
    return mp.mpf(1) / 6 if z == 0 else (mp.asin(mp.sqrt(z)) / mp.sqrt(z) - 1) / z


def _atan_ratio(z):
    return -mp.mpf(1) / 3 if z == 0 else (mp.atan(mp.sqrt(z)) / mp.sqrt(z) - 1) / z


FITS = {"_ASIN": (_asin_ratio, mp.mpf(1) / 4), "_ATAN": (_atan_ratio, mp.tan(mp.pi / 8) ** 2)}


def chebyshev_fit(f, a, b, degree: int) -> tuple[float, ...]:
    """The monomial coefficients of f's interpolant at degree + 1 Chebyshev nodes of [a, b],
    each rounded to a double."""
    n = degree + 1
    nodes = [(a + b) / 2 + (b - a) / 2 * mp.cos(mp.pi * (2 * k + 1) / (2 * n)) for k in range(n)]
    vandermonde = mp.matrix([[x ** j for j in range(n)] for x in nodes])
    values = mp.matrix([f(x) for x in nodes])
    return tuple(float(c) for c in mp.lu_solve(vandermonde, values))


def fitted() -> dict[str, tuple[float, ...]]:
    return {name: chebyshev_fit(f, mp.mpf(0), end, DEGREES[name])
            for name, (f, end) in FITS.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true",
                    help="exit 1 unless the fitted coefficients are vector_math's")
    args = ap.parse_args()
    coefficients = fitted()
    for name, values in coefficients.items():
        print(f"{name} = {values!r}")
    if args.check:
        from mrise_fmu.compiled import vector_math

        differ = [name for name, values in coefficients.items()
                  if getattr(vector_math, name) != values]
        if differ:
            print(f"not vector_math's: {', '.join(differ)}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
