"""The math of the batch engine's lanes: sine, cosine, tanh, asin and atan2 as arithmetic
that vectorises.

The batch engine (``compiled.batch``) advances many draws side by side, one draw per lane
of a loop that LLVM vectorises 4 doubles wide (AVX2), or 8 (AVX-512 on AMD's Zen 4 and 5:
:func:`target`). A call to a math library's function
in that loop would be one scalar call per lane, and each call makes the loop save its
vector registers to the stack and load them back; so none of these is a call, and each
is written without a branch a vectorised loop cannot turn into a select:

| function | how | accuracy (against glibc's, tests) |
| --- | --- | --- |
| ``sincos`` | fdlibm's reduction by pi/2 and its kernels on [-pi/4, pi/4] | 1 ulp |
| ``sincos_small`` | Taylor's polynomials, abs(x) <= SMALL_ANGLE, no reduction | 1 ulp |
| ``tanh`` | e / (e + 2) of an expm1 (k ln 2 + r, a polynomial in r) | 4 ulp |
| ``asin`` | x + x z P(z), z = x**2 up to 0.5; pi/2 - 2 asin(sqrt((1 - x) / 2)) beyond | 2 ulp |
| ``atan2`` | the octant by selects; atan t = 2 atan(t / (1 + sqrt(1 + t**2))) | 3 ulp |

LLVM shares the arithmetic of a ``sin(x)`` and a ``cos(x)`` of the same x. asin's and
atan's polynomials are ``scripts/fit_vector_math.py``'s (Chebyshev interpolation in 60-digit
arithmetic, at the degree where the fit's relative error is below 1e-17). glibc's scalar
functions are nearly correctly rounded, so the batch engine's draws agree with the
compiled engine's to round-off, not to the bit. No library is needed beyond numba: the
compiled engine, which must give the FMUs' numbers bit for bit, keeps calling glibc's.

:func:`problem` says in one line why the batch engine's loops cannot run here as tested
(not x86-64 with AVX2 and FMA), None when they can. Importing this module imports numba.
"""

from __future__ import annotations

import math
import platform
import types
from functools import cache

import llvmlite.binding as ll
import numpy as np
from llvmlite import ir
from numba import types as nbtypes
from numba.extending import intrinsic, register_jitable

INLINE = ("sin", "cos", "tanh", "asin", "atan2")  # the math functions replaced here


@cache
def problem() -> str | None:
    """Why the batch engine's vector loops cannot run here as tested (one line), or None."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return (f"the batch engine's loops are built and tested for x86-64 with AVX2, "
                f"not {platform.machine()}")
    features = ll.get_host_cpu_features()
    missing = [f for f in ("avx2", "fma") if not features.get(f, False)]
    if missing:
        return (f"this processor ({ll.get_host_cpu_name()}) has no {' or '.join(missing)}, "
                "which the batch engine's 4-wide loops need")
    return None


def target() -> dict[str, str | int]:
    """What numba compiles for here: LLVM's name of this processor, its widest vectors
    (``"AVX-512"``, ``"AVX2"`` or ``"none"``) and how many doubles they hold. The batch
    engine's speed follows it, and a model name can hide it: a virtual machine's "AMD EPYC"
    is a Zen 2 (AVX2) or a Zen 5 (AVX-512). LLVM picks the loops' width from the processor's
    tuning: 8 doubles on Zen 4 and 5, 4 on Intel's AVX-512 parts (which it tunes for 256-bit
    vectors) and with AVX2."""
    features = ll.get_host_cpu_features()
    widest, doubles = ("AVX-512", 8) if features.get("avx512f", False) else (
        ("AVX2", 4) if features.get("avx2", False) else ("none", 1))
    return {"cpu": ll.get_host_cpu_name(), "vectors": widest, "doubles": doubles}


# sincos: fdlibm's reduction by pi/2 in three parts (exact products up to |x| ~ 1.6e6,
# beyond which the angles of a live draw never go) and its kernels on [-pi/4, pi/4].
_INV_PIO2 = 6.36619772367581382433e-01
_TO_INT = 1.5 / 2.220446049250313e-16  # adding and subtracting it rounds to an integer
_PIO2_1, _PIO2_2, _PIO2_2T = (1.57079632673412561417e+00, 6.07710050630396597660e-11,
                              2.02226624879595063154e-21)
_S = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
      2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_C = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
      -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)


@register_jitable(forceinline=True)
def sincos(x: float) -> tuple:
    """(sin x, cos x) within 1 ulp of glibc's (tests), NaN for inf and NaN; no branch a
    vectorised loop cannot turn into a select."""
    n = (x * _INV_PIO2 + _TO_INT) - _TO_INT  # the nearest multiple of pi/2
    t = x - n * _PIO2_1
    w = n * _PIO2_2
    r = t - w
    w = n * _PIO2_2T - ((t - r) - w)
    y0 = r - w  # x - n pi/2 = y0 + y1
    y1 = (r - y0) - w
    z = y0 * y0
    zz = z * z
    rs = _S[1] + z * (_S[2] + z * _S[3]) + z * zz * (_S[4] + z * _S[5])
    v = z * y0
    s = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * _S[0])
    rc = z * (_C[0] + z * (_C[1] + z * _C[2])) + zz * zz * (_C[3] + z * (_C[4] + z * _C[5]))
    hz = 0.5 * z
    wc = 1.0 - hz
    c = wc + (((1.0 - wc) - hz) + (z * rc - y0 * y1))
    q = n - 4.0 * np.floor(n * 0.25)  # the quadrant, 0..3
    odd = (q == 1.0) | (q == 3.0)
    a = c if odd else s
    b = s if odd else c
    return (-a if q >= 2.0 else a), (-b if (q == 1.0) | (q == 2.0) else b)


SMALL_ANGLE = 0.1  # rad: sincos_small's range (a sub-step's turn, |rate| h / substeps)
# Taylor's coefficients to x**9 (sine) and x**8 (cosine): the terms left out are below 0.2
# ulp for |x| <= SMALL_ANGLE; fewer operations than fdlibm's kernels, which serve pi/4.
_SIN_SMALL = tuple((-1.0) ** k / math.factorial(2 * k + 1) for k in range(1, 5))
_COS_SMALL = tuple((-1.0) ** k / math.factorial(2 * k) for k in range(2, 5))


@register_jitable(forceinline=True)
def sincos_small(x: float) -> tuple:
    """(sin x, cos x) for |x| <= SMALL_ANGLE without a reduction, within 1 ulp of glibc's
    there (tests); beyond, the error grows as x**10 / 10! (the cosine's first term left
    out: 2.7e-10 at 0.5 rad). For the small angle of a rotation (``compiled.vector_plant``)."""
    z = x * x
    a, b = _SIN_SMALL, _COS_SMALL
    s = x + x * z * (a[0] + z * (a[1] + z * (a[2] + z * a[3])))
    return s, (1.0 - 0.5 * z) + z * z * (b[0] + z * (b[1] + z * b[2]))


@intrinsic
def _two_to(typingctx, shifted):
    """2**k from ``shifted`` = k + _TO_INT (k an integer in [-1022, 1023]), whose low bits
    hold k: k + 1023 shifted into the exponent field. Integer vector arithmetic, no
    conversion (AVX2 has no 4-wide double to int64)."""
    if not isinstance(shifted, nbtypes.Float):
        return None

    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        bits = builder.bitcast(args[0], i64)
        bits = builder.shl(builder.add(bits, ir.Constant(i64, 1023)), ir.Constant(i64, 52))
        return builder.bitcast(bits, ir.DoubleType())

    return nbtypes.float64(nbtypes.float64), codegen


# tanh: expm1 on the reduced argument (Taylor to r**14: < 1e-19 relative on |r| <= ln 2 / 2).
_INV_LN2 = 1.44269504088896338700e+00
_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10
_EXPM1 = tuple(1.0 / math.factorial(n) for n in range(2, 15))
_TANH_ONE = 22.0  # tanh rounds to 1 beyond 19.1; the clamp keeps 2**k finite


@register_jitable(forceinline=True)
def _estrin13(c, x: float) -> float:
    """c[0] + c[1] x + ... + c[12] x**12 by Estrin's scheme: 5 dependent steps instead of
    Horner's 12."""
    x2 = x * x
    x4 = x2 * x2
    return (((c[0] + x * c[1]) + x2 * (c[2] + x * c[3]))
            + x4 * ((c[4] + x * c[5]) + x2 * (c[6] + x * c[7]))
            + x4 * x4 * (((c[8] + x * c[9]) + x2 * (c[10] + x * c[11])) + x4 * c[12]))


@register_jitable(forceinline=True)
def tanh(x: float) -> float:
    """tanh x = e / (e + 2), e = expm1(2 |x|) = 2**k (expm1(r) + 1) - 1 with 2 |x| = k ln 2
    + r, within 4 ulp of glibc's (tests; 3 the largest seen on 700,000 values), NaN for NaN;
    no branch a vectorised loop cannot turn into a select."""
    y = 2.0 * min(abs(x), _TANH_ONE)
    shifted = y * _INV_LN2 + _TO_INT
    k = shifted - _TO_INT
    r = (y - k * _LN2_HI) - k * _LN2_LO
    p = _estrin13(_EXPM1, r)
    scale = _two_to(shifted)
    e = scale * (r + r * r * p) + (scale - 1.0)
    t = e / (e + 2.0)
    t = -t if x < 0.0 else t
    return t if x == x else x


# asin: x + x z P(z) on z = x**2 in [0, 0.25]: 13 coefficients (relative error 5e-18),
# atan: t + t z P(z) on z = t**2 in [0, tan(pi/8)**2]: 11 (7e-18); scripts/fit_vector_math.py.
_ASIN = (0.16666666666666669, 0.07499999999998433, 0.04464285714635543,
         0.030381944138531247, 0.02237217294214989, 0.017352392720869973,
         0.013971212973552933, 0.011479177415184906, 0.01032281435018578,
         0.005457506718640358, 0.01740087944269402, -0.014851887071247204,
         0.028757851367421566)
_ATAN = (-0.3333333333333333, 0.1999999999999552, -0.14285714284666542, 0.11111111015256361,
         -0.09090904578123903, 0.07692183190826087, -0.06664511447381948,
         0.0585814891280221, -0.0508544973794026, 0.03923165829558719,
         -0.01917688711906226)
_PIO2_HI, _PIO2_LO = 1.57079632679489655800e+00, 6.12323399573676603587e-17


@register_jitable(forceinline=True)
def asin(x: float) -> float:
    """asin x within 2 ulp of glibc's on [-1, 1] (tests), NaN outside and for NaN."""
    a = abs(x)
    big = a > 0.5
    # Beyond 0.5: asin a = pi/2 - 2 asin(w), w = sqrt((1 - a) / 2) <= 0.5, 1 - a exact.
    z = 0.5 * (1.0 - a) if big else a * a
    w = math.sqrt(z) if big else a
    r = w + w * z * _estrin13(_ASIN, z)
    r = (_PIO2_HI - 2.0 * r) + _PIO2_LO if big else r
    return -r if x < 0.0 else r


@register_jitable(forceinline=True)
def atan2(y: float, x: float) -> float:
    """atan2(y, x) within 3 ulp of glibc's (tests), its signed zeros and infinities, NaN for
    NaN."""
    ax, ay = abs(x), abs(y)
    swap = ay > ax
    num = ax if swap else ay
    den = ay if swap else ax
    t = num / den  # in [0, 1]: the angle of (den, num) in [0, pi/4]
    t = (0.0 if den == 0.0 else 1.0) if num == den else t  # 0 / 0 and inf / inf
    u = t / (1.0 + math.sqrt(1.0 + t * t))  # tan of half that angle, in [0, tan(pi/8)]
    z = u * u
    c = _ATAN
    z2 = z * z
    z4 = z2 * z2
    p = (((c[0] + z * c[1]) + z2 * (c[2] + z * c[3]))
         + z4 * ((c[4] + z * c[5]) + z2 * (c[6] + z * c[7]))
         + z4 * z4 * ((c[8] + z * c[9]) + z2 * c[10]))
    r = 2.0 * (u + u * z * p)
    r = (_PIO2_HI - r) + _PIO2_LO if swap else r
    r = (2.0 * _PIO2_HI - r) + 2.0 * _PIO2_LO if math.copysign(1.0, x) < 0.0 else r
    return math.copysign(r, y)


@register_jitable(forceinline=True)
def sin(x: float) -> float:
    return sincos(x)[0]


@register_jitable(forceinline=True)
def cos(x: float) -> float:
    return sincos(x)[1]


def math_module() -> types.ModuleType:
    """``math`` with the functions of INLINE replaced by their vectorisable forms (what the
    batch engine's copies of the kernels see as ``math``)."""
    module = types.ModuleType("mrise_fmu.compiled.vector_math.math",
                              "math, its sin, cos, tanh, asin and atan2 vectorisable")
    module.__dict__.update({k: v for k, v in vars(math).items() if not k.startswith("__")})
    module.sin, module.cos, module.tanh, module.asin, module.atan2 = (sin, cos, tanh, asin,
                                                                      atan2)
    return module


MATH = math_module()
# The math functions the kernels may hold under their own name (``from math import sin``).
REPLACED = {getattr(math, name): getattr(MATH, name) for name in INLINE}
