"""The equations of the vehicle model, one small numba-compatible function each.

Equation numbers are those of Maruyama & Yamazaki (2002); ``docs/model.md`` gives the reading
(axes ISO 8855: x forward, y left, z up; wheel ij: i = 1 front / 2 rear, j = 1 left / 2 right).

The kernel inlines :func:`evaluate` (scalars in, tuples out; :func:`derivatives` is its array
form), which is built from these pieces.  Parameters reach it as
one float64 array ``p`` packed by :func:`pack_parameters` (indices ``P_*``); the solved algebraic
loop and the derived quantities come back in the work array ``aux`` (indices ``A_*``), which also
holds the warm start of the next evaluation.

State layout (the one place it is written; indices ``S_*``, names :data:`STATE_NAMES`):

====  ============  ======  ====================================================================
 0-1  u, v          m/s     velocities relative to the ground, body axes (11a), (11b)
 2-3  r, psi        rad/s,  yaw rate and yaw angle (2), (4)
                    rad
 4-5  X, Y          m       relative position, road axes (6)
 6-9  zeta1,        m, m/s  vertical two-mass model (7)
      zeta1_dot,
      zeta2,
      zeta2_dot
10-11 roll,         rad,    roll angle phi of the sprung mass and its rate (docs/model.md,
      roll_rate     rad/s   "Dynamic roll"); identically 0 with ``roll = "quasi-static"``, where
                            phi is Eq. (3) and lives in ``aux[A_PHI]`` only
12-13 driver_z,     rad s,  the driver's integrator z (docs/driver.md D3) and steering-wheel
      steering_     rad     angle delta_sw (D5); identically 0 in the open loop and before the
      wheel                 driver starts (their derivatives are the kernel's, not evaluate's)
====  ============  ======  ====================================================================

Entries added later go after these (append only: the kernel, the history columns and the
reference all follow this order).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quakedrive import vecmath
from quakedrive.numba_cache import drop_stale_cache
from quakedrive.tyre import (
    LOAD_UNITS,
    G,
    longitudinal_coefficients,
    magic_formula,
    newtons_per_unit,
    peak_phase,
)

drop_stale_cache(__file__, ("tyre.py", "vecmath.py"))

# -- state --------------------------------------------------------------------------------
S_U, S_V, S_R, S_PSI, S_X, S_Y, S_Z1, S_Z1D, S_Z2, S_Z2D, S_PHI, S_PHID = range(12)
S_DZ, S_DSW = 12, 13  # the driver's states (docs/driver.md D3, D5)
NSTATE = 14
STATE_NAMES = (
    "u",
    "v",
    "r",
    "psi",
    "X",
    "Y",
    "zeta1",
    "zeta1_dot",
    "zeta2",
    "zeta2_dot",
    "roll",
    "roll_rate",
    "driver_z",
    "steering_wheel",
)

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
    P_U_REG,
    P_LAMBDA_GAIN,
    P_BCD_PEAK,
    P_FT_MAX,
    P_ROLL_DYN,
    P_IX,
    P_CPHI,
    P_HRC,
) = range(51)
NPARAM = 51

#: Slip-speed floor u_reg [m/s] of the low-speed regularisation of Eqs. (18)-(19): |u| and the
#: wheel speeds V -+ d r/2 below it are replaced by it (docs/model.md, "Low speed").  Exactly
#: inactive (max(x, u_reg) = x) while |u| and both wheel speeds are >= u_reg.
SLIP_SPEED_FLOOR = 1.0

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
A_ALT_NEXT = 39  # next iterate of a_LT [m/s2]: warm start of the next evaluation
A_ATR_NEXT = 40  # next iterate of a_TR [m/s2]: warm start of the next evaluation
A_SLIP = 41  # 4 wheel slip ratios [-]: P_SLIP; under braking eq. (10) inverted (D12), where
#            reported (fill_brake_slips: the kernel's record samples, derivatives)
A_BRAKE_SHORT = 45  # 1 if a wheel's braking share exceeded its peak Dx (10c): demand not met
A_ADEM = 46  # the driver's deceleration demand a_dem [m/s2] (D10), 0 without braking
NAUX = 47


def pack_parameters(
    vehicle,
    loop_tol: float = 1e-12,
    loop_max_iter: int = 50,
    slip_speed_floor: float = SLIP_SPEED_FLOOR,
) -> np.ndarray:
    """The float64 parameter array ``p`` of a :class:`~quakedrive.vehicle.Vehicle`.

    ``slip_speed_floor`` [m/s] is u_reg of the low-speed regularisation (:func:`body_slip`,
    :func:`wheel_slip_angles`).  The last entries are derived for the kernel's step control
    (:func:`lateral_stiffness_bound`) and the no-tension tyre (:func:`vertical_accelerations`).
    """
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
    p[P_U_REG] = slip_speed_floor
    # trace of the (v, r) block of the linear bicycle model per unit tyre cornering stiffness
    # and 1/speed: two tyres at lf, two at lr (docs/model.md, "Step")
    gf = 1.0 / vehicle.m2 + vehicle.lf**2 / vehicle.iz
    gr = 1.0 / vehicle.m2 + vehicle.lr**2 / vehicle.iz
    p[P_LAMBDA_GAIN] = 2.0 * gf + 2.0 * gr
    p[P_BCD_PEAK] = t.a3 * p[P_NEWTONS_PER_UNIT]  # max over load of BCD (9a) [N/rad]
    p[P_FT_MAX] = (vehicle.m1 + vehicle.m2) * G  # static contact force of the 4 tyres [N]
    # dynamic roll (docs/model.md, "Dynamic roll"); unused with roll = "quasi-static"
    p[P_ROLL_DYN] = 1.0 if vehicle.roll == "dynamic" else 0.0
    p[P_IX], p[P_CPHI], p[P_HRC] = vehicle.i_x, vehicle.c_phi, vehicle.h_rc
    return p


# -- the equations ------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def static_loads(m1: float, m2: float, lf: float, lr: float):
    """Static tyre loads W0f, W0r [N], Eq. (12a), (12b)."""
    wb = lf + lr
    return 0.5 * m2 * G * lr / wb + m1 * G / 4.0, 0.5 * m2 * G * lf / wb + m1 * G / 4.0


@njit(cache=True, error_model="numpy")
def load_transfer(a_tr: float, a_lt: float, m2: float, h: float, d: float, lf: float, lr: float):
    """Load transfers Wtr = m2 a_TR h/d, Wtp = m2 a_LT h/(lf+lr) [N], Eq. (13).

    ``a_tr``, ``a_lt`` [m/s2] are the absolute accelerations of Eq. (21) (default reading) or the
    relative ones printed in Eq. (13) (v' + r u, u' - r v).
    """
    return m2 * a_tr * h / d, m2 * a_lt * h / (lf + lr)


@njit(cache=True, error_model="numpy")
def tyre_loads(w0f: float, w0r: float, wtp: float, wtr: float):
    """Tyre loads W11, W12, W21, W22 [N], Eq. (14a)-(14d)."""
    return (
        w0f - (wtp + wtr) / 2.0,
        w0f - (wtp - wtr) / 2.0,
        w0r + (wtp - wtr) / 2.0,
        w0r + (wtp + wtr) / 2.0,
    )


@njit(cache=True, error_model="numpy")
def vertical_load_change(k1: float, c1: float, zeta1: float, zeta1_dot: float) -> float:
    """Per-tyre load change (k1 zeta1 + c1 zeta1')/4 [N], subtracted in Eq. (15)."""
    return (k1 * zeta1 + c1 * zeta1_dot) / 4.0


@njit(cache=True, error_model="numpy")
def cg_height(h0: float, zeta2: float) -> float:
    """c.g. height h = h0 + zeta2 [m], Eq. (16)."""
    return h0 + zeta2


@njit(cache=True, error_model="numpy")
def body_slip(u: float, v: float, u_reg: float = 0.0, lanes=False):
    """Body slip angle beta = arctan(v/|u|) [rad] and speed V = sqrt(u2 + v2) [m/s], Eq. (19).

    Low-speed regularisation (docs/model.md): |u| is replaced by max(|u|, ``u_reg``) [m/s] in
    both, so that the car at standstill (u = v = 0) has beta = 0, V = u_reg.  With |u| >=
    ``u_reg`` (always when ``u_reg`` = 0) the results are bit for bit Eq. (19).  The
    arctangent is :mod:`quakedrive.vecmath`'s (1 ulp), branch-free with ``lanes`` (the lane
    kernel), with branches otherwise: the same number either way.
    """
    ub = max(abs(u), u_reg)
    b = vecmath.atan(v / ub) if lanes else vecmath.atan_scalar(v / ub)
    return b, math.sqrt(ub * ub + v * v)


@njit(cache=True, error_model="numpy")
def slip_angles(
    u: float, v: float, r: float, lf: float, lr: float, d: float, delta: float, u_reg=0.0
):
    """Slip angles beta11, beta12, beta21, beta22 [rad], exact per-wheel form, Eq. (18).

    beta11 = (V beta + lf r)/(V - d r/2) - delta, beta12 = (V beta + lf r)/(V + d r/2) - delta,
    beta21 = (V beta - lr r)/(V - d r/2),         beta22 = (V beta - lr r)/(V + d r/2),
    with the low-speed floor ``u_reg`` [m/s] of :func:`body_slip` and
    :func:`wheel_slip_angles`.
    """
    beta, vv = body_slip(u, v, u_reg)
    return wheel_slip_angles(beta, vv, r, lf, lr, d, delta, u_reg)


@njit(cache=True, error_model="numpy")
def wheel_slip_angles(
    beta: float, vv: float, r: float, lf: float, lr: float, d: float, delta, u_reg=0.0
):
    """Eq. (18) from the body slip angle ``beta`` [rad] and speed ``vv`` [m/s] of Eq. (19).

    The wheel speeds V -+ d r/2 in the denominators are floored at ``u_reg`` [m/s] (low-speed
    regularisation, docs/model.md): a wheel at standstill, or one turning backwards about the
    c.g. (|r| > 2V/d), has a finite slip angle.  Inactive while both are >= ``u_reg``.
    """
    vb = vv * beta
    half = d * r / 2.0
    left = max(vv - half, u_reg)
    right = max(vv + half, u_reg)
    front = vb + lf * r
    rear = vb - lr * r
    return front / left - delta, front / right - delta, rear / left, rear / right


#: below this |x| [rad] :func:`sin_cos` uses its Taylor polynomials
SINCOS_SMALL = 0.25


@njit(cache=True, error_model="numpy")
def sin_cos(x: float):
    """(sin x, cos x), by Taylor polynomials for |x| < ``SINCOS_SMALL``, else by libm.

    The steer angle (17) and, mostly, the yaw angle are small, and the two libm calls per
    rotation (Eq. 11, Eq. 6) are a large part of the cost of an evaluation.  For |x| < 0.25
    the truncation error is below x^13/13! (sin) and x^14/14! (cos), i.e. < 1e-17 relative:
    the polynomials agree with libm to the last bit or two (tested).  A NaN takes the libm
    path and stays NaN.
    """
    if abs(x) < SINCOS_SMALL:
        x2 = x * x
        s = x2 * (
            -1.0 / 6.0
            + x2
            * (
                1.0 / 120.0
                + x2
                * (
                    -1.0 / 5040.0
                    + x2 * (1.0 / 362880.0 + x2 * (-1.0 / 39916800.0 + x2 / 6227020800.0))
                )
            )
        )
        c = x2 * (
            1.0 / 24.0
            + x2
            * (
                -1.0 / 720.0
                + x2
                * (
                    1.0 / 40320.0
                    + x2 * (-1.0 / 3628800.0 + x2 * (1.0 / 479001600.0 - x2 / 87178291200.0))
                )
            )
        )
        return x + x * s, 1.0 - 0.5 * x2 + x2 * c
    return math.sin(x), math.cos(x)


@njit(cache=True, error_model="numpy")
def body_forces(fx: float, fy: float, delta: float):
    """Tyre forces in body axes F'x = Fx cos d - Fy sin d, F'y = Fx sin d + Fy cos d (Eq. 11)."""
    c = math.cos(delta)
    s = math.sin(delta)
    return fx * c - fy * s, fx * s + fy * c


@njit(cache=True, error_model="numpy")
def yaw_acceleration(
    fpx11, fpx12, fpx21, fpx22, fpy11, fpy12, fpy21, fpy22, lf, lr, d, iz
) -> float:
    """Yaw acceleration r' [rad/s2], Eq. (2).

    Iz r' = (F'y11 + F'y12) lf - (F'y21 + F'y22) lr + (-F'x11 + F'x12) d/2 + (-F'x21 + F'x22) d/2
    """
    m = (fpy11 + fpy12) * lf - (fpy21 + fpy22) * lr
    m = m + (-fpx11 + fpx12) * (d / 2.0) + (-fpx21 + fpx22) * (d / 2.0)
    return m / iz


@njit(cache=True, error_model="numpy")
def vertical_accelerations(z1, z1d, z2, z2d, zg, m1, m2, k1, k2, c1, c2, ft_max=np.inf):
    """zeta1'', zeta2'' [m/s2] of the two-mass vertical model, Eq. (7a), (7b).

    ``zg`` is the vertical ground acceleration z'' [m/s2].  The tyres carry no tension: their
    force change k1 zeta1 + c1 zeta1' [N] (positive when it unloads them) is capped at
    ``ft_max``, the static contact force of the four tyres (m1 + m2) g, at which the contact
    force is zero and the wheels leave the road (docs/model.md, "Lift-off").  Below the cap
    (every run whose tyres stay on the road) the expression is Eq. (7a) as printed.
    """
    ft = k1 * z1 + c1 * z1d
    if ft <= ft_max:
        z1dd = -zg - (c1 * z1d + c2 * (z1d - z2d) + k1 * z1 + k2 * (z1 - z2)) / m1
    else:  # airborne: no contact force, the wheels feel the suspension and gravity only
        z1dd = -zg - (ft_max + c2 * (z1d - z2d) + k2 * (z1 - z2)) / m1
    z2dd = -zg - (c2 * (z2d - z1d) + k2 * (z2 - z1)) / m2
    return z1dd, z2dd


@njit(cache=True, error_model="numpy", forceinline=True)
def lateral_stiffness_bound(u, v, r, wmax, p) -> float:
    """Upper bound [1/s] on the fastest decay rate of the lateral and yaw modes at a state.

    For the linear bicycle model the (v, r) block of the Jacobian is -(1/U) D S with
    D = diag(1/m2, 1/Iz) and S the symmetric positive semi-definite matrix of the axle
    cornering stiffnesses; its eigenvalues are real, <= 0, and their magnitudes sum to the
    trace sum_ij C_ij (1/m2 + l_i^2/Iz) / U_ij.  The bound takes every tyre at the largest
    cornering stiffness BCD (9a) at load ``wmax`` [N] (BCD rises with load up to W = a4, then
    a3 is its peak; the Magic Formula's slope is largest at zero slip) and every wheel at the
    smallest regularised wheel speed of (18).  Steering compliance (17) only lowers it.
    """
    w = wmax * p[P_UNITS_PER_NEWTON]
    q = w * p[P_INV_A4]
    c = p[P_BCD_PEAK] * (2.0 * q / (1.0 + q * q) if q < 1.0 else 1.0)  # sin(2 atan q)
    u_reg = p[P_U_REG]
    ub = max(abs(u), u_reg)
    den = max(math.sqrt(ub * ub + v * v) - 0.5 * p[P_D] * abs(r), u_reg)
    return c * p[P_LAMBDA_GAIN] / den


@njit(cache=True, error_model="numpy")
def roll_angle(a_tr: float, m2: float, h: float, k_phi: float) -> float:
    """Quasi-static roll phi [rad] from (K_phi - m2 g h) phi = m2 a_TR h, Eq. (3)."""
    return m2 * a_tr * h / (k_phi - m2 * G * h)


@njit(cache=True, error_model="numpy")
def roll_acceleration(phi, phi_dot, a_tr, m2, h_r, k_phi, c_phi, i_x) -> float:
    """Roll acceleration phi'' [rad/s2] of the sprung mass about the roll axis.

    I_x phi'' + c_phi phi' + (K_phi - m2 g h_r) phi = m2 a_TR h_r (docs/model.md, "Dynamic
    roll"; Gillespie 1992, Sec. 8; Pacejka 2012, Sec. 1.3), ``h_r`` [m] the c.g. height over
    the roll axis, ``i_x`` [kg m2] the roll inertia about that axis.  With phi'' = phi' = 0 it
    is Eq. (3) with h -> h_r.
    """
    return (m2 * a_tr * h_r - c_phi * phi_dot - (k_phi - m2 * G * h_r) * phi) / i_x


@njit(cache=True, error_model="numpy")
def roll_moment_transfer(phi, phi_dot, m2, h_r, k_phi, c_phi, d) -> float:
    """Lateral load transfer [N] of the roll moment with dynamic roll (sans the geometric part).

    ((K_phi - m2 g h_r) phi + c_phi phi') / d: the suspension roll moment less the moment of
    the c.g.'s lateral shift, which Eq. (13) leaves out; with the geometric part m2 a_TR (h -
    h_r)/d the total is (m2 a_TR h - I_x phi'')/d, exactly Eq. (13) when phi'' = 0.
    """
    return ((k_phi - m2 * G * h_r) * phi + c_phi * phi_dot) / d


@njit(cache=True, error_model="numpy")
def pitch_angle(a_lt: float, m2: float, h: float, k2: float, lf: float, lr: float) -> float:
    """Quasi-static pitch theta [rad] from 2K(lf2 + lr2) theta = m2 a_LT h, K = k2/4, Eq. (5)."""
    return m2 * a_lt * h / (2.0 * (k2 / 4.0) * (lf * lf + lr * lr))


@njit(cache=True, error_model="numpy", forceinline=True)
def tyre_eval_full(
    beta: float, w_n: float, p: np.ndarray, want_slope: bool, with_slip=True, curved=True
):
    """One tyre with the slopes for the Newton step of :func:`solve_loop`.

    Returns ``(Fy [N], Fx [N], SAT [N m], dSAT/dbeta [N m/rad], D [N], saturated,
    dY/dbeta [N/rad], dY/dW [-], dFx/dW [-], dSAT/dW [m])``.

    Eqs. (8)-(10) and (17), the same formulas as :mod:`quakedrive.tyre` fused for speed
    (reciprocals precomputed, sin(2 arctan q) = 2q/(1+q^2)); zero force and zero peak when the
    load ``w_n`` <= 0 (contact lost: everything is computed and the outputs replaced by zeros
    with selects, no early return, so that the lane loops have no branch; LLVM's cost model
    counts the work under a branch at half its cost in scalar code and kept the flat form's
    iteration loop scalar for it, docs/performance.md).  The slopes are computed only if
    ``want_slope`` (they only steer the iteration, not its solution): with ang = C arctan(phi),
    phi(B beta) of Eq. (8a) and cos(ang) = +-sqrt(1 - sin^2 ang) (negative beyond the force peak),

    - Y' = dY/dbeta = D cos(ang) C phi' / (1 + phi^2), phi' = B (1 - E) + E B / (1 + (B beta)^2);
    - dSAT/dbeta = t' Y + t Y';
    - dY/dW = (D'/D) Y + Y' beta (B'/B) (the load enters D (9c) and B = BCD/(C D) (9a, 9d)),
      D'/D = (2 a1 W + a2)/((a1 W + a2) W), BCD'/BCD = (1 - q^2)/((1 + q^2) W), q = W/a4;
    - dFx/dW likewise from Eq. (10) (nonzero only with a slip ratio); dSAT/dW = t dY/dW.

    The arctangent and sine are :mod:`quakedrive.vecmath`'s (1-2 ulp from libm's) in both
    kernels, so that the scalar and the lane kernel give the same numbers; the sine is
    :func:`~quakedrive.vecmath.sin_within_pi` (|C arctan phi| < pi: C <= 2, checked by
    :class:`~quakedrive.vehicle.TyreParams`).  ``with_slip`` =
    False is the lane kernel's form: the longitudinal force of a fixed slip ratio left out
    (Fx = 0, as with ``P_SLIP`` = 0; the lane kernel runs only without one: no libm call
    (exp) is left in its vector loop) and the branch-free arctangent.  ``curved`` = False
    (the lane kernel's form for a tyre whose curvature factor E is 0, ``lanes.run_batch_lanes``
    checks) takes E as the constant 0: phi = B beta as with the run-time E = 0, the same
    number, but the compiler then leaves out the arctangent of B beta that branch-free code
    would compute and throw away (a fifth of an iteration, docs/performance.md).
    """
    k = p[P_NEWTONS_PER_UNIT]
    w = w_n * p[P_UNITS_PER_NEWTON]  # load in the coefficients' unit
    q = w * p[P_INV_A4]
    c = p[P_CLAT]  # (9b)
    d = (p[P_A1] * w + p[P_A2]) * w  # (9c)
    qq = 1.0 + q * q
    # B = BCD/(C D) (9d), BCD = a3 sin(2 arctan q) = a3 2q/(1 + q^2) (9a): one division
    b = p[P_A3] * (2.0 * q) * p[P_INV_CLAT] / (qq * d)
    e = p[P_ELAT] if curved else 0.0
    bb = b * beta
    if with_slip:  # the scalar kernel: vecmath's arctangent with branches (the same numbers)
        phi = bb if e == 0.0 else bb - e * (bb - vecmath.atan_scalar(bb))
        sn = vecmath.sin_within_pi(c * vecmath.atan_scalar(phi))
    else:  # branch-free, vectorisable (the lane kernel)
        phi = bb if e == 0.0 else bb - e * (bb - vecmath.atan(bb))
        sn = vecmath.sin_within_pi(c * vecmath.atan(phi))
    y = d * k * sn  # Y(beta) [N], Eq. (8a)
    beyond = abs(phi) > p[P_PEAK_PHASE_LAT]
    sat = 1.0 if beyond else 0.0  # beyond the force peak
    fx = 0.0
    s = p[P_SLIP] if with_slip else 0.0
    if s != 0.0 and w_n > 0.0:  # (tyre.py divides by D(W): no load, no call)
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
    slope = dy = dyw = dfxw = dsatw = 0.0
    if want_slope:
        cs = math.sqrt(max(0.0, 1.0 - sn * sn))
        if beyond:
            cs = -cs
        dphi = b if e == 0.0 else b * (1.0 - e) + e * b / (1.0 + bb * bb)
        dy = d * k * cs * c * dphi / (1.0 + phi * phi)
        dtrail = 0.0
        if ab < p[P_BETA0] and beta != 0.0:
            dtrail = -t0 * p[P_INV_BETA0] if beta > 0.0 else t0 * p[P_INV_BETA0]
        slope = dtrail * y + trail * dy
        dd_d = (2.0 * p[P_A1] * w + p[P_A2]) / d  # D'/D [1/unit]
        db_b = (1.0 - q * q) / (qq * w) - dd_d  # B'/B [1/unit]
        dyw = (dd_d * y + dy * beta * db_b) * p[P_UNITS_PER_NEWTON]
        dsatw = trail * dyw
        if s != 0.0 and w_n > 0.0:
            dfxw = _longitudinal_load_slope(s, w, p) * p[P_UNITS_PER_NEWTON] * k
    on = w_n > 0.0  # contact: otherwise zero force and zero peak (selects: no branch)
    return (
        -y if on else 0.0,
        fx if on else 0.0,
        torque if on else 0.0,
        slope if on else 0.0,
        d * k if on else 0.0,
        sat if on else 0.0,
        dy if on else 0.0,
        dyw if on else 0.0,
        dfxw if on else 0.0,
        dsatw if on else 0.0,
    )


@njit(cache=True, error_model="numpy", forceinline=True)
def _longitudinal_load_slope(s: float, w: float, p: np.ndarray) -> float:
    """d/dW of the longitudinal Magic Formula (8a), (10) at slip ratio s [unit/unit].

    BCD = (b3 W^2 + b4 W) exp(-b5 W), D = (b1 W + b2) W, B = BCD/(C D): with ang = C arctan(phi),
    dy/dW = D' sin(ang) + D cos(ang) C/(1 + phi^2) dphi/dB B', dphi/dB = s (1 - E + E/(1+(Bs)^2)).
    """
    b1, b2, b3, b4, b5 = p[P_B1], p[P_B2], p[P_B3], p[P_B4], p[P_B5]
    cx = p[P_CLONG]
    e = p[P_ELONG]
    bx, _, dx, bcd = longitudinal_coefficients(w, b1, b2, b3, b4, b5, cx)
    bs = bx * s
    phi = bs if e == 0.0 else bs - e * (bs - math.atan(bs))
    ang = cx * math.atan(phi)
    dd = 2.0 * b1 * w + b2
    dbcd = (2.0 * b3 * w + b4) * math.exp(-b5 * w) - b5 * bcd
    db = bx * (dbcd / bcd - dd / dx)
    dphi_db = s * (1.0 - e + e / (1.0 + bs * bs))
    return dd * math.sin(ang) + dx * math.cos(ang) * cx / (1.0 + phi * phi) * dphi_db * db


@njit(cache=True, error_model="numpy")
def tyre_eval(beta: float, w_n: float, p: np.ndarray, want_slope: bool):
    """One tyre: (Fy [N], Fx [N], SAT [N m], dSAT/dbeta [N m/rad], D [N], saturated).

    :func:`tyre_eval_full` without the slopes dY/dbeta, dY/dW, dFx/dW.
    """
    fy, fx, torque, slope, dpk, sat, _, _, _, _ = tyre_eval_full(beta, w_n, p, want_slope)
    return fy, fx, torque, slope, dpk, sat


@njit(cache=True, error_model="numpy", forceinline=True)
def brake_wheel(f_dem: float, w_n: float, w_sum: float, p):
    """One wheel's braking force under the driver's demand (docs/driver.md D11, D13).

    ``f_dem`` = -m2 a_dem [N] is the total longitudinal force demanded, shared in proportion
    to the wheel's load ``w_n`` among the loaded wheels (``w_sum`` = sum of max(W, 0)) [N]:
    the ideal distribution, equal friction use on every wheel (D11).  The share is limited by
    the longitudinal peak Dx = (b1 W + b2) W of eq. (10c) (an anti-lock brake holds the wheel
    at its peak slip).  Returns ``(Fx [N], ellipse, dFx/dW [-], short)``: ``ellipse`` =
    sqrt(1 - (Fx/Dx)^2), the factor of the friction ellipse on the lateral force (D13);
    ``dFx/dW`` the slope for the Newton step of :func:`solve_loop`; ``short`` = 1 when the
    share exceeded Dx (the demand is not met), or no wheel touches the road.
    """
    if w_sum <= 0.0:
        return 0.0, 1.0, 0.0, 1.0
    if w_n <= 0.0:
        return 0.0, 1.0, 0.0, 0.0  # a lifted wheel gets no share (its load is 0)
    k = p[P_NEWTONS_PER_UNIT]
    w = w_n * p[P_UNITS_PER_NEWTON]
    dx = (p[P_B1] * w + p[P_B2]) * w * k  # (10c) [N]
    f = f_dem * w_n / w_sum  # (D11)
    if dx <= 0.0:
        return 0.0, 0.0, 0.0, 1.0
    if abs(f) >= dx:  # held at the peak of eq. (10)
        short = 1.0 if abs(f) > dx else 0.0
        slope = 2.0 * p[P_B1] * w + p[P_B2]  # dDx/dW [-]
        if f < 0.0:
            return -dx, 0.0, -slope, short
        return dx, 0.0, slope, short
    q = f / dx
    return f, math.sqrt(1.0 - q * q), f_dem / w_sum, 0.0


@njit(cache=True, error_model="numpy", forceinline=True)
def brake_slip(fx_n: float, w_n: float, p) -> float:
    """Slip ratio [-] at which eq. (10) gives ``fx_n`` [N] on its rising branch (D12).

    With the fraction q = |Fx|/Dx <= 1 of the peak (10c): the phase of eq. (8a) must be
    phi = tan(arcsin(q)/C); for E = 0 it is phi = B s, else phi = z - E (z - arctan z) with
    z = B s, solved by Newton's method (dphi/dz = 1 - E + E/(1 + z^2) > 0 for E < 1: monotone)
    to 1e-15 relative.  Negative Fx (braking) gives a negative slip; 0 for zero force or load.
    """
    if fx_n == 0.0 or w_n <= 0.0:
        return 0.0
    k = p[P_NEWTONS_PER_UNIT]
    w = w_n * p[P_UNITS_PER_NEWTON]
    bx, cx, dx, _ = longitudinal_coefficients(
        w, p[P_B1], p[P_B2], p[P_B3], p[P_B4], p[P_B5], p[P_CLONG]
    )
    q = min(1.0, abs(fx_n) / (dx * k))
    phi = math.tan(math.asin(q) / cx)
    e = p[P_ELONG]
    z = phi
    if e != 0.0:
        for _ in range(50):
            dz = (z - e * (z - math.atan(z)) - phi) / (1.0 - e + e / (1.0 + z * z))
            z -= dz
            if abs(dz) <= 1e-15 * abs(z):
                break
    s = z / bx
    return -s if fx_n < 0.0 else s


@njit(cache=True, error_model="numpy", forceinline=True)
def fill_brake_slips(aux, p) -> None:
    """Under braking (``aux[A_ADEM]`` != 0) write the slip ratio of each wheel that delivers
    its force ``aux[A_FX + i]`` at its load (D12, :func:`brake_slip`) into ``aux[A_SLIP + i]``.

    An output only (the force is the demand's share), so the kernel computes it where it is
    reported, at the record samples, not at every RK4 stage; without braking ``aux[A_SLIP]``
    keeps the fixed slip ratio :func:`evaluate` puts there.
    """
    if aux[A_ADEM] != 0.0:
        for i in range(4):
            aux[A_SLIP + i] = brake_slip(aux[A_FX + i], aux[A_W + i], p)


@njit(cache=True, error_model="numpy", forceinline=True)
def solve_loop(
    beta, vv, r, h, dw, gxl, gyl, p, delta0, alt0, atr0, wsus=0.0, delta_d=0.0, a_dem=0.0
):
    """Solve the algebraic loops at one instant.

    Unknowns x = (delta, a_LT, a_TR): the steer angle of Eq. (17) (through the slip angles 18)
    and the accelerations of Eq. (21) that set the loads (13)-(15).  Residuals::

        R_delta = delta_d + (SAT11 + SAT12)/Kst - delta                       (17), (D7)
        R_LT = sum F'x / m2 - a_LT,   R_TR = sum F'y / m2 - a_TR               (21), (11)

    with F' the body-axis forces (rear wheels not steered) of the tyres evaluated at x.  Each
    iteration evaluates the four tyres at the current x and takes a chord Newton step
    x <- x - J^-1 R, J the 3 x 3 Jacobian of R at the first iterate (analytic, from the tyre
    slopes of :func:`tyre_eval_full` and dW/da of (13)-(14)).  When J is badly conditioned
    (the Newton denominator of (17) 1 + (dSAT11 + dSAT12)/dbeta / Kst < 0.5, or det(-J) <
    0.25) the step is the plain fixed point x <- x + R.

    Starting from the warm start (``delta0`` [rad], ``alt0``, ``atr0`` [m/s2]), it stops
    when the step on delta is at most ``tol |delta| + 1e-14`` rad and the forces reproduce the
    accelerations that set the loads, |R_LT|, |R_TR| <= ``tol |sum F'/m2| + 1e-11`` m/s2
    (``tol`` = ``p[P_TOL]``), or after ``p[P_MAXIT]`` iterations (then ``conv = 0``).

    Returns ``(delta, a_LT, a_TR, W, beta, Fy, Fx, D, sat, iterations, conv, F'_front,
    next, short)``: the steer angle the tyres of the last iterate were evaluated at,
    the force sums (21) of that iterate (so the derivatives are consistent with the forces),
    4-tuples per wheel (11, 12, 21, 22) of loads (15), slip angles (18), forces, peaks D and
    saturation flags, (F'x11, F'y11, F'x12, F'y12), the next iterate (delta, a_LT, a_TR)
    (the warm start of the next call) and the flag ``short`` (braking demand not met).
    ``p`` is the packed parameters as an array or (in the kernel) a tuple.

    Braking (``a_dem`` [m/s2] != 0, docs/driver.md D10-D13): the longitudinal forces are the
    demanded shares -m2 a_dem W_ij / sum W of the loads of the current iterate, each limited
    by its peak Dx (10c) (:func:`brake_wheel`), and Fy and SAT are scaled by the friction
    ellipse sqrt(1 - (Fx/Dx)^2).  The slip ratio that delivers each force (D12) is an
    output only, computed where it is reported (:func:`fill_brake_slips`).
    ``a_dem`` = 0 is the paper's path (fixed slip ratio ``P_SLIP``), operation for operation.

    ``gxl``, ``gyl`` are the ground accelerations in body axes (x'' cos psi + y'' sin psi,
    -x'' sin psi + y'' cos psi) [m/s2], used by the ``relative`` load-transfer option.

    With dynamic roll (``p[P_ROLL_DYN]``) the transverse transfer is m2 a_TR h_rc / d + ``wsus``
    (:func:`roll_moment_transfer`, h_rc the roll-centre height) instead of Eq. (13)'s m2 a_TR
    h / d; the quasi-static path is Eq. (13) operation for operation.

    ``delta_d`` [rad] is the driver's road-wheel steer delta_sw / i_s (docs/driver.md D7): the
    wheels turn by it plus the compliance twist; fixed during the iteration, so the Jacobian is
    unchanged.  0.0 (open loop) gives Eq. (17) exactly (0.0 + x == x).
    """
    g11, g12, g21, g22, w0f, w0r, pl, pt = loop_setup(beta, vv, r, h, dw, p)
    maxit = int(p[P_MAXIT])
    delta = delta0
    alt = alt0
    atr = atr0
    conv = 0.0
    it = 0
    w11 = w12 = w21 = w22 = 0.0
    fy11 = fy12 = fy21 = fy22 = fx11 = fx12 = fx21 = fx22 = 0.0
    d11 = d12 = d21 = d22 = s11 = s12 = s21 = s22 = 0.0
    fpx11 = fpy11 = fpx12 = fpy12 = 0.0
    alt_sum = atr_sum = 0.0
    delta_used = delta
    # -J^-1 (fixed point: identity)
    i11 = i22 = i33 = 1.0
    i12 = i13 = i21 = i23 = i31 = i32 = 0.0
    short = 0.0
    while it < maxit:
        it += 1
        (
            delta, alt, atr, i11, i12, i13, i21, i22, i23, i31, i32, i33, done, delta_used,
            alt_sum, atr_sum, w11, w12, w21, w22, fy11, fy12, fy21, fy22, fx11, fx12, fx21,
            fx22, d11, d12, d21, d22, s11, s12, s21, s22, fpx11, fpy11, fpx12, fpy12, short,
        ) = loop_iteration(
            g11, g12, g21, g22, w0f, w0r, pl, pt, h, gxl, gyl, wsus, delta_d, a_dem,
            delta, alt, atr, i11, i12, i13, i21, i22, i23, i31, i32, i33, it == 1, p,
        )  # fmt: skip
        if done:
            conv = 1.0
            break
    return (
        delta_used,  # the steer angle the forces were computed with
        alt_sum,  # the body-axis sums of those forces (21)
        atr_sum,
        (w11, w12, w21, w22),
        (g11 - delta_used, g12 - delta_used, g21, g22),
        (fy11, fy12, fy21, fy22),
        (fx11, fx12, fx21, fx22),
        (d11, d12, d21, d22),
        (s11, s12, s21, s22),
        float(it),
        conv,
        (fpx11, fpy11, fpx12, fpy12),
        (delta, alt, atr),  # the next iterate: warm start of the next call
        short,
    )


@njit(cache=True, error_model="numpy", forceinline=True)
def loop_setup(beta, vv, r, h, dw, p):
    """What :func:`solve_loop` keeps fixed during its iteration: the slip angles (18) without
    the steer angle, the static loads less the vertical change (15) and the load slopes
    dW/da_LT = pl (-1, -1, +1, +1), dW/da_TR = pt (-1, +1, -1, +1) of (13), (14) (with dynamic
    roll only the roll-centre part depends on a_TR).  Returns ``(g11, g12, g21, g22, w0f,
    w0r, pl, pt)``."""
    m2 = p[P_M2]
    lf = p[P_LF]
    lr = p[P_LR]
    d = p[P_D]
    w0f = p[P_W0F] - dw
    w0r = p[P_W0R] - dw
    pl = 0.5 * m2 * h / (lf + lr)
    if p[P_ROLL_DYN] != 0.0:
        pt = 0.5 * m2 * p[P_HRC] / d
    else:
        pt = 0.5 * m2 * h / d
    g11, g12, g21, g22 = wheel_slip_angles(beta, vv, r, lf, lr, d, 0.0, p[P_U_REG])
    return g11, g12, g21, g22, w0f, w0r, pl, pt


@njit(cache=True, error_model="numpy", forceinline=True)
def loop_iteration(
    g11, g12, g21, g22, w0f, w0r, pl, pt, h, gxl, gyl, wsus, delta_d, a_dem,
    delta, alt, atr, i11, i12, i13, i21, i22, i23, i31, i32, i33, first, p, with_slip=True,
    curved=True,
):  # fmt: skip
    """One chord-Newton iteration of :func:`solve_loop` at the iterate (delta, a_LT, a_TR):
    the loads (13)-(15), the four tyres, the body-axis forces (11), the residuals of (17),
    (21) and the step with -J^-1 (``i11`` ... ``i33``), which the first iteration (``first``)
    computes from the analytic Jacobian (identity when it is badly conditioned) and later
    ones pass through.  Branch-free but for ``first`` and the braking switch (``a_dem``), which
    are the same in every lane of the lane kernel; so it vectorises.

    Returns ``(delta, a_LT, a_TR)`` of the next iterate, the nine entries of -J^-1, ``done``
    (the convergence test of :func:`solve_loop`), the steer angle the tyres were evaluated at,
    the force sums (21), then per wheel (11, 12, 21, 22) the loads, Fy, Fx, peaks D,
    saturation flags, (F'x11, F'y11, F'x12, F'y12) and ``short`` (braking demand not met).
    """
    m2 = p[P_M2]
    d = p[P_D]
    kst = p[P_KST]
    tol = p[P_TOL]
    relative = p[P_RELATIVE] != 0.0
    roll = p[P_ROLL_DYN] != 0.0
    hrc = p[P_HRC]
    braking = a_dem != 0.0
    f_dem = -m2 * a_dem  # total longitudinal force demanded [N] (D11)
    short = 0.0
    if relative:  # Eq. (13) as printed: u' - r v = a_LT - gxl, v' + r u = a_TR - gyl
        wtr, wtp = load_transfer(atr - gyl, alt - gxl, m2, h, d, p[P_LF], p[P_LR])
    else:
        wtr, wtp = load_transfer(atr, alt, m2, h, d, p[P_LF], p[P_LR])
    if roll:  # dynamic roll: roll-centre part + roll moment (relative excluded, vehicle.py)
        wtr = m2 * atr * hrc / d + wsus
    w11, w12, w21, w22 = tyre_loads(w0f, w0r, wtp, wtr)  # (14), (15)
    fy11, fx11, t11, q11, d11, s11, y11, yw11, xw11, tw11 = tyre_eval_full(
        g11 - delta, w11, p, first, with_slip, curved
    )
    fy12, fx12, t12, q12, d12, s12, y12, yw12, xw12, tw12 = tyre_eval_full(
        g12 - delta, w12, p, first, with_slip, curved
    )
    fy21, fx21, _, _, d21, s21, _, yw21, xw21, _ = tyre_eval_full(
        g21, w21, p, first, with_slip, curved
    )
    fy22, fx22, _, _, d22, s22, _, yw22, xw22, _ = tyre_eval_full(
        g22, w22, p, first, with_slip, curved
    )
    if braking:  # the demand's shares replace the fixed slip ratio (D11), ellipse (D13)
        wsum = max(w11, 0.0) + max(w12, 0.0) + max(w21, 0.0) + max(w22, 0.0)
        fx11, e11, xw11, sh11 = brake_wheel(f_dem, w11, wsum, p)
        fx12, e12, xw12, sh12 = brake_wheel(f_dem, w12, wsum, p)
        fx21, e21, xw21, sh21 = brake_wheel(f_dem, w21, wsum, p)
        fx22, e22, xw22, sh22 = brake_wheel(f_dem, w22, wsum, p)
        short = max(max(sh11, sh12), max(sh21, sh22))
        fy11 *= e11
        fy12 *= e12
        fy21 *= e21
        fy22 *= e22
        t11 *= e11  # SAT = t Y with the reduced Y
        t12 *= e12
        if first:  # the slopes at fixed ellipse factors (the chord Jacobian may be rough)
            q11 *= e11
            q12 *= e12
            y11 *= e11
            y12 *= e12
            yw11 *= e11
            yw12 *= e12
            yw21 *= e21
            yw22 *= e22
            tw11 *= e11
            tw12 *= e12
    sd, cd = vecmath.sin_cos(delta)
    fpx11 = fx11 * cd - fy11 * sd  # body-axis forces, Eq. (11)
    fpy11 = fx11 * sd + fy11 * cd
    fpx12 = fx12 * cd - fy12 * sd
    fpy12 = fx12 * sd + fy12 * cd
    if first:  # chord Newton: the Jacobian of the first iterate is kept
        den = 1.0 + (q11 + q12) / kst
        # -J: row delta
        j11 = den
        j12 = -pl * (-tw11 - tw12) / kst
        j13 = -pt * (-tw11 + tw12) / kst
        # d F'/d W per wheel (Fy = -Y): front F'x: Fx' cos + Y' sin, F'y: Fx' sin - Y' cos
        ax11 = xw11 * cd + yw11 * sd
        ax12 = xw12 * cd + yw12 * sd
        ay11 = xw11 * sd - yw11 * cd
        ay12 = xw12 * sd - yw12 * cd
        # rows a_LT, a_TR; d F'/d delta = (-F'y - Y' sin d, F'x + Y' cos d) per front wheel
        j21 = ((fpy11 + fpy12) + (y11 + y12) * sd) / m2
        j22 = 1.0 - pl * (-ax11 - ax12 + xw21 + xw22) / m2
        j23 = -pt * (-ax11 + ax12 - xw21 + xw22) / m2
        j31 = (-(fpx11 + fpx12) - (y11 + y12) * cd) / m2
        j32 = -pl * (-ay11 - ay12 - yw21 - yw22) / m2
        j33 = 1.0 - pt * (-ay11 + ay12 + yw21 - yw22) / m2
        c11 = j22 * j33 - j23 * j32
        c12 = j13 * j32 - j12 * j33
        c13 = j12 * j23 - j13 * j22
        det = j11 * c11 + j21 * c12 + j31 * c13
        if den > 0.5 and det > 0.25:
            inv = 1.0 / det
            i11 = c11 * inv
            i12 = c12 * inv
            i13 = c13 * inv
            i21 = (j23 * j31 - j21 * j33) * inv
            i22 = (j11 * j33 - j13 * j31) * inv
            i23 = (j13 * j21 - j11 * j23) * inv
            i31 = (j21 * j32 - j22 * j31) * inv
            i32 = (j12 * j31 - j11 * j32) * inv
            i33 = (j11 * j22 - j12 * j21) * inv
    r1 = delta_d + (t11 + t12) / kst - delta  # Eq. (17) with the driver's steer (D7)
    # rear wheels are not steered (delta_2j = 0): F' = F;  Eq. (21)
    alt_sum = ((fpx11 + fpx12) + (fx21 + fx22)) / m2
    atr_sum = ((fpy11 + fpy12) + (fy21 + fy22)) / m2
    r2 = alt_sum - alt
    r3 = atr_sum - atr
    step = i11 * r1 + i12 * r2 + i13 * r3
    done = (
        (abs(step) <= tol * abs(delta + step) + 1e-14)
        & (abs(r2) <= tol * abs(alt_sum) + 1e-11)
        & (abs(r3) <= tol * abs(atr_sum) + 1e-11)
    )
    return (
        delta + step,
        alt + (i21 * r1 + i22 * r2 + i23 * r3),
        atr + (i31 * r1 + i32 * r2 + i33 * r3),
        i11, i12, i13, i21, i22, i23, i31, i32, i33, done, delta,
        alt_sum, atr_sum, w11, w12, w21, w22, fy11, fy12, fy21, fy22, fx11, fx12, fx21, fx22,
        d11, d12, d21, d22, s11, s12, s21, s22, fpx11, fpy11, fpx12, fpy12, short,
    )  # fmt: skip


@njit(cache=True, error_model="numpy", forceinline=True)
def evaluate(
    u,
    v,
    r,
    psi,
    z1,
    z1d,
    z2,
    z2d,
    phi,
    phid,
    gx,
    gy,
    gz,
    p,
    delta0,
    alt0,
    atr0,
    delta_d=0.0,
    a_dem=0.0,
):
    """Time derivative of the state with the loops solved, on scalars (the kernel's form).

    Eqs. (2), (4), (6), (7), (11), (16), (15), (19) around :func:`solve_loop`; the arguments
    are the state (u, v, r, psi, zeta1, zeta1', zeta2, zeta2', roll, roll rate; X, Y do not
    enter), the ground
    acceleration, the parameters, the warm start of the loop and the driver's deceleration
    demand ``a_dem`` [m/s2] (D10; 0: no braking, the paper's path).  Returns ``(dstate, aux)``:
    the NSTATE-tuple of the derivative and the NAUX-tuple of the derived quantities in the
    order of the ``A_*`` indices.  Pure: no array is passed or written, so that the compiled
    kernel can inline it without reference counting.  ``delta_d`` [rad]: the driver's
    road-wheel steer (:func:`solve_loop`); the driver states' derivatives are returned as 0
    (the kernel computes them, docs/driver.md).
    """
    sp, cp = vecmath.sin_cos(psi)
    gxl = gx * cp + gy * sp  # ground acceleration in body axes (11a)
    gyl = -gx * sp + gy * cp  # (11b)
    h = cg_height(p[P_H0], z2)  # (16)
    # (15); the tyres carry no tension: at most the static load comes off (see
    # vertical_accelerations); the cap is reached only when all four tyres have left the road
    dw = min(vertical_load_change(p[P_K1], p[P_C1], z1, z1d), 0.25 * p[P_FT_MAX])
    beta, vv = body_slip(u, v, p[P_U_REG])  # (19), regularised below P_U_REG
    m2 = p[P_M2]
    roll = p[P_ROLL_DYN] != 0.0
    wsus = h_r = 0.0
    if roll:
        h_r = h - p[P_HRC]  # c.g. height over the roll axis
        wsus = roll_moment_transfer(phi, phid, m2, h_r, p[P_KPHI], p[P_CPHI], p[P_D])
    delta, alt, atr, w, b, fy, fx, dpk, sat, it, conv, fp, nxt, short = solve_loop(
        beta, vv, r, h, dw, gxl, gyl, p, delta0, alt0, atr0, wsus, delta_d, a_dem
    )
    # body-axis forces of the converged iterate (computed with delta); rear not steered
    if roll:
        phi_out = phi
        phidd = roll_acceleration(phi, phid, atr, m2, h_r, p[P_KPHI], p[P_CPHI], p[P_IX])
    else:
        phi_out = roll_angle(atr, m2, h, p[P_KPHI])  # (3)
        phidd = 0.0
    fpx11, fpy11, fpx12, fpy12 = fp
    z1dd, z2dd = vertical_accelerations(
        z1, z1d, z2, z2d, gz, p[P_M1], m2, p[P_K1], p[P_K2], p[P_C1], p[P_C2], p[P_FT_MAX]
    )  # (7), no tension
    rdot = yaw_acceleration(
        fpx11, fpx12, fx[2], fx[3], fpy11, fpy12, fy[2], fy[3], p[P_LF], p[P_LR], p[P_D], p[P_IZ]
    )  # (2)
    dstate = (
        alt + v * r - gxl,  # (11a)
        atr - u * r - gyl,  # (11b)
        rdot,
        r,  # (4)
        u * cp - v * sp,  # (6a)
        u * sp + v * cp,  # (6b)
        z1d,
        z1dd,
        z2d,
        z2dd,
        phid,  # 0 with quasi-static roll (the state stays 0)
        phidd,
        0.0,  # driver_z, steering_wheel: set by the kernel's driver (docs/driver.md)
        0.0,
    )
    aux = (
        (delta, alt, atr)  # A_DELTA, A_ALT, A_ATR
        + w  # A_W
        + b  # A_BETA
        + fy  # A_FY
        + fx  # A_FX
        + dpk  # A_DPK
        + sat  # A_SAT
        + (
            it,  # A_ITER
            conv,  # A_CONV
            h,  # A_H
            phi_out,  # A_PHI: Eq. (3), or the roll state with dynamic roll
            pitch_angle(alt, m2, h, p[P_K2], p[P_LF], p[P_LR]),  # A_THETA (5)
            beta,  # A_BODY_BETA
            vv,  # A_SPEED
            nxt[0],  # A_DELTA_NEXT
        )
        + fp  # A_FP
        + (nxt[1], nxt[2])  # A_ALT_NEXT, A_ATR_NEXT
        + (p[P_SLIP], p[P_SLIP], p[P_SLIP], p[P_SLIP])  # A_SLIP (braking: fill_brake_slips)
        + (short, a_dem)  # A_BRAKE_SHORT, A_ADEM
    )
    return dstate, aux


@njit(cache=True, error_model="numpy")
def derivatives(state, gx, gy, gz, p, out, aux, a_dem=0.0) -> None:
    """Time derivative of the state, Eqs. (2), (4), (6), (7), (11) with the loops solved.

    The array form of :func:`evaluate` (the kernel inlines :func:`evaluate` itself), open loop:
    no driver steer (delta_d = 0) and 0 for the driver states' derivatives.

    Parameters
    ----------
    state : ndarray (NSTATE,)
        The state in the order of :data:`STATE_NAMES` (SI).
    gx, gy, gz : float
        Ground acceleration [m/s2]: longitudinal x'', transverse y'' (to the left of the
        road), vertical z'' (up), in road axes.
    p : ndarray
        Parameters (:func:`pack_parameters`).
    out : ndarray (NSTATE,)
        Receives the derivative.
    aux : ndarray (NAUX,)
        Warm start in (``A_DELTA_NEXT``, ``A_ALT_NEXT``, ``A_ATR_NEXT``), derived quantities
        out (steer angle, loads, slip angles, forces, a_LT, a_TR, roll, pitch, ...).
    a_dem : float
        The driver's deceleration demand [m/s2] (docs/driver.md D10); 0: no braking.
    """
    ds, ax = evaluate(
        state[S_U],
        state[S_V],
        state[S_R],
        state[S_PSI],
        state[S_Z1],
        state[S_Z1D],
        state[S_Z2],
        state[S_Z2D],
        state[S_PHI],
        state[S_PHID],
        gx,
        gy,
        gz,
        p,
        aux[A_DELTA_NEXT],
        aux[A_ALT_NEXT],
        aux[A_ATR_NEXT],
        0.0,  # delta_d: no driver steer
        a_dem,
    )
    for i in range(NSTATE):
        out[i] = ds[i]
    for i in range(NAUX):
        aux[i] = ax[i]
    fill_brake_slips(aux, p)
