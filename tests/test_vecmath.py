"""The branch-free atan, sin, cos of quakedrive.vecmath against libm (numpy's), on dense grids
and at the edges of every reduction interval, to the maximum errors stated in its docstring;
and that a loop over them is vectorised (packed double instructions in its assembly)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quakedrive import vecmath as V
from quakedrive.numba_cache import drop_stale_cache

# the compiled helpers below inline vecmath, but numba keys their cache on this file only: a
# vecmath edit would otherwise test the old functions from the cache (it once passed a check
# here that a fresh clone failed)
drop_stale_cache(__file__, (V.__file__,))


@njit(cache=True, error_model="numpy")
def _atan_all(x, out):
    for i in range(x.size):
        out[i] = V.atan(x[i])


@njit(cache=True, error_model="numpy")
def _sincos_all(x, s, c):
    for i in range(x.size):
        s[i], c[i] = V.sin_cos(x[i])


def _ulps(got, ref):
    return np.max(np.abs(got - ref) / np.spacing(np.abs(ref)))


def _edges(points, eps=(-1e-12, -1e-15, 0.0, 1e-15, 1e-12)):
    return (np.asarray(points)[:, None] * (1.0 + np.asarray(eps))[None, :]).ravel()


def test_atan_within_one_ulp():
    x = np.concatenate(
        [
            np.linspace(-10.0, 10.0, 1_000_001),
            np.geomspace(1e-300, 1e300, 400_001),
            -np.geomspace(1e-10, 1e6, 100_001),
            _edges([0.66, 2.414213562373095, 1.0, 1e-8]),
        ]
    )
    out = np.empty_like(x)
    _atan_all(x, out)
    ref = np.arctan(x)
    assert _ulps(out[x != 0], ref[x != 0]) <= 1.0
    assert np.max(np.abs(out - ref) / np.maximum(np.abs(ref), 1e-300)) <= 2.3e-16


@njit(cache=True, error_model="numpy")
def _atan_scalar_all(x, out):
    for i in range(x.size):
        out[i] = V.atan_scalar(x[i])


def test_atan_scalar_is_atan_bit_for_bit():
    """The branchy form (scalar kernel) and the select form (lane kernel) are one function."""
    x = np.concatenate([np.linspace(-10.0, 10.0, 200_001), np.geomspace(1e-300, 1e300, 20_001)])
    x = np.concatenate([x, -x, _edges([0.66, 2.414213562373095]), [0.0, np.inf, -np.inf]])
    a = np.empty_like(x)
    b = np.empty_like(x)
    _atan_all(x, a)
    _atan_scalar_all(x, b)
    assert np.array_equal(a, b)


def test_atan_special_values():
    assert V.atan(0.0) == 0.0
    assert V.atan(math.inf) == math.pi / 2 and V.atan(-math.inf) == -math.pi / 2
    assert math.isnan(V.atan(math.nan))
    assert V.atan(1e-300) == 1e-300  # tiny: x itself, as libm


def test_sin_cos_errors():
    x = np.concatenate(
        [
            np.linspace(-10.0, 10.0, 1_000_001),
            np.geomspace(1e-300, 1.0, 100_001),
            _edges(np.arange(-64, 65) * (np.pi / 4)),
        ]
    )
    s = np.empty_like(x)
    c = np.empty_like(x)
    _sincos_all(x, s, c)
    rs, rc = np.sin(x), np.cos(x)
    big_s, big_c = np.abs(rs) >= 1e-3, np.abs(rc) >= 1e-3
    assert _ulps(s[big_s], rs[big_s]) <= 2.0
    assert _ulps(c[big_c], rc[big_c]) <= 1.0
    assert np.max(np.abs(s - rs)) <= 2.3e-16 and np.max(np.abs(c - rc)) <= 2.3e-16
    tiny = x[(x > 0) & (x < 1e-9)]
    s_t = np.empty_like(tiny)
    c_t = np.empty_like(tiny)
    _sincos_all(tiny, s_t, c_t)
    assert np.array_equal(s_t, tiny) and np.all(c_t == 1.0)


def test_sin_cos_large_arguments_absolute():
    x = np.linspace(-1e5, 1e5, 1_000_001)
    s = np.empty_like(x)
    c = np.empty_like(x)
    _sincos_all(x, s, c)
    assert np.max(np.abs(s - np.sin(x))) <= 2.3e-16
    assert np.max(np.abs(c - np.cos(x))) <= 2.3e-16


def test_sin_cos_special_values():
    for v in (math.inf, -math.inf, math.nan):
        assert all(math.isnan(f) for f in V.sin_cos(v))
    assert V.sin_cos(0.0) == (0.0, 1.0)


@njit(cache=True, error_model="numpy")
def _sin_pi_all(x, s):
    for i in range(x.size):
        s[i] = V.sin_within_pi(x[i])


def test_sin_within_pi_errors():
    """The Magic Formula's sine (|x| <= pi, and on to 3 pi/2) against libm on dense grids and
    at the fold (pi/2) and pi: the 2 ulp of its docstring, and sin(x) = x for tiny x."""
    half = np.pi / 2
    x = np.concatenate(
        [
            np.linspace(-np.pi, np.pi, 2_000_001),
            np.geomspace(1e-300, np.pi, 200_001),
            _edges([half, np.pi, 1.0, 1e-8], (-1e-12, -1e-15, 0.0, 1e-15)),
            [np.nextafter(half, 0.0), np.nextafter(half, 4.0), np.nextafter(np.pi, 0.0)],
            np.linspace(np.pi, 1.5 * np.pi, 200_001)[:-1],  # the fold holds to 3 pi/2
        ]
    )
    x = np.concatenate([x, -x])
    s = np.empty_like(x)
    _sin_pi_all(x, s)
    ref = np.sin(x)
    assert _ulps(s[ref != 0.0], ref[ref != 0.0]) <= 2.0
    assert np.max(np.abs(s - ref)) <= 2.3e-16
    assert V.sin_within_pi(np.pi) == np.sin(np.pi)  # pi - fl(pi), from the low part of pi
    tiny = np.geomspace(1e-300, 1e-9, 1001)
    s_t = np.empty_like(tiny)
    _sin_pi_all(tiny, s_t)
    assert np.array_equal(s_t, tiny)
    assert V.sin_within_pi(0.0) == 0.0 and math.isnan(V.sin_within_pi(math.nan))


def test_sin_within_pi_is_sin_cos_to_two_ulp_where_the_tyres_use_it():
    """The lateral force's sin(C arctan phi) for C up to 2: the new sine and the quadrant
    reduction of sin_cos (which the kernels used before) agree to 2 ulp."""
    phi = np.concatenate([np.linspace(-50.0, 50.0, 200_001), np.geomspace(1e-8, 1e8, 20_001)])
    for c in (1.0, 1.3, 1.45, 2.0):
        x = c * np.arctan(phi)
        a = np.empty_like(x)
        b = np.empty_like(x)
        _sin_pi_all(x, a)
        _sincos_all(x, b, np.empty_like(x))
        assert _ulps(a[b != 0.0], b[b != 0.0]) <= 2.0


def _packed_fraction(asm: str) -> tuple[int, int]:
    """(packed, scalar) double-precision arithmetic operations in an assembly listing: one per
    instruction, two for a fused multiply-add (a multiply and an add, as before they fused:
    the counts measure arithmetic, not instruction encoding)."""
    ops = ("vfmadd", "vfmsub", "vfnmadd", "vfnmsub", "vmul", "vadd", "vsub", "vdiv")
    packed = scalar = 0
    for line in asm.splitlines():
        w = line.split()
        if not w or not w[0].startswith(ops):
            continue
        n = 2 if w[0].startswith(("vfmadd", "vfmsub", "vfnmadd", "vfnmsub")) else 1
        if w[0].endswith("pd"):
            packed += n
        elif w[0].endswith("sd"):
            scalar += n
    return packed, scalar


def _fresh_loops():
    """The loops over atan and sin_cos compiled here, not cached (numba inspects only what it
    compiled in this process)."""
    x = np.linspace(-3.0, 3.0, 64)
    out = np.empty_like(x)
    fa = njit(error_model="numpy")(_atan_all.py_func)
    fs = njit(error_model="numpy")(_sincos_all.py_func)
    fa(x, out)
    fs(x, out, out.copy())
    return fa, fs


def test_loops_over_them_vectorise():
    """The point of the module: a loop over atan and sin_cos compiles to packed code."""
    for fn in _fresh_loops():
        asm = next(iter(fn.inspect_asm().values()))
        packed, scalar = _packed_fraction(asm)
        assert packed >= 20, (fn, packed, scalar)  # the vector body (the scalar is its tail)


def test_no_double_to_integer_conversion_in_them():
    """No conversion between doubles and integers in the compiled functions (on every
    machine, with or without AVX-512): a vector of doubles to int64 and back is one
    instruction only with AVX-512DQ; with AVX2 alone LLVM scalarises it, and the flat form
    of the lane kernel's iteration loop was left scalar for it (the packed-code test of
    test_lane_kernel failed on an AVX2 machine while sin_cos reduced with math.floor)."""
    for fn in _fresh_loops():
        ir = next(iter(fn.inspect_llvm().values()))
        bad = [ln for ln in ir.splitlines() if any(c in ln for c in ("fptosi", "sitofp", "fptoui"))]
        assert not bad, bad[:3]


def test_fma_rounds_once_compiled_and_in_python():
    """vecmath.fma is a * b + c with one rounding: compiled (llvm.fma) and in Python (exact
    rationals) the same number, and not the twice-rounded a * b + c where the two differ."""
    from fractions import Fraction

    f = njit(lambda a, b, c: V.fma(a, b, c))
    a, b = 1.0 + 2.0**-30, 1.0 - 2.0**-30
    assert a * b - 1.0 == 0.0  # rounded twice: the product rounds to 1
    assert V.fma(a, b, -1.0) == f(a, b, -1.0) == -(2.0**-60)
    rng = np.random.default_rng(3)
    x = rng.standard_normal((2000, 3)) * 10.0 ** rng.integers(-8, 8, (2000, 3))
    for a, b, c in x:
        exact = float(Fraction(a) * Fraction(b) + Fraction(c))
        assert V.fma(a, b, c) == exact == f(a, b, c)
    assert math.isnan(V.fma(math.inf, 0.0, 1.0)) and math.isnan(f(math.inf, 0.0, 1.0))
    assert V.fma(math.inf, 2.0, 1.0) == f(math.inf, 2.0, 1.0) == math.inf
    assert V.fma(1e300, -1e300, 1.0) == f(1e300, -1e300, 1.0) == -math.inf  # overflow
    assert V.fma(1e-300, 1e-300, 0.0) == f(1e-300, 1e-300, 0.0) == 0.0  # underflow
    assert V.fma(2.0**-600, 2.0**-474, 0.0) == f(2.0**-600, 2.0**-474, 0.0) == 2.0**-1074
