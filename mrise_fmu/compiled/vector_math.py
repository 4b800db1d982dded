"""The math of the batch engine's lanes: glibc's vector math library (libmvec) for asin
and atan2, and sine, cosine and tanh inline.

The batch engine (``compiled.batch``) advances many draws side by side, one draw per lane
of a loop that LLVM vectorises 4 doubles wide (AVX2). A call to ``asin`` in that loop can
become one call to libmvec's ``_ZGVdN4v_asin`` for four lanes only if LLVM knows the
vector variant: here each call carries it in the attribute ``vector-function-abi-variant``
(the vector function ABI's mangled name, the mechanism of OpenMP's ``declare simd``),
and the variant is declared in the module and kept alive (``llvm.compiler.used``). So
only code compiled with these functions can call libmvec: the compiled engine, which
must give the FMUs' numbers bit for bit, keeps calling glibc's scalar functions.

Sine, cosine and tanh are not calls: ``sincos`` computes both from one argument reduction
(fdlibm's kernels, as musl has them: < 1 ulp), ``sincos_small`` Taylor's polynomials
for a small angle (|x| <= SMALL_ANGLE, no reduction), ``tanh`` e / (e + 2) of an expm1
(4 ulp), in arithmetic that vectorises (and that LLVM shares between a ``sin(x)`` and a
``cos(x)`` of the same x).
As libmvec calls, each call made the loop save its vector registers to the stack and load
them back (docs/PERFORMANCE.md, "The batch engine"): the RK4 takes 12 sines and cosines a
step (9 of them of small angles), the two laws 6 tanh.

libmvec's functions are accurate to 4 ulp where glibc's scalar ones are nearly correctly
rounded: the batch engine's draws agree with the compiled engine's to round-off, not to
the bit. Outside a vectorised loop (a value every lane shares, hoisted out of it) a call
stays glibc's scalar one.

``NAMES`` maps each libmvec function the kernels call to its 4-wide AVX2 variant.
:func:`problem` says in one line why the variants cannot be used here (no AVX2 and FMA, no
libmvec, a glibc without the variant), None when they can. Importing this module imports
numba.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import platform
import types
from functools import cache

import llvmlite.binding as ll
import numpy as np
from llvmlite import ir
from numba import types as nbtypes
from numba.extending import intrinsic, register_jitable

LANES = 4  # doubles per AVX2 register: the width of every variant below
# name -> (arity, libmvec's 4-wide AVX2 variant); both since glibc 2.35.
NAMES = {"asin": (1, "_ZGVdN4v_asin"), "atan2": (2, "_ZGVdN4vv_atan2")}
INLINE = ("sin", "cos", "tanh")  # computed by sincos and tanh below
LIBRARY = "libmvec.so.1"


@cache
def problem() -> str | None:
    """Why libmvec's AVX2 variants cannot run here (one line), or None."""
    if platform.machine() not in ("x86_64", "AMD64"):
        return f"libmvec's AVX2 functions need an x86-64 processor, not {platform.machine()}"
    features = ll.get_host_cpu_features()
    missing = [f for f in ("avx2", "fma") if not features.get(f, False)]
    if missing:
        return (f"this processor ({ll.get_host_cpu_name()}) has no {' or '.join(missing)}, "
                "which libmvec's 4-wide functions need")
    try:
        library = ctypes.CDLL(LIBRARY)
    except OSError:
        found = ctypes.util.find_library("mvec")
        return (f"glibc's vector math library {LIBRARY} is not installed"
                + (f" (found {found})" if found else "") + "; it comes with glibc >= 2.22")
    absent = [variant for _, variant in NAMES.values() if not hasattr(library, variant)]
    if absent:
        return (f"{LIBRARY} has no {', '.join(absent)} (glibc < 2.35, "
                f"{platform.libc_ver()[1] or 'unknown'} here)")
    ll.load_library_permanently(ctypes.util.find_library("mvec") or LIBRARY)
    return None


def _keep(module: ir.Module, function: ir.Function) -> None:
    """Append ``function`` to the module's ``llvm.compiler.used``: an unreferenced
    declaration would be removed before the vectoriser looks for it."""
    kept = module.__dict__.setdefault("_mrise_vector_variants", [])
    if function in kept:
        return
    kept.append(function)
    pointer = ir.PointerType(ir.IntType(8))
    old = module.globals.pop("llvm.compiler.used", None)
    if old is not None:
        module.scope._useset.discard("llvm.compiler.used")
    array = ir.ArrayType(pointer, len(kept))
    used = ir.GlobalVariable(module, array, "llvm.compiler.used")
    used.linkage = "appending"
    used.section = "llvm.metadata"
    used.initializer = ir.Constant(array, [f.bitcast(pointer) for f in kept])


def _call(builder: ir.IRBuilder, name: str, args) -> ir.Value:
    arity, variant = NAMES[name]
    module = builder.module
    double, vector = ir.DoubleType(), ir.VectorType(ir.DoubleType(), LANES)
    scalar = module.globals.get(name) or ir.Function(
        module, ir.FunctionType(double, [double] * arity), name)
    wide = module.globals.get(variant) or ir.Function(
        module, ir.FunctionType(vector, [vector] * arity), variant)
    _keep(module, wide)
    call = builder.call(scalar, args)
    # llvmlite knows no string attributes: added to the set as LLVM spells them.
    set.add(call.attributes, "memory(none)")  # no errno, no memory: vectorisable
    set.add(call.attributes, f'"vector-function-abi-variant"='
                             f'"_ZGV_LLVM_N{LANES}{"v" * arity}_{name}({variant})"')
    return call


def _unary(name: str):
    @intrinsic
    def function(typingctx, x):
        if not isinstance(x, nbtypes.Float):
            return None
        return nbtypes.float64(nbtypes.float64), lambda ctx, b, sig, args: _call(b, name, args)

    function.__name__ = name
    return function


def _binary(name: str):
    @intrinsic
    def function(typingctx, y, x):
        if not (isinstance(y, nbtypes.Float) and isinstance(x, nbtypes.Float)):
            return None
        return (nbtypes.float64(nbtypes.float64, nbtypes.float64),
                lambda ctx, b, sig, args: _call(b, name, args))

    function.__name__ = name
    return function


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
def tanh(x: float) -> float:
    """tanh x = e / (e + 2), e = expm1(2 |x|) = 2**k (expm1(r) + 1) - 1 with 2 |x| = k ln 2
    + r, within 2 ulp of glibc's (tests), NaN for NaN; no branch a vectorised loop cannot
    turn into a select."""
    y = 2.0 * min(abs(x), _TANH_ONE)
    shifted = y * _INV_LN2 + _TO_INT
    k = shifted - _TO_INT
    r = (y - k * _LN2_HI) - k * _LN2_LO
    c = _EXPM1
    # Estrin's scheme: the same polynomial in 5 dependent steps instead of Horner's 12.
    r2 = r * r
    r4 = r2 * r2
    p = (((c[0] + r * c[1]) + r2 * (c[2] + r * c[3]))
         + r4 * ((c[4] + r * c[5]) + r2 * (c[6] + r * c[7]))
         + r4 * r4 * (((c[8] + r * c[9]) + r2 * (c[10] + r * c[11])) + r4 * c[12]))
    scale = _two_to(shifted)
    e = scale * (r + r * r * p) + (scale - 1.0)
    t = e / (e + 2.0)
    t = -t if x < 0.0 else t
    return t if x == x else x


@register_jitable(forceinline=True)
def sin(x: float) -> float:
    return sincos(x)[0]


@register_jitable(forceinline=True)
def cos(x: float) -> float:
    return sincos(x)[1]


def math_module() -> types.ModuleType:
    """``math`` with the functions of NAMES replaced by their vectorisable forms (what the
    batch engine's copies of the kernels see as ``math``)."""
    module = types.ModuleType("mrise_fmu.compiled.vector_math.math",
                              "math, its sin, cos, tanh, asin and atan2 vectorisable")
    module.__dict__.update({k: v for k, v in vars(math).items() if not k.startswith("__")})
    for name, (arity, _) in NAMES.items():
        setattr(module, name, (_unary if arity == 1 else _binary)(name))
    module.sin, module.cos, module.tanh = sin, cos, tanh
    return module


MATH = math_module()
# The math functions the kernels may hold under their own name (``from math import sin``).
REPLACED = {getattr(math, name): getattr(MATH, name) for name in (*NAMES, *INLINE)}
