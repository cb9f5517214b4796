"""Derive the coefficients of ``quakedrive.vecmath.sin_within_pi`` (needs ``pip install mpmath``).

sin r = r + r^3 P(r^2) on 0 <= r <= pi/2, P of degree 7 in z = r^2, chosen by a Remez
exchange to minimise the largest *relative* error of sin (weight r^3 / sin r on the error
of P), in 60-digit arithmetic; the result is rounded to doubles.  Prints the levelled error
(2.8e-19: far below the rounding of a double, so the function's error is its rounding,
<= 2 ulp, tests/test_vecmath.py) and the coefficients in the order of vecmath's _H0 .. _H7.

    python tools/fit_sin.py
"""

from __future__ import annotations

import mpmath as mp

mp.mp.dps = 60
N = 8  # coefficients of P: sin to r^17
Z = (mp.pi / 2) ** 2  # the interval in z = r^2


def target(z):
    """(sin r - r)/r^3, the function P approximates."""
    if z == 0:
        return mp.mpf(-1) / 6
    s = mp.sqrt(z)
    return (mp.sin(s) - s) / s**3


def weight(z):
    """d(sin r)/dP over sin r: an error e in P is a relative error e r^3/sin r of sin r."""
    if z == 0:
        return mp.mpf(0)
    s = mp.sqrt(z)
    return s**3 / mp.sin(s)


def remez(iterations: int = 30, grid: int = 4000):
    pts = [Z * (1 - mp.cos(mp.pi * (i + 0.5) / (N + 1))) / 2 for i in range(N + 1)]
    for _ in range(iterations):
        a = mp.matrix(N + 1, N + 1)
        b = mp.matrix(N + 1, 1)
        for i, z in enumerate(pts):  # P(z_i) + (-1)^i E / w(z_i) = f(z_i)
            for j in range(N):
                a[i, j] = z**j
            a[i, N] = (-1) ** i / weight(z)
            b[i] = target(z)
        x = mp.lu_solve(a, b)
        c = [x[j] for j in range(N)]
        level = x[N]

        def err(z, c=c):
            return (sum(c[j] * z**j for j in range(N)) - target(z)) * weight(z)

        zs = [Z * mp.mpf(k) / grid for k in range(1, grid + 1)]
        ev = [err(z) for z in zs]
        ext = [
            (zs[k], ev[k])
            for k in range(grid)
            if (k == 0 or abs(ev[k]) >= abs(ev[k - 1]))
            and (k == grid - 1 or abs(ev[k]) >= abs(ev[k + 1]))
        ]
        alt = []  # the alternating extrema
        for z, e in ext:
            if alt and mp.sign(e) == mp.sign(alt[-1][1]):
                if abs(e) > abs(alt[-1][1]):
                    alt[-1] = (z, e)
            else:
                alt.append((z, e))
        if len(alt) < N + 1:
            break
        while len(alt) > N + 1:
            alt.pop(0 if abs(alt[0][1]) < abs(alt[-1][1]) else -1)
        pts = [z for z, _ in alt]
    return c, level


if __name__ == "__main__":
    coefficients, level = remez()
    print("levelled relative error", mp.nstr(abs(level), 3))
    for j, v in enumerate(coefficients):
        print(f"_H{j} = {float(v)!r}")
