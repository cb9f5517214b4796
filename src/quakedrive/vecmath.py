"""Branch-free arctangent, sine and cosine that LLVM can vectorise (numba has no SVML here).

``math.atan``/``math.sin``/``math.cos`` compile to calls into libm, and a loop with a call in
it is never vectorised.  These replacements use only +, -, *, /, fused multiply-adds, floor
and selects (``a if c else b`` on floats compiles to a select), so that a ``for lane in
range(W)`` loop around them becomes packed (ymm/zmm) code.  The algorithms and coefficients
are Cephes' (S. L. Moshier, *Methods and Programs for Mathematical Functions*, 1989; the
Cephes library ``atan.c``, ``sin.c``), with every branch turned into a select:

- :func:`atan`: the argument's magnitude is reduced to [0, 0.66] by atan x = pi/2 + atan(-1/x)
  (x > tan(3 pi/8)) or pi/4 + atan((x - 1)/(x + 1)) (0.66 < x <= tan(3 pi/8)), then the
  (4, 5) rational of Cephes in x^2; the pi/2, pi/4 constants carry their low part MOREBITS.
- :func:`sin_cos`: Cody-Waite reduction x = n pi/2 + r (n = round(2x/pi), pi/2 split in three
  parts of which the first two multiply n exactly for |n| < 2^26), |r| <= pi/4, the two
  degree-6 polynomials of Cephes in r^2 for sin r and cos r, and the quadrant n mod 4
  selects and signs them.
- :func:`sin_within_pi`: the Magic Formula's sin(C arctan phi), whose argument lies in
  (-pi, pi) for the shape factor C <= 2 that the tyre parameters allow: folded onto
  [0, pi/2] by sin x = sin(pi - x), then one odd polynomial of degree 17 (a Remez fit of the
  relative error, ``tools/fit_sin.py``): no quadrant selects, half the operations of
  :func:`sin_cos` (the lane kernel ~7 % faster, docs/performance.md).

Every polynomial step (Horner's c_k + z p) and the last step of each function (t + t q,
r + r z p, 1 - z/2 + z^2 p) is one fused multiply-add, :func:`fma` (one rounding instead
of two: LLVM's ``llvm.fma.f64``, the same number on every machine; since 2026-12-15, ~9 %
of the lane kernel's time, docs/performance.md); the errors below were measured with it.

The scalar kernel uses the same functions (:func:`atan_scalar`: :func:`atan` with branches,
bit for bit the same numbers), so the scalar and the lane kernel agree exactly.

Measured maximum errors against libm (``tests/test_vecmath.py`` asserts them, on dense grids
of about 2.7 x 10^6 points plus the edges of every reduction interval): atan 1 ulp (max
relative error 2.2e-16, |x| from 1e-300 to 1e300); sin 2 ulp and cos 1 ulp where |f| >= 1e-3
for |x| <= 10 (the arguments of the model: C arctan(phi) < pi, steer and yaw angles), sin and
cos 2.3e-16 absolute for |x| <= 1e5 (the reduction loses about |x| 2^-80 beyond);
sin_within_pi 2 ulp on |x| <= pi (1.63 ulp from the exact value, near pi/2).  Infinite
atan arguments give +-pi/2; NaN stays NaN; sin/cos of +-inf are NaN as libm's.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic, overload


def fma(a: float, b: float, c: float) -> float:
    """a * b + c rounded once (IEEE 754 fusedMultiplyAdd).

    In compiled code LLVM's ``llvm.fma.f64`` (one ``vfmadd`` instruction on a CPU with FMA,
    packed in the lane loops; libm's exact ``fma`` on one without, correct but slow); called
    from Python, exact rational arithmetic: the same number either way, on every machine.
    """
    if math.isfinite(a) and math.isfinite(b) and math.isfinite(c):
        exact = Fraction(a) * Fraction(b) + Fraction(c)
        try:
            return float(exact)  # int / int: correctly rounded, subnormals included
        except OverflowError:  # beyond the largest double: IEEE rounds to +-inf
            return math.inf if exact > 0 else -math.inf
    return a * b + c  # inf or nan: no rounding to fuse


@intrinsic
def _llvm_fma(typingctx, a, b, c):
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [ir.DoubleType()] * 3)
        fn = builder.module.declare_intrinsic("llvm.fma", [ir.DoubleType()], fnty)
        return builder.call(fn, args)

    return sig, codegen


@overload(fma, jit_options={"cache": True})
def _fma_overload(a, b, c):
    if all(isinstance(x, types.Float) for x in (a, b, c)):
        return lambda a, b, c: _llvm_fma(float(a), float(b), float(c))
    return None


# -- atan (Cephes atan.c) ------------------------------------------------------------------
_T3P8 = 2.41421356237309504880  # tan(3 pi/8)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - fl(pi/2)
_P0 = -8.750608600031904122785e-1
_P1 = -1.615753718733365076637e1
_P2 = -7.500855792314704667340e1
_P3 = -1.228866684490136173410e2
_P4 = -6.485021904942025371773e1
_Q0 = 2.485846490142306297962e1
_Q1 = 1.650270098316988542046e2
_Q2 = 4.328810604912902668951e2
_Q3 = 4.853903996359136964868e2
_Q4 = 1.945506571482613964425e2


@njit(cache=True, error_model="numpy", forceinline=True)
def atan(x: float) -> float:
    """arctan x [rad], branch-free (module docstring; max error 1 ulp, measured 0.86 ulp)."""
    a = abs(x)
    big = a > _T3P8
    mid = a > 0.66
    # the reduced argument and the offset: the numerator and denominator are selected and
    # divided once (-1/a, (a - 1)/(a + 1) or a/1 = a exactly: atan_scalar's quotients, bit for
    # bit), so one division instead of two computed and one thrown away
    tn = -1.0 if big else (a - 1.0 if mid else a)
    td = a if big else (a + 1.0 if mid else 1.0)
    t = tn / td
    y0 = 0.5 * math.pi if big else (0.25 * math.pi if mid else 0.0)
    lo = _MOREBITS if big else (0.5 * _MOREBITS if mid else 0.0)
    z = t * t
    num = fma(fma(fma(fma(_P0, z, _P1), z, _P2), z, _P3), z, _P4)
    den = fma(fma(fma(fma(z + _Q0, z, _Q1), z, _Q2), z, _Q3), z, _Q4)
    r = y0 + (fma(t, z * num / den, t) + lo)
    return -r if x < 0.0 else r


@njit(cache=True, error_model="numpy", forceinline=True)
def atan_scalar(x: float) -> float:
    """:func:`atan` with branches instead of selects: the same operations on the taken path,
    so bit for bit the same result, but only one reduction is computed (faster in scalar code;
    the scalar kernel uses it, the lane kernel :func:`atan`)."""
    a = abs(x)
    if a > _T3P8:
        t = -1.0 / a
        y0 = 0.5 * math.pi
        lo = _MOREBITS
    elif a > 0.66:
        t = (a - 1.0) / (a + 1.0)
        y0 = 0.25 * math.pi
        lo = 0.5 * _MOREBITS
    else:
        t = a
        y0 = 0.0
        lo = 0.0
    z = t * t
    num = fma(fma(fma(fma(_P0, z, _P1), z, _P2), z, _P3), z, _P4)
    den = fma(fma(fma(fma(z + _Q0, z, _Q1), z, _Q2), z, _Q3), z, _Q4)
    r = y0 + (fma(t, z * num / den, t) + lo)
    return -r if x < 0.0 else r


# -- sin, cos (Cephes sin.c, reduction by pi/2) --------------------------------------------
_TWO_OVER_PI = 0.63661977236758134308
_DP1 = 1.57079625129699707031  # pi/2 in three parts (Cephes DP1..DP3 times 2, exact)
_DP2 = 7.54978941586159635336e-8
_DP3 = 5.39030285815811905290e-15
_S0 = 1.58962301576546568060e-10
_S1 = -2.50507477628578072866e-8
_S2 = 2.75573136213857245213e-6
_S3 = -1.98412698295895385996e-4
_S4 = 8.33333333332211858878e-3
_S5 = -1.66666666666666307295e-1
_C0 = -1.13585365213876817300e-11
_C1 = 2.08757008419747316778e-9
_C2 = -2.75573141792967388112e-7
_C3 = 2.48015872888517045348e-5
_C4 = -1.38888888888730564116e-3
_C5 = 4.16666666666665929218e-2


@njit(cache=True, error_model="numpy", forceinline=True)
def sin_cos(x: float):
    """(sin x, cos x), branch-free (module docstring; <= 2 ulp, <= 3e-16 absolute)."""
    # np.floor, not math.floor: numba's math.floor returns an int64, and a vector of doubles
    # to int64 and back has an instruction only with AVX-512DQ; with AVX2 alone LLVM
    # scalarised the conversions and judged the lane kernel's iteration loop (flat form) not
    # worth vectorising (docs/performance.md).  The same numbers: floor is exact either way.
    n = np.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - n * _DP1) - n * _DP2) - n * _DP3
    z = r * r
    ps = fma(fma(fma(fma(fma(_S0, z, _S1), z, _S2), z, _S3), z, _S4), z, _S5)
    pc = fma(fma(fma(fma(fma(_C0, z, _C1), z, _C2), z, _C3), z, _C4), z, _C5)
    s = fma(r * z, ps, r)
    c = fma(z * z, pc, 1.0 - 0.5 * z)
    q = n - 4.0 * np.floor(0.25 * n)  # n mod 4 in {0, 1, 2, 3}
    odd = (q == 1.0) | (q == 3.0)
    sv = c if odd else s
    cv = s if odd else c
    sv = -sv if q >= 2.0 else sv
    cv = -cv if (q == 1.0) | (q == 2.0) else cv
    nan0 = x - x  # 0.0, or NaN for an infinite x (libm: sin(inf) = NaN)
    return sv + nan0, cv + nan0


# -- sin on [-pi, pi] (the Magic Formula's C arctan(phi), C <= 2) ---------------------------
_PI_HI = 3.141592653589793116  # fl(pi)
_PI_LO = 1.224646799147353207e-16  # pi - fl(pi)
# sin r = r + r^3 P(r^2) on |r| <= pi/2: P's coefficients from a Remez exchange on the relative
# error of sin (60 digits, tools/fit_sin.py): approximation error 2.8e-19, below rounding
_H0 = -0.16666666666666666
_H1 = 0.008333333333333194
_H2 = -0.00019841269841209218
_H3 = 2.755731921113729e-06
_H4 = -2.5052106872803646e-08
_H5 = 1.605893970596475e-10
_H6 = -7.642991491042833e-13
_H7 = 2.7211749805385572e-15


@njit(cache=True, error_model="numpy", forceinline=True)
def sin_within_pi(x: float) -> float:
    """sin x for |x| <= pi [-], branch-free, without the quadrant reduction of :func:`sin_cos`.

    The Magic Formula's sin(C arctan phi) (Eq. (8a)) has |C arctan phi| < C pi/2 <= pi for
    the lateral shape factor C <= 2 that the tyre parameters allow: |x| is folded onto
    [0, pi/2] by sin x = sin(pi - x) (pi - |x| is exact for |x| >= pi/2, Sterbenz; the low
    part of pi is added back), then one odd polynomial of degree 17.  Max error 2 ulp
    against libm, 1.63 ulp from the exact value (near |x| = pi/2, where r + r^3 P rounds
    twice; ``tests/test_vecmath.py``, dense grids).  The fold sin x = sin(pi - x) holds
    for every x, so the result is still sin x up to |x| < 3 pi/2 (r stays within pi/2; the
    sign is taken from x's, not forced onto the result by copysign, which would be wrong
    beyond pi; tested to 2 ulp there too); beyond 3 pi/2 it is not sin x.  About half the
    operations of :func:`sin_cos` and none of its selects on the quadrant: ~7 % of the lane
    kernel's time (docs/performance.md).
    """
    a = abs(x)
    r = a if a <= 0.5 * math.pi else (_PI_HI - a) + _PI_LO
    z = r * r
    q = fma(fma(fma(fma(_H7, z, _H6), z, _H5), z, _H4), z, _H3)
    q = fma(fma(fma(q, z, _H2), z, _H1), z, _H0)
    s = fma(r * z, q, r)
    return -s if x < 0.0 else s  # sin(-x) = -sin x (not copysign: see above)
