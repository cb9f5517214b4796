"""The equations of the vehicle model, one small numba-compatible function each.

Equation numbers are those of Maruyama & Yamazaki (2002); ``docs/model.md`` gives the reading
(axes ISO 8855: x forward, y left, z up; wheel ij: i = 1 front / 2 rear, j = 1 left / 2 right).

The kernel calls :func:`derivatives`, which is built from these pieces.  Parameters reach it as
one float64 array ``p`` packed by :func:`pack_parameters` (indices ``P_*``); the solved algebraic
loop and the derived quantities come back in the work array ``aux`` (indices ``A_*``), which also
holds the warm start of the next evaluation.

State vector (indices ``S_*``): u, v [m/s] (velocities relative to the ground, body axes),
r [rad/s], psi [rad], X, Y [m] (relative position, road axes), zeta1, zeta1_dot, zeta2,
zeta2_dot [m, m/s] (Eq. 7).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quakedrive.tyre import (
    LOAD_UNITS,
    G,
    drop_stale_cache,
    longitudinal_coefficients,
    magic_formula,
    newtons_per_unit,
    peak_phase,
)

drop_stale_cache(__file__, ("tyre.py",))

# -- state --------------------------------------------------------------------------------
S_U, S_V, S_R, S_PSI, S_X, S_Y, S_Z1, S_Z1D, S_Z2, S_Z2D = range(10)
NSTATE = 10
STATE_NAMES = ("u", "v", "r", "psi", "X", "Y", "zeta1", "zeta1_dot", "zeta2", "zeta2_dot")

# -- parameters ---------------------------------------------------------------------------
(
    P_M2,
    P_LF,
    P_LR,
    P_IZ,
    P_H0,
    P_D,
    P_KPHI,
    P_KST,
    P_M1,
    P_K1,
    P_K2,
    P_C1,
    P_C2,
    P_A1,
    P_A2,
    P_A3,
    P_A4,
    P_B1,
    P_B2,
    P_B3,
    P_B4,
    P_B5,
    P_CLAT,
    P_CLONG,
    P_ELAT,
    P_ELONG,
    P_LOADUNIT,
    P_T0,
    P_BETA0,
    P_RELATIVE,
    P_SLIP,
    P_SPIN_BETA,
    P_MIN_SPEED_FRACTION,
    P_TOL,
    P_MAXIT,
    P_W0F,
    P_W0R,
    P_NEWTONS_PER_UNIT,
    P_PEAK_PHASE_LAT,
    P_UNITS_PER_NEWTON,
    P_INV_A4,
    P_INV_CLAT,
    P_INV_BETA0,
) = range(43)
NPARAM = 43

# -- aux (derived quantities of one evaluation) ------------------------------------------
A_DELTA = 0  # front steer angle [rad] (17)
A_ALT = 1  # absolute longitudinal acceleration a_LT [m/s2] (21)
A_ATR = 2  # absolute transverse acceleration a_TR [m/s2] (21)
A_W = 3  # 4 total tyre loads W11, W12, W21, W22 [N] (15), raw (may be <= 0)
A_BETA = 7  # 4 slip angles [rad] (18)
A_FY = 11  # 4 lateral tyre forces Fy [N] (tyre axes)
A_FX = 15  # 4 longitudinal tyre forces Fx [N]
A_DPK = 19  # 4 lateral peak forces D [N] (0 when lifted off)
A_SAT = 23  # 4 saturation flags (1: beyond the force peak)
A_ITER = 27  # iterations used by the loop
A_CONV = 28  # 1 if the loop converged within P_MAXIT
A_H = 29  # c.g. height [m] (16)
A_PHI = 30  # roll angle [rad] (3)
A_THETA = 31  # pitch angle [rad] (5)
A_BODY_BETA = 32  # body slip angle arctan(v/|u|) [rad] (19a)
A_SPEED = 33  # V [m/s] (19b)
A_DELTA_NEXT = 34  # next iterate of delta: the warm start of the next evaluation
A_FP = 35  # body-axis front forces F'x11, F'y11, F'x12, F'y12 [N] (Eq. 11)
NAUX = 39


def pack_parameters(vehicle, loop_tol: float = 1e-12, loop_max_iter: int = 50) -> np.ndarray:
    """The float64 parameter array ``p`` of a :class:`~quakedrive.vehicle.Vehicle`."""
    t = vehicle.tyre
    p = np.zeros(NPARAM)
    p[P_M2], p[P_LF], p[P_LR], p[P_IZ] = vehicle.m2, vehicle.lf, vehicle.lr, vehicle.iz
    p[P_H0], p[P_D], p[P_KPHI], p[P_KST] = vehicle.h0, vehicle.d, vehicle.k_phi, vehicle.k_st
    p[P_M1], p[P_K1], p[P_K2] = vehicle.m1, vehicle.k1, vehicle.k2
    p[P_C1], p[P_C2] = vehicle.c1, vehicle.c2
    p[P_A1], p[P_A2], p[P_A3], p[P_A4] = t.a1, t.a2, t.a3, t.a4
    p[P_B1], p[P_B2], p[P_B3], p[P_B4], p[P_B5] = t.b1, t.b2, t.b3, t.b4, t.b5
    p[P_CLAT], p[P_CLONG], p[P_ELAT], p[P_ELONG] = t.c_lat, t.c_long, t.e_lat, t.e_long
    p[P_LOADUNIT] = LOAD_UNITS[t.load_unit]
    p[P_T0], p[P_BETA0] = t.trail_t0, t.trail_beta0
    p[P_RELATIVE] = 1.0 if vehicle.load_transfer == "relative" else 0.0
    p[P_SLIP] = vehicle.slip_ratio
    p[P_SPIN_BETA] = vehicle.spin_out_beta
    p[P_MIN_SPEED_FRACTION] = vehicle.min_speed_fraction
    p[P_TOL] = loop_tol
    p[P_MAXIT] = loop_max_iter
    p[P_W0F], p[P_W0R] = static_loads(vehicle.m1, vehicle.m2, vehicle.lf, vehicle.lr)
    p[P_NEWTONS_PER_UNIT] = newtons_per_unit(LOAD_UNITS[t.load_unit])
    p[P_PEAK_PHASE_LAT] = peak_phase(t.c_lat)
    p[P_UNITS_PER_NEWTON] = 1.0 / p[P_NEWTONS_PER_UNIT]
    p[P_INV_A4] = 1.0 / t.a4
    p[P_INV_CLAT] = 1.0 / t.c_lat
    p[P_INV_BETA0] = 1.0 / t.trail_beta0
    return p


# -- the equations ------------------------------------------------------------------------
@njit(cache=True)
def static_loads(m1: float, m2: float, lf: float, lr: float):
    """Static tyre loads W0f, W0r [N], Eq. (12a), (12b)."""
    wb = lf + lr
    return 0.5 * m2 * G * lr / wb + m1 * G / 4.0, 0.5 * m2 * G * lf / wb + m1 * G / 4.0


@njit(cache=True)
def load_transfer(a_tr: float, a_lt: float, m2: float, h: float, d: float, lf: float, lr: float):
    """Load transfers Wtr = m2 a_TR h/d, Wtp = m2 a_LT h/(lf+lr) [N], Eq. (13).

    ``a_tr``, ``a_lt`` [m/s2] are the absolute accelerations of Eq. (21) (default reading) or the
    relative ones printed in Eq. (13) (v' + r u, u' - r v).
    """
    return m2 * a_tr * h / d, m2 * a_lt * h / (lf + lr)


@njit(cache=True)
def tyre_loads(w0f: float, w0r: float, wtp: float, wtr: float):
    """Tyre loads W11, W12, W21, W22 [N], Eq. (14a)-(14d)."""
    return (
        w0f - (wtp + wtr) / 2.0,
        w0f - (wtp - wtr) / 2.0,
        w0r + (wtp - wtr) / 2.0,
        w0r + (wtp + wtr) / 2.0,
    )


@njit(cache=True)
def vertical_load_change(k1: float, c1: float, zeta1: float, zeta1_dot: float) -> float:
    """Per-tyre load change (k1 zeta1 + c1 zeta1')/4 [N], subtracted in Eq. (15)."""
    return (k1 * zeta1 + c1 * zeta1_dot) / 4.0


@njit(cache=True)
def cg_height(h0: float, zeta2: float) -> float:
    """c.g. height h = h0 + zeta2 [m], Eq. (16)."""
    return h0 + zeta2


@njit(cache=True)
def body_slip(u: float, v: float):
    """Body slip angle beta = arctan(v/|u|) [rad] and speed V = sqrt(u2 + v2) [m/s], Eq. (19)."""
    return math.atan(v / abs(u)), math.sqrt(u * u + v * v)


@njit(cache=True)
def slip_angles(u: float, v: float, r: float, lf: float, lr: float, d: float, delta: float):
    """Slip angles beta11, beta12, beta21, beta22 [rad], exact per-wheel form, Eq. (18).

    beta11 = (V beta + lf r)/(V - d r/2) - delta, beta12 = (V beta + lf r)/(V + d r/2) - delta,
    beta21 = (V beta - lr r)/(V - d r/2),         beta22 = (V beta - lr r)/(V + d r/2).
    """
    beta, vv = body_slip(u, v)
    vb = vv * beta
    half = d * r / 2.0
    left = vv - half
    right = vv + half
    front = vb + lf * r
    rear = vb - lr * r
    return front / left - delta, front / right - delta, rear / left, rear / right


@njit(cache=True)
def body_forces(fx: float, fy: float, delta: float):
    """Tyre forces in body axes F'x = Fx cos d - Fy sin d, F'y = Fx sin d + Fy cos d (Eq. 11)."""
    c = math.cos(delta)
    s = math.sin(delta)
    return fx * c - fy * s, fx * s + fy * c


@njit(cache=True)
def yaw_acceleration(
    fpx11, fpx12, fpx21, fpx22, fpy11, fpy12, fpy21, fpy22, lf, lr, d, iz
) -> float:
    """Yaw acceleration r' [rad/s2], Eq. (2).

    Iz r' = (F'y11 + F'y12) lf - (F'y21 + F'y22) lr + (-F'x11 + F'x12) d/2 + (-F'x21 + F'x22) d/2
    """
    m = (fpy11 + fpy12) * lf - (fpy21 + fpy22) * lr
    m = m + (-fpx11 + fpx12) * (d / 2.0) + (-fpx21 + fpx22) * (d / 2.0)
    return m / iz


@njit(cache=True)
def vertical_accelerations(z1, z1d, z2, z2d, zg, m1, m2, k1, k2, c1, c2):
    """zeta1'', zeta2'' [m/s2] of the two-mass vertical model, Eq. (7a), (7b).

    ``zg`` is the vertical ground acceleration z'' [m/s2].
    """
    z1dd = -zg - (c1 * z1d + c2 * (z1d - z2d) + k1 * z1 + k2 * (z1 - z2)) / m1
    z2dd = -zg - (c2 * (z2d - z1d) + k2 * (z2 - z1)) / m2
    return z1dd, z2dd


@njit(cache=True)
def roll_angle(a_tr: float, m2: float, h: float, k_phi: float) -> float:
    """Quasi-static roll phi [rad] from (K_phi - m2 g h) phi = m2 a_TR h, Eq. (3)."""
    return m2 * a_tr * h / (k_phi - m2 * G * h)


@njit(cache=True)
def pitch_angle(a_lt: float, m2: float, h: float, k2: float, lf: float, lr: float) -> float:
    """Quasi-static pitch theta [rad] from 2K(lf2 + lr2) theta = m2 a_LT h, K = k2/4, Eq. (5)."""
    return m2 * a_lt * h / (2.0 * (k2 / 4.0) * (lf * lf + lr * lr))


@njit(cache=True)
def tyre_eval(beta: float, w_n: float, p: np.ndarray, want_slope: bool):
    """One tyre: (Fy [N], Fx [N], SAT [N m], dSAT/dbeta [N m/rad], D [N], saturated).

    Eqs. (8)-(10) and (17), the same formulas as :mod:`quakedrive.tyre` fused for speed
    (reciprocals precomputed, sin(2 arctan q) = 2q/(1+q^2)); zero force and zero peak when the
    load ``w_n`` <= 0 (contact lost).  The slope of the self-aligning torque (for the Newton step
    on the steer angle) is computed only if ``want_slope``: d(t Y)/dbeta = t' Y + t Y',
    Y' = D cos(C arctan phi) C phi' / (1 + phi^2), phi' = B (1 - E) + E B / (1 + (B beta)^2).
    """
    if w_n <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    k = p[P_NEWTONS_PER_UNIT]
    w = w_n * p[P_UNITS_PER_NEWTON]  # load in the coefficients' unit
    q = w * p[P_INV_A4]
    bcd = p[P_A3] * (2.0 * q / (1.0 + q * q))  # (9a)
    c = p[P_CLAT]  # (9b)
    d = (p[P_A1] * w + p[P_A2]) * w  # (9c)
    b = bcd * p[P_INV_CLAT] / d  # (9d)
    e = p[P_ELAT]
    bb = b * beta
    phi = bb if e == 0.0 else bb - e * (bb - math.atan(bb))
    ang = c * math.atan(phi)
    y = d * k * math.sin(ang)  # Y(beta) [N], Eq. (8a)
    sat = 1.0 if abs(phi) > p[P_PEAK_PHASE_LAT] else 0.0  # beyond the force peak
    fx = 0.0
    s = p[P_SLIP]
    if s != 0.0:
        bx, cx, dx, _ = longitudinal_coefficients(
            w, p[P_B1], p[P_B2], p[P_B3], p[P_B4], p[P_B5], p[P_CLONG]
        )
        fx = magic_formula(s, bx, cx, dx, p[P_ELONG]) * k
    t0 = p[P_T0]
    ab = abs(beta)
    trail = 0.0
    if ab < p[P_BETA0]:
        trail = t0 * (1.0 - ab * p[P_INV_BETA0])  # t(beta), docs/model.md
    torque = trail * y  # SAT, Eq. (17)
    slope = 0.0
    if want_slope:
        dphi = b if e == 0.0 else b * (1.0 - e) + e * b / (1.0 + bb * bb)
        dy = d * k * math.cos(ang) * c * dphi / (1.0 + phi * phi)
        dtrail = 0.0
        if ab < p[P_BETA0] and beta != 0.0:
            dtrail = -t0 * p[P_INV_BETA0] if beta > 0.0 else t0 * p[P_INV_BETA0]
        slope = dtrail * y + trail * dy
    return -y, fx, torque, slope, d * k, sat


@njit(cache=True)
def solve_loop(u, v, r, h, dw, gxl, gyl, p, aux) -> None:
    """Solve the algebraic loops at one instant.

    Unknowns: the steer angle delta (Eq. 17, through the slip angles 18) and the accelerations
    a_LT, a_TR (Eq. 21) that set the loads (13)-(15).  Each iteration evaluates the four tyres
    at the current (delta, a_LT, a_TR); a_LT, a_TR are updated by fixed point (their loop gain
    is small) and delta by a Newton step on delta - (SAT11 + SAT12)/Kst = 0 (chord method: the
    slope of the first iteration is kept; plain fixed point if the Newton denominator is < 0.5).

    Starting from the values in ``aux`` (warm start), it stops when every unknown changes by
    at most ``tol |x| + atol`` (``tol`` = ``p[P_TOL]``; atol 1e-14 rad and 1e-11 m/s2), or
    after ``p[P_MAXIT]`` iterations (then ``aux[A_CONV] = 0``).  The tyre quantities of the
    last iterate go into ``aux``.

    ``gxl``, ``gyl`` are the ground accelerations in body axes (x'' cos psi + y'' sin psi,
    -x'' sin psi + y'' cos psi) [m/s2], used by the ``relative`` load-transfer option.
    """
    m2 = p[P_M2]
    lf = p[P_LF]
    lr = p[P_LR]
    d = p[P_D]
    kst = p[P_KST]
    tol = p[P_TOL]
    maxit = int(p[P_MAXIT])
    relative = p[P_RELATIVE] != 0.0
    w0f = p[P_W0F] - dw
    w0r = p[P_W0R] - dw
    # the slip angles (18) without the steer angle: fixed during the iteration
    g11, g12, g21, g22 = slip_angles(u, v, r, lf, lr, d, 0.0)
    delta = aux[A_DELTA_NEXT]
    alt = aux[A_ALT]
    atr = aux[A_ATR]
    conv = 0.0
    it = 0
    w11 = w12 = w21 = w22 = 0.0
    fy11 = fy12 = fy21 = fy22 = fx11 = fx12 = fx21 = fx22 = 0.0
    d11 = d12 = d21 = d22 = s11 = s12 = s21 = s22 = 0.0
    fpx11 = fpy11 = fpx12 = fpy12 = 0.0
    delta_used = delta
    inv_den = 1.0
    while it < maxit:
        it += 1
        if relative:  # Eq. (13) as printed: u' - r v = a_LT - gxl, v' + r u = a_TR - gyl
            wtr, wtp = load_transfer(atr - gyl, alt - gxl, m2, h, d, lf, lr)
        else:
            wtr, wtp = load_transfer(atr, alt, m2, h, d, lf, lr)
        w11, w12, w21, w22 = tyre_loads(w0f, w0r, wtp, wtr)  # (14), (15)
        first = it == 1
        fy11, fx11, t11, q11, d11, s11 = tyre_eval(g11 - delta, w11, p, first)
        fy12, fx12, t12, q12, d12, s12 = tyre_eval(g12 - delta, w12, p, first)
        fy21, fx21, _, _, d21, s21 = tyre_eval(g21, w21, p, False)
        fy22, fx22, _, _, d22, s22 = tyre_eval(g22, w22, p, False)
        if first:  # chord Newton: the slope of the first iterate is kept
            den = 1.0 + (q11 + q12) / kst
            if not den > 0.5:
                den = 1.0
            inv_den = 1.0 / den
        resid = (t11 + t12) / kst - delta  # Eq. (17)
        delta_new = delta + resid * inv_den
        cd = math.cos(delta)
        sd = math.sin(delta)
        fpx11 = fx11 * cd - fy11 * sd  # body-axis forces, Eq. (11)
        fpy11 = fx11 * sd + fy11 * cd
        fpx12 = fx12 * cd - fy12 * sd
        fpy12 = fx12 * sd + fy12 * cd
        # rear wheels are not steered (delta_2j = 0): F' = F;  Eq. (21)
        alt_new = ((fpx11 + fpx12) + (fx21 + fx22)) / m2
        atr_new = ((fpy11 + fpy12) + (fy21 + fy22)) / m2
        done = (
            abs(delta_new - delta) <= tol * abs(delta_new) + 1e-14
            and abs(alt_new - alt) <= tol * abs(alt_new) + 1e-11
            and abs(atr_new - atr) <= tol * abs(atr_new) + 1e-11
        )
        delta_used = delta
        delta = delta_new
        alt = alt_new
        atr = atr_new
        if done:
            conv = 1.0
            break
    aux[A_W + 0], aux[A_W + 1], aux[A_W + 2], aux[A_W + 3] = w11, w12, w21, w22
    aux[A_BETA + 0], aux[A_BETA + 1] = g11 - delta_used, g12 - delta_used
    aux[A_BETA + 2], aux[A_BETA + 3] = g21, g22
    aux[A_FY + 0], aux[A_FY + 1], aux[A_FY + 2], aux[A_FY + 3] = fy11, fy12, fy21, fy22
    aux[A_FX + 0], aux[A_FX + 1], aux[A_FX + 2], aux[A_FX + 3] = fx11, fx12, fx21, fx22
    aux[A_DPK + 0], aux[A_DPK + 1], aux[A_DPK + 2], aux[A_DPK + 3] = d11, d12, d21, d22
    aux[A_SAT + 0], aux[A_SAT + 1], aux[A_SAT + 2], aux[A_SAT + 3] = s11, s12, s21, s22
    aux[A_FP + 0], aux[A_FP + 1], aux[A_FP + 2], aux[A_FP + 3] = fpx11, fpy11, fpx12, fpy12
    aux[A_DELTA] = delta_used  # the steer angle the forces were computed with
    aux[A_ALT] = alt  # the body-axis sums of those forces (21)
    aux[A_ATR] = atr
    aux[A_ITER] = it
    aux[A_CONV] = conv
    aux[A_DELTA_NEXT] = delta  # warm start of the next call


@njit(cache=True)
def derivatives(state, gx, gy, gz, p, out, aux) -> None:
    """Time derivative of the state, Eqs. (2), (4), (6), (7), (11) with the loops solved.

    Parameters
    ----------
    state : ndarray (10,)
        u, v, r, psi, X, Y, zeta1, zeta1', zeta2, zeta2' (SI).
    gx, gy, gz : float
        Ground acceleration [m/s2]: longitudinal x'', transverse y'' (to the left of the
        road), vertical z'' (up), in road axes.
    p : ndarray
        Parameters (:func:`pack_parameters`).
    out : ndarray (10,)
        Receives the derivative.
    aux : ndarray (NAUX,)
        Warm start in, derived quantities out (steer angle, loads, slip angles, forces, a_LT,
        a_TR, roll, pitch, ...).
    """
    u = state[S_U]
    v = state[S_V]
    r = state[S_R]
    psi = state[S_PSI]
    z1 = state[S_Z1]
    z1d = state[S_Z1D]
    z2 = state[S_Z2]
    z2d = state[S_Z2D]
    cp = math.cos(psi)
    sp = math.sin(psi)
    gxl = gx * cp + gy * sp  # ground acceleration in body axes (11a)
    gyl = -gx * sp + gy * cp  # (11b)
    h = cg_height(p[P_H0], z2)  # (16)
    dw = vertical_load_change(p[P_K1], p[P_C1], z1, z1d)  # (15)
    solve_loop(u, v, r, h, dw, gxl, gyl, p, aux)
    # body-axis forces of the converged iterate (computed with aux[A_DELTA]); rear not steered
    m2 = p[P_M2]
    alt = aux[A_ALT]
    atr = aux[A_ATR]
    fpx11, fpy11 = aux[A_FP + 0], aux[A_FP + 1]
    fpx12, fpy12 = aux[A_FP + 2], aux[A_FP + 3]
    fpx21, fpy21 = aux[A_FX + 2], aux[A_FY + 2]
    fpx22, fpy22 = aux[A_FX + 3], aux[A_FY + 3]
    out[S_U] = alt + v * r - gxl  # (11a)
    out[S_V] = atr - u * r - gyl  # (11b)
    out[S_R] = yaw_acceleration(
        fpx11, fpx12, fpx21, fpx22, fpy11, fpy12, fpy21, fpy22, p[P_LF], p[P_LR], p[P_D], p[P_IZ]
    )  # (2)
    out[S_PSI] = r  # (4)
    out[S_X] = u * cp - v * sp  # (6a)
    out[S_Y] = u * sp + v * cp  # (6b)
    z1dd, z2dd = vertical_accelerations(
        z1, z1d, z2, z2d, gz, p[P_M1], m2, p[P_K1], p[P_K2], p[P_C1], p[P_C2]
    )  # (7)
    out[S_Z1] = z1d
    out[S_Z1D] = z1dd
    out[S_Z2] = z2d
    out[S_Z2D] = z2dd
    aux[A_H] = h
    aux[A_PHI] = roll_angle(atr, m2, h, p[P_KPHI])  # (3)
    aux[A_THETA] = pitch_angle(alt, m2, h, p[P_K2], p[P_LF], p[P_LR])  # (5)
    beta, vv = body_slip(u, v)
    aux[A_BODY_BETA] = beta
    aux[A_SPEED] = vv
