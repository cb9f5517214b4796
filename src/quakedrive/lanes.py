"""The lane kernel: LANES cases advance together in SIMD registers (internal).

The same model, the same equations and the same events as :func:`quakedrive.kernel.run_case`
(docs/performance.md): structure-of-arrays state (``y[NSTATE, LANES]``, ...), allocated once
per block of LANES cases; the derivatives of all lanes are evaluated together by
:func:`eval_lanes`, whose loops over the lanes are branch-free (selects) and compile to packed
AVX code: the four tyres, the loop iteration (:func:`quakedrive.model.loop_iteration`, the
function the scalar :func:`quakedrive.model.solve_loop` iterates), the branch-free
transcendental functions of :mod:`quakedrive.vecmath`.  The loop iterates with a mask until
its slowest lane has converged (or P_MAXIT, flagged like the scalar kernel's); converged lanes
keep their values.

Per-lane step control: every lane keeps its own sub-step count for a record interval
(:func:`quakedrive.kernel.substeps_of`); the block runs the largest, lanes past their own
count are masked, so every lane integrates exactly the scalar kernel's steps and its result
does not depend on which cases share its block.  Monitors, events and stops run per lane in
scalar code after each evaluation, with the scalar kernel's functions (``_monitor_point``
at the record samples and a spin-out); the evaluation counts and the non-finite test are
packed passes over the lanes, and the events' lane loop runs only when some lane has one
(:func:`_count_evaluations`).  Lanes that have stopped (spin-out, failure) and the
padding of a last block are masked and write nothing.

Scope: the open loop, the steering driver and braking (dynamic or quasi-static roll, any
speed; summaries and histories) with the paper's tyre (no fixed slip ratio, whose
longitudinal Magic Formula calls exp: that runs on the scalar kernel, :func:`lanes_apply`).
The driver's steer enters the vectorised loop; its bookkeeping (delay history, detection,
start, law) runs per lane after each evaluation, ``run_case``'s code with its functions, each
lane with its own delay-history slots and least sub-step count.  Braking: each lane's demand
enters the loop (row R_AD, :func:`eval_lanes` specialised on ``braking``), each lane splits
its own sub-step at t_brake (:func:`run_block`), and the braking events, counts, slips and
spin-out test run per lane as in ``run_case``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from quakedrive import vecmath
from quakedrive.driver import law
from quakedrive.driver.braking import BRAKE_FADE_SPEED, STOP_SPEED, brake_fade
from quakedrive.driver.pack import (
    D_ACTIVE,
    D_FAR_T,
    D_KFAR,
    D_KINT,
    D_KNEAR,
    D_LEAD,
    D_NEAR,
    D_PHIMAX,
    D_RATEMAX,
    D_RATIO,
    D_REACT,
    D_T_WARN,
    D_TAU,
    D_THR_ACC,
    D_THR_Y,
    D_TN,
    D_Y0,
    ND,
)
from quakedrive.kernel import (
    E_BRAKE,
    E_LIFT,
    E_LOOP,
    E_SAT,
    E_SIDE,
    E_SLOW,
    E_SPIN,
    K_DELAY_T,
    K_LANE_MAX_OVER,
    K_MAX_ITER,
    K_MAX_NSUB,
    K_MIN_W,
    K_N_BRAKE_SHORT,
    K_N_EVAL,
    K_N_LOOP_FAIL,
    K_N_ROWS,
    K_STATUS,
    K_SUM_ITER,
    K_T_DETECT,
    K_T_START,
    K_T_STOP,
    NSUB_MAX,
    RK4_REAL_STABILITY,
    STATUS_DELAY,
    STATUS_FAILED,
    STATUS_OK,
    STATUS_SPIN,
    STATUS_UNSTABLE,
    STEP_SAFETY,
    _delay_read,
    _init_summary,
    _monitor_point,
    _write_row,
    delay_slots,
    substeps_of,
)
from quakedrive.model import (
    A_ADEM,
    A_ALT,
    A_ALT_NEXT,
    A_ATR,
    A_ATR_NEXT,
    A_BETA,
    A_BODY_BETA,
    A_BRAKE_SHORT,
    A_CONV,
    A_DELTA,
    A_DELTA_NEXT,
    A_DPK,
    A_FP,
    A_FX,
    A_FY,
    A_H,
    A_ITER,
    A_PHI,
    A_SAT,
    A_SLIP,
    A_SPEED,
    A_THETA,
    A_W,
    NAUX,
    NPARAM,
    NSTATE,
    P_C1,
    P_C2,
    P_CPHI,
    P_D,
    P_ELAT,
    P_FT_MAX,
    P_H0,
    P_HRC,
    P_IX,
    P_IZ,
    P_K1,
    P_K2,
    P_KPHI,
    P_LF,
    P_LR,
    P_M1,
    P_M2,
    P_MAXIT,
    P_MIN_SPEED_FRACTION,
    P_ROLL_DYN,
    P_SLIP,
    P_SPIN_BETA,
    P_U_REG,
    S_DSW,
    S_DZ,
    S_PHI,
    S_PHID,
    S_PSI,
    S_R,
    S_U,
    S_V,
    S_Y,
    S_Z1,
    S_Z1D,
    S_Z2,
    S_Z2D,
    body_slip,
    cg_height,
    loop_iteration,
    loop_setup,
    pitch_angle,
    roll_acceleration,
    roll_angle,
    roll_moment_transfer,
    vertical_accelerations,
    vertical_load_change,
    yaw_acceleration,
)
from quakedrive.numba_cache import drop_stale_cache
from quakedrive.threads import parallel_for

drop_stale_cache(
    __file__,
    (
        "kernel.py",
        "model.py",
        "tyre.py",
        "vecmath.py",
        "driver/law.py",
        "driver/pack.py",
        "driver/braking.py",
    ),
)

#: cases per block (the SIMD width is the compiler's: 4 doubles in a ymm register here)
LANES = 8
#: rows of the loop-iteration scratch q[NQ, LANES]: the 41 outputs of model.loop_iteration,
#: then the a_LT, a_TR the last iteration was evaluated at (its delta is output 13)
NQ = 43
Q_DONE = 12
Q_ALT_IN = 41
Q_ATR_IN = 42
#: rows of the fixed part c[NC, LANES] of an evaluation
NC = 20
#: the work array of a block: rows of LANES values at fixed offsets, one array so that the
#: compiler sees every access of the vector loops as one base plus a constant (no aliasing
#: checks): the stage state, the ground accelerations, aux, the derivative, the mask, q, c
R_YT = 0
R_G = R_YT + NSTATE
R_AUX = R_G + 3
R_DS = R_AUX + NAUX
R_ACT = R_DS + NSTATE
R_Q = R_ACT + 1
R_C = R_Q + NQ
R_DD = R_C + NC  # the driver's road-wheel steer delta_d [rad] of the stage (0: no driver)
R_AD = R_DD + 1  # the braking demand a_dem [m/s2] of the stage (D10; 0: not braking)
NW = R_AD + 1


@njit(cache=True, error_model="numpy", forceinline=True)
def _store_if(wk, i, x, a) -> None:
    """``wk[i] = x`` where ``a``, else ``wk[i]`` kept: the load is made first and only the value
    selected (a load inside the condition made numba branch around it, and LLVM did not
    vectorise the loop, docs/performance.md "Where the time goes"); ``x`` is computed either
    way, as the lane loops need."""
    o = wk[i]
    wk[i] = x if a else o


@njit(cache=True, error_model="numpy", forceinline=True)
def _store_outputs(wk, ln, out) -> None:
    """Rows R_Q + 13 ... R_Q + 40 of lane ``ln``: the outputs 13-40 of
    :func:`quakedrive.model.loop_iteration` (the steer used, the force sums, then per wheel the
    loads, Fy, Fx, peaks, saturation, the front body-axis forces and ``short``), as every
    iteration of :func:`eval_lanes` stores them."""
    wk[(R_Q + 13) * LANES + ln] = out[13]
    wk[(R_Q + 14) * LANES + ln] = out[14]
    wk[(R_Q + 15) * LANES + ln] = out[15]
    wk[(R_Q + 16) * LANES + ln] = out[16]
    wk[(R_Q + 17) * LANES + ln] = out[17]
    wk[(R_Q + 18) * LANES + ln] = out[18]
    wk[(R_Q + 19) * LANES + ln] = out[19]
    wk[(R_Q + 20) * LANES + ln] = out[20]
    wk[(R_Q + 21) * LANES + ln] = out[21]
    wk[(R_Q + 22) * LANES + ln] = out[22]
    wk[(R_Q + 23) * LANES + ln] = out[23]
    wk[(R_Q + 24) * LANES + ln] = out[24]
    wk[(R_Q + 25) * LANES + ln] = out[25]
    wk[(R_Q + 26) * LANES + ln] = out[26]
    wk[(R_Q + 27) * LANES + ln] = out[27]
    wk[(R_Q + 28) * LANES + ln] = out[28]
    wk[(R_Q + 29) * LANES + ln] = out[29]
    wk[(R_Q + 30) * LANES + ln] = out[30]
    wk[(R_Q + 31) * LANES + ln] = out[31]
    wk[(R_Q + 32) * LANES + ln] = out[32]
    wk[(R_Q + 33) * LANES + ln] = out[33]
    wk[(R_Q + 34) * LANES + ln] = out[34]
    wk[(R_Q + 35) * LANES + ln] = out[35]
    wk[(R_Q + 36) * LANES + ln] = out[36]
    wk[(R_Q + 37) * LANES + ln] = out[37]
    wk[(R_Q + 38) * LANES + ln] = out[38]
    wk[(R_Q + 39) * LANES + ln] = out[39]
    wk[(R_Q + 40) * LANES + ln] = out[40]


@njit(cache=True, error_model="numpy")
def eval_lanes(wk, p, braking=False, flat=False, full=True) -> None:
    """The derivatives of every lane: :func:`quakedrive.model.evaluate` (open loop) in SoA.

    ``wk`` is the block's work array (rows of LANES, offsets ``R_*``): in it the stage states
    (R_YT, NSTATE rows), the ground accelerations [m/s2] (R_G, 3 rows), aux (R_AUX, NAUX rows:
    the warm start in ``A_*_NEXT``, the derived quantities out for the lanes whose mask
    R_ACT != 0; the others keep theirs), the derivatives out (R_DS), scratch q (R_Q), c (R_C).
    Operation for operation the scalar ``evaluate`` but for the transcendental functions
    (:mod:`quakedrive.vecmath`, <= 2 ulp from libm's), with each lane's driver steer
    ``delta_d`` (R_DD) and, if ``braking``, its braking demand ``a_dem`` (R_AD; 0: not braking).
    ``braking`` is left out (its default: a compile-time False) for blocks that do not brake,
    so that their loop has no braking code at all: with a run-time demand the compiler keeps
    the braking branch of :func:`quakedrive.model.loop_iteration` as selects in every lane.
    ``flat`` (True only for a tyre whose curvature factor E is 0) is the same kind of
    specialisation: the tyres take E as the constant 0 (``curved`` of
    :func:`quakedrive.model.tyre_eval_full`), the same numbers without the arctangent that
    the selects would compute and discard.  ``full`` = False (the RK4 stages 1-3 of
    :func:`run_block`) stores only the aux rows that the stage's bookkeeping and the next
    evaluation read (the loads, saturation flags, iteration count and convergence, the warm
    start, the braking flags); the others (forces, peaks, slip angles, roll, pitch, ...) are
    read only by the monitors after a stage 0, whose evaluation (``full``) writes them again
    first, so leaving them changes no number (measured: 11 % of the 256-case batch's time).
    """
    # a plain bool (not a literal) into loop_iteration: one compilation of it for both forms,
    # and LLVM folds the constant when it inlines it (as with ``first`` below)
    curved = bool(0) if flat else bool(1)
    roll = p[P_ROLL_DYN] != 0.0
    m2 = p[P_M2]
    maxit = int(p[P_MAXIT])
    for ln in range(LANES):  # the fixed part and the first iteration (with the Jacobian)
        u = wk[(R_YT + S_U) * LANES + ln]
        v = wk[(R_YT + S_V) * LANES + ln]
        r = wk[(R_YT + S_R) * LANES + ln]
        z1 = wk[(R_YT + S_Z1) * LANES + ln]
        z1d = wk[(R_YT + S_Z1D) * LANES + ln]
        z2 = wk[(R_YT + S_Z2) * LANES + ln]
        sp, cp = vecmath.sin_cos(wk[(R_YT + S_PSI) * LANES + ln])
        gxl = wk[(R_G) * LANES + ln] * cp + wk[(R_G + 1) * LANES + ln] * sp  # (11a)
        gyl = -wk[(R_G) * LANES + ln] * sp + wk[(R_G + 1) * LANES + ln] * cp  # (11b)
        h = cg_height(p[P_H0], z2)  # (16)
        dw = min(vertical_load_change(p[P_K1], p[P_C1], z1, z1d), 0.25 * p[P_FT_MAX])
        beta, vv = body_slip(u, v, p[P_U_REG], True)  # (19)
        wsus = h_r = 0.0
        if roll:
            h_r = h - p[P_HRC]
            wsus = roll_moment_transfer(
                wk[(R_YT + S_PHI) * LANES + ln],
                wk[(R_YT + S_PHID) * LANES + ln],
                m2,
                h_r,
                p[P_KPHI],
                p[P_CPHI],
                p[P_D],
            )
        g11, g12, g21, g22, w0f, w0r, pl, pt = loop_setup(beta, vv, r, h, dw, p)
        wk[(R_C + 0) * LANES + ln] = g11
        wk[(R_C + 1) * LANES + ln] = g12
        wk[(R_C + 2) * LANES + ln] = g21
        wk[(R_C + 3) * LANES + ln] = g22
        wk[(R_C + 4) * LANES + ln] = w0f
        wk[(R_C + 5) * LANES + ln] = w0r
        wk[(R_C + 6) * LANES + ln] = pl
        wk[(R_C + 7) * LANES + ln] = pt
        wk[(R_C + 8) * LANES + ln] = h
        wk[(R_C + 9) * LANES + ln] = gxl
        wk[(R_C + 10) * LANES + ln] = gyl
        wk[(R_C + 11) * LANES + ln] = wsus
        wk[(R_C + 12) * LANES + ln] = sp
        wk[(R_C + 13) * LANES + ln] = cp
        wk[(R_C + 14) * LANES + ln] = beta
        wk[(R_C + 15) * LANES + ln] = vv
        wk[(R_C + 16) * LANES + ln] = h_r
        out = loop_iteration(
            g11,
            g12,
            g21,
            g22,
            w0f,
            w0r,
            pl,
            pt,
            h,
            gxl,
            gyl,
            wsus,
            wk[(R_DD) * LANES + ln],
            wk[(R_AD) * LANES + ln] if braking else 0.0,
            wk[(R_AUX + A_DELTA_NEXT) * LANES + ln],
            wk[(R_AUX + A_ALT_NEXT) * LANES + ln],
            wk[(R_AUX + A_ATR_NEXT) * LANES + ln],
            1.0,
            0.0,
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            0.0,
            1.0,
            bool(1),  # first: a plain bool, not the literal True (see below)
            p,
            False,
            curved,
        )
        delta, alt, atr, i11, i12, i13, i21, i22, i23, i31, i32, i33, done = out[:13]
        wk[(R_C + 17) * LANES + ln] = 1.0  # iterations
        wk[(R_Q + 0) * LANES + ln] = delta
        wk[(R_Q + 1) * LANES + ln] = alt
        wk[(R_Q + 2) * LANES + ln] = atr
        wk[(R_Q + 3) * LANES + ln] = i11
        wk[(R_Q + 4) * LANES + ln] = i12
        wk[(R_Q + 5) * LANES + ln] = i13
        wk[(R_Q + 6) * LANES + ln] = i21
        wk[(R_Q + 7) * LANES + ln] = i22
        wk[(R_Q + 8) * LANES + ln] = i23
        wk[(R_Q + 9) * LANES + ln] = i31
        wk[(R_Q + 10) * LANES + ln] = i32
        wk[(R_Q + 11) * LANES + ln] = i33
        wk[(R_Q + 12) * LANES + ln] = (
            1.0 if (done | (wk[(R_ACT) * LANES + ln] == 0.0)) else 0.0
        )  # masked lanes: done
        _store_outputs(wk, ln, out)
        wk[(R_Q + Q_ALT_IN) * LANES + ln] = wk[(R_AUX + A_ALT_NEXT) * LANES + ln]
        wk[(R_Q + Q_ATR_IN) * LANES + ln] = wk[(R_AUX + A_ATR_NEXT) * LANES + ln]
        wk[(R_C + 18) * LANES + ln] = 1.0 if done else 0.0  # converged
    it = 1
    while it < maxit:  # the vector iterates until its slowest lane has converged
        left = 0.0
        for ln in range(LANES):
            left += 1.0 - wk[(R_Q + Q_DONE) * LANES + ln]
        if left == 0.0:
            break
        it += 1
        for ln in range(LANES):
            # a lane that has converged (or is masked) evaluates its last iterate again: the
            # same inputs through the same operations give the same outputs bit for bit, so
            # the outputs are stored without a select per row (three selects on the inputs)
            run = wk[(R_Q + Q_DONE) * LANES + ln] == 0.0
            # (every load unconditional, then a select: a load under a condition is a
            # masked load, or keeps the loop from being vectorised)
            q0, q1, q2 = (
                wk[(R_Q + 0) * LANES + ln],
                wk[(R_Q + 1) * LANES + ln],
                wk[(R_Q + 2) * LANES + ln],
            )
            u0 = wk[(R_Q + 13) * LANES + ln]
            u1 = wk[(R_Q + Q_ALT_IN) * LANES + ln]
            u2 = wk[(R_Q + Q_ATR_IN) * LANES + ln]
            d_in = q0 if run else u0
            alt_in = q1 if run else u1
            atr_in = q2 if run else u2
            out = loop_iteration(
                wk[(R_C + 0) * LANES + ln],
                wk[(R_C + 1) * LANES + ln],
                wk[(R_C + 2) * LANES + ln],
                wk[(R_C + 3) * LANES + ln],
                wk[(R_C + 4) * LANES + ln],
                wk[(R_C + 5) * LANES + ln],
                wk[(R_C + 6) * LANES + ln],
                wk[(R_C + 7) * LANES + ln],
                wk[(R_C + 8) * LANES + ln],
                wk[(R_C + 9) * LANES + ln],
                wk[(R_C + 10) * LANES + ln],
                wk[(R_C + 11) * LANES + ln],
                wk[(R_DD) * LANES + ln],
                wk[(R_AD) * LANES + ln] if braking else 0.0,
                d_in,
                alt_in,
                atr_in,
                wk[(R_Q + 3) * LANES + ln],
                wk[(R_Q + 4) * LANES + ln],
                wk[(R_Q + 5) * LANES + ln],
                wk[(R_Q + 6) * LANES + ln],
                wk[(R_Q + 7) * LANES + ln],
                wk[(R_Q + 8) * LANES + ln],
                wk[(R_Q + 9) * LANES + ln],
                wk[(R_Q + 10) * LANES + ln],
                wk[(R_Q + 11) * LANES + ln],
                bool(0),  # first: typed as a plain bool like bool(1) above, so numba compiles
                p,  # loop_iteration (and tyre_eval_full) once, not once per literal; LLVM
                False,  # folds the constant when it inlines them (the same machine code)
                curved,
            )
            delta, alt, atr = out[:3]  # rows 3-11 (-J^-1) pass through unchanged
            done = out[12]
            wk[(R_Q + 0) * LANES + ln] = delta
            wk[(R_Q + 1) * LANES + ln] = alt
            wk[(R_Q + 2) * LANES + ln] = atr
            wk[(R_Q + 12) * LANES + ln] = (1.0 if done else 0.0) if run else 1.0
            _store_outputs(wk, ln, out)
            wk[(R_Q + Q_ALT_IN) * LANES + ln] = alt_in
            wk[(R_Q + Q_ATR_IN) * LANES + ln] = atr_in
            wk[(R_C + 17) * LANES + ln] = wk[(R_C + 17) * LANES + ln] + (1.0 if run else 0.0)
            _store_if(wk, (R_C + 18) * LANES + ln, 1.0 if done else 0.0, run)
    for ln in range(LANES):  # the rest of evaluate: roll, vertical, yaw, the derivative
        a = wk[(R_ACT) * LANES + ln] != 0.0
        u = wk[(R_YT + S_U) * LANES + ln]
        v = wk[(R_YT + S_V) * LANES + ln]
        r = wk[(R_YT + S_R) * LANES + ln]
        phi = wk[(R_YT + S_PHI) * LANES + ln]
        phid = wk[(R_YT + S_PHID) * LANES + ln]
        alt = wk[(R_Q + 14) * LANES + ln]
        atr = wk[(R_Q + 15) * LANES + ln]
        phidd = 0.0  # quasi-static roll: phi of Eq. (3) is an output (the loop below)
        if roll:
            phidd = roll_acceleration(
                phi, phid, atr, m2, wk[(R_C + 16) * LANES + ln], p[P_KPHI], p[P_CPHI], p[P_IX]
            )
        z1dd, z2dd = vertical_accelerations(
            wk[(R_YT + S_Z1) * LANES + ln],
            wk[(R_YT + S_Z1D) * LANES + ln],
            wk[(R_YT + S_Z2) * LANES + ln],
            wk[(R_YT + S_Z2D) * LANES + ln],
            wk[(R_G + 2) * LANES + ln],
            p[P_M1],
            m2,
            p[P_K1],
            p[P_K2],
            p[P_C1],
            p[P_C2],
            p[P_FT_MAX],
        )
        rdot = yaw_acceleration(
            wk[(R_Q + 36) * LANES + ln],
            wk[(R_Q + 38) * LANES + ln],
            wk[(R_Q + 26) * LANES + ln],
            wk[(R_Q + 27) * LANES + ln],
            wk[(R_Q + 37) * LANES + ln],
            wk[(R_Q + 39) * LANES + ln],
            wk[(R_Q + 22) * LANES + ln],
            wk[(R_Q + 23) * LANES + ln],
            p[P_LF],
            p[P_LR],
            p[P_D],
            p[P_IZ],
        )
        sp = wk[(R_C + 12) * LANES + ln]
        cp = wk[(R_C + 13) * LANES + ln]
        wk[(R_DS + 0) * LANES + ln] = alt + v * r - wk[(R_C + 9) * LANES + ln]  # (11a)
        wk[(R_DS + 1) * LANES + ln] = atr - u * r - wk[(R_C + 10) * LANES + ln]  # (11b)
        wk[(R_DS + 2) * LANES + ln] = rdot
        wk[(R_DS + 3) * LANES + ln] = r
        wk[(R_DS + 4) * LANES + ln] = u * cp - v * sp
        wk[(R_DS + 5) * LANES + ln] = u * sp + v * cp
        wk[(R_DS + 6) * LANES + ln] = wk[(R_YT + S_Z1D) * LANES + ln]
        wk[(R_DS + 7) * LANES + ln] = z1dd
        wk[(R_DS + 8) * LANES + ln] = wk[(R_YT + S_Z2D) * LANES + ln]
        wk[(R_DS + 9) * LANES + ln] = z2dd
        wk[(R_DS + 10) * LANES + ln] = phid
        wk[(R_DS + 11) * LANES + ln] = phidd
        wk[(R_DS + 12) * LANES + ln] = 0.0
        wk[(R_DS + 13) * LANES + ln] = 0.0
        for i in range(4):
            _store_if(wk, (R_AUX + A_W + i) * LANES + ln, wk[(R_Q + 16 + i) * LANES + ln], a)
            _store_if(wk, (R_AUX + A_SAT + i) * LANES + ln, wk[(R_Q + 32 + i) * LANES + ln], a)
        _store_if(wk, (R_AUX + A_ITER) * LANES + ln, wk[(R_C + 17) * LANES + ln], a)
        _store_if(wk, (R_AUX + A_CONV) * LANES + ln, wk[(R_C + 18) * LANES + ln], a)
        _store_if(wk, (R_AUX + A_DELTA_NEXT) * LANES + ln, wk[(R_Q + 0) * LANES + ln], a)
        _store_if(wk, (R_AUX + A_ALT_NEXT) * LANES + ln, wk[(R_Q + 1) * LANES + ln], a)
        _store_if(wk, (R_AUX + A_ATR_NEXT) * LANES + ln, wk[(R_Q + 2) * LANES + ln], a)
        _store_if(wk, (R_AUX + A_BRAKE_SHORT) * LANES + ln, wk[(R_Q + 40) * LANES + ln], a)
        _store_if(wk, (R_AUX + A_ADEM) * LANES + ln, 0.0, a)
    if not full:
        return
    for ln in range(LANES):  # the outputs only the monitors read (at a sub-step's start)
        a = wk[(R_ACT) * LANES + ln] != 0.0
        h = wk[(R_C + 8) * LANES + ln]
        alt = wk[(R_Q + 14) * LANES + ln]
        atr = wk[(R_Q + 15) * LANES + ln]
        if roll:
            phi_out = wk[(R_YT + S_PHI) * LANES + ln]
        else:
            phi_out = roll_angle(atr, m2, h, p[P_KPHI])  # (3)
        du = wk[(R_Q + 13) * LANES + ln]
        _store_if(wk, (R_AUX + A_DELTA) * LANES + ln, du, a)
        _store_if(wk, (R_AUX + A_ALT) * LANES + ln, alt, a)
        _store_if(wk, (R_AUX + A_ATR) * LANES + ln, atr, a)
        for i in range(4):
            _store_if(wk, (R_AUX + A_FY + i) * LANES + ln, wk[(R_Q + 20 + i) * LANES + ln], a)
            _store_if(wk, (R_AUX + A_FX + i) * LANES + ln, wk[(R_Q + 24 + i) * LANES + ln], a)
            _store_if(wk, (R_AUX + A_DPK + i) * LANES + ln, wk[(R_Q + 28 + i) * LANES + ln], a)
            _store_if(wk, (R_AUX + A_FP + i) * LANES + ln, wk[(R_Q + 36 + i) * LANES + ln], a)
            _store_if(wk, (R_AUX + A_SLIP + i) * LANES + ln, p[P_SLIP], a)
        _store_if(wk, (R_AUX + A_BETA) * LANES + ln, wk[(R_C + 0) * LANES + ln] - du, a)
        _store_if(wk, (R_AUX + A_BETA + 1) * LANES + ln, wk[(R_C + 1) * LANES + ln] - du, a)
        _store_if(wk, (R_AUX + A_BETA + 2) * LANES + ln, wk[(R_C + 2) * LANES + ln], a)
        _store_if(wk, (R_AUX + A_BETA + 3) * LANES + ln, wk[(R_C + 3) * LANES + ln], a)
        _store_if(wk, (R_AUX + A_H) * LANES + ln, h, a)
        _store_if(wk, (R_AUX + A_PHI) * LANES + ln, phi_out, a)
        th = pitch_angle(alt, m2, h, p[P_K2], p[P_LF], p[P_LR])  # (5)
        _store_if(wk, (R_AUX + A_THETA) * LANES + ln, th, a)
        _store_if(wk, (R_AUX + A_BODY_BETA) * LANES + ln, wk[(R_C + 14) * LANES + ln], a)
        _store_if(wk, (R_AUX + A_SPEED) * LANES + ln, wk[(R_C + 15) * LANES + ln], a)


@njit(cache=True, error_model="numpy", forceinline=True)
def _lane_copy(y, aux, ln, yl, al) -> None:
    """Lane ``ln``'s state and aux as contiguous vectors ``yl``, ``al`` (what the scalar
    kernel's ``_monitor_point`` and ``_write_row`` read); made only where they are called."""
    for i in range(NSTATE):
        yl[i] = y[i, ln]
    for i in range(NAUX):
        al[i] = aux[i, ln]


@njit(cache=True, error_model="numpy", forceinline=True)
def _finite_lanes(fin, y, aux) -> None:
    """``fin[ln]`` = 1 when every state and aux value of lane ``ln`` is finite, else 0: the
    sum of x * 0 over them is 0 for finite values and NaN with an inf or a NaN among them
    (``run_case``'s test, for all lanes in one packed pass)."""
    for ln in range(LANES):
        fin[ln] = 0.0
    for i in range(NSTATE):
        for ln in range(LANES):
            fin[ln] += y[i, ln] * 0.0
    for i in range(NAUX):
        for ln in range(LANES):
            fin[ln] += aux[i, ln] * 0.0
    for ln in range(LANES):
        fin[ln] = 1.0 if fin[ln] == 0.0 else 0.0


@njit(cache=True, error_model="numpy", forceinline=True)
def _count_evaluations(cnt, aux, counted) -> bool:
    """Add an evaluation of the lanes with ``counted`` != 0 to their counts (``cnt`` rows:
    evaluations, the sum and the maximum of the loop iterations; selects, packed) and tell
    whether any of them has an event to record: a loop that did not converge, a tyre without
    load or beyond its force peak, a braking demand not met (rows 3-4 of ``cnt`` and the
    first-occurrence times are the caller's, per lane: its event loop runs only when this
    says so, so a new event there needs its condition here too)."""
    flag = 0.0
    for ln in range(LANES):
        c = counted[ln] != 0.0
        it = aux[A_ITER, ln]
        n0 = cnt[0, ln] + 1.0
        n1 = cnt[1, ln] + it
        n2 = max(cnt[2, ln], it)
        cnt[0, ln] = n0 if c else cnt[0, ln]
        cnt[1, ln] = n1 if c else cnt[1, ln]
        cnt[2, ln] = n2 if c else cnt[2, ln]
        e = (
            (aux[A_CONV, ln] == 0.0)
            | (aux[A_W, ln] <= 0.0)
            | (aux[A_W + 1, ln] <= 0.0)
            | (aux[A_W + 2, ln] <= 0.0)
            | (aux[A_W + 3, ln] <= 0.0)
            | (aux[A_SAT, ln] != 0.0)
            | (aux[A_SAT + 1, ln] != 0.0)
            | (aux[A_SAT + 2, ln] != 0.0)
            | (aux[A_SAT + 3, ln] != 0.0)
            | (aux[A_BRAKE_SHORT, ln] != 0.0)
        )
        flag += 1.0 if (e & c) else 0.0
    return flag != 0.0


@njit(cache=True, error_model="numpy", forceinline=True)
def _any_active(act) -> bool:
    """Whether any lane of the mask ``act`` (1.0 / 0.0) evaluates (a loop, not ``act.sum()``:
    numba's generic sum would be one more compilation on a cold cache)."""
    for ln in range(LANES):
        if act[ln] != 0.0:
            return True
    return False


def _make_run_block(BRAKING: bool, FLAT: bool):
    """:func:`run_block` with the form of :func:`eval_lanes` it calls fixed: ``BRAKING`` (the
    braking demand enters the loop) and ``FLAT`` (the flat-tyre form, E = 0).

    The two flags are the closure's constants, so numba prunes the branches of the other
    forms before typing and a run compiles only the form it calls (its cache keeps each
    variant apart: numba's cache key holds a closure's cell contents).  Not arguments: numba
    prunes an ``x is None`` branch only when ``x`` is None or left out, and an argument passed
    from Python as True is typed ``boolean``, not a literal, so both branches were typed and
    the dead form of ``eval_lanes`` compiled as well (measured: 2.2 s of the flat form's cold
    compile, 1.9 s of the braking form's); an overload choosing the form by type cost a
    wrapper's compilation instead (~1 s)."""

    @njit(cache=True, error_model="numpy", nogil=True)
    def run_block(
        gx,
        gy,
        gz,
        dt,
        nsub,
        scales,
        speeds,
        vg_peak,
        p,
        env_dt,
        history,
        hist,
        summ,
        env,
        ev,
        dp,
        bp,
    ):
        """Integrate up to LANES cases (open loop, driver, braking) together;
        :func:`quakedrive.kernel.run_case` for each of them (same arguments per case; ``scales``,
        ``speeds``, ``summ``, ``env``, ``ev``, ``dp`` and, in history mode, ``hist`` hold the
        block's cases, at most LANES; ``bp`` the braking parameters of every case).

        The form of :func:`eval_lanes` it calls is its closure's (:func:`block_kernel`:
        ``BRAKING`` when ``bp`` brakes, ``FLAT`` for a tyre whose curvature factor E is 0);
        :func:`run_batch_lanes` chooses.

        Braking as in ``run_case``: from t_brake the demand :func:`brake_fade` of each lane's
        stage speed enters the loop (row R_AD); each lane's sub-step that contains t_brake is
        split there into two RK4 parts.  The lanes have their own sub-step grids, so in a given
        sub-step only some lanes split: the first part runs the splitting lanes only (the others
        masked; skipped when no lane splits), the second part every lane (the splitting ones from
        t_brake, the others their whole sub-step); the RK4 update follows each part for the lanes
        that took it.
        """
        n = gx.size
        nenv = env.shape[1]
        nl = scales.size
        y = np.zeros((NSTATE, LANES))
        ks = np.zeros((4, NSTATE, LANES))
        wk = np.zeros(NW * LANES)  # eval_lanes' work array; the views below are its rows
        yt = wk[R_YT * LANES : (R_YT + NSTATE) * LANES].reshape((NSTATE, LANES))
        aux = wk[R_AUX * LANES : (R_AUX + NAUX) * LANES].reshape((NAUX, LANES))
        dso = wk[R_DS * LANES : (R_DS + NSTATE) * LANES].reshape((NSTATE, LANES))
        gxs = wk[R_G * LANES : (R_G + 1) * LANES]
        gys = wk[(R_G + 1) * LANES : (R_G + 2) * LANES]
        gzs = wk[(R_G + 2) * LANES : (R_G + 3) * LANES]
        act = wk[R_ACT * LANES : (R_ACT + 1) * LANES]  # evaluating now
        ad = wk[R_AD * LANES : (R_AD + 1) * LANES]  # the braking demand of the stage
        live = np.zeros(LANES, dtype=np.bool_)  # the case has not ended
        nk = np.zeros(LANES, dtype=np.int64)
        hh = np.zeros(LANES)
        rh = np.ones(LANES)
        max_nk = np.zeros(LANES, dtype=np.int64)
        status = np.zeros(LANES, dtype=np.int64)
        stop = np.zeros(LANES, dtype=np.bool_)
        have_prev = np.zeros(LANES, dtype=np.bool_)
        w0 = np.zeros((3, LANES))
        w1 = np.zeros((3, LANES))
        cnt = np.zeros((5, LANES))  # n_eval, sum_iter, max_iter, n_fail, n_short
        v_min = np.zeros(LANES)
        sp_prev = np.zeros(LANES)
        t_prev = np.zeros(LANES)
        max_y = np.zeros(LANES)
        ie = np.zeros(LANES, dtype=np.int64)
        rows = np.zeros(LANES, dtype=np.int64)
        g0 = np.zeros((3, LANES))
        dg = np.zeros((3, LANES))
        yl = np.zeros(NSTATE)  # one lane's state and aux, contiguous, for the monitors
        fin = np.zeros(LANES)  # 1: the lane's state and aux are finite (at stage 0)
        cntd = np.zeros(LANES)  # 1: the lane's evaluation counts (run_case counts it)
        al = np.zeros(NAUX)
        spin_beta = p[P_SPIN_BETA]
        f_min = p[P_MIN_SPEED_FRACTION]
        u_reg = p[P_U_REG]
        half_d = 0.5 * p[P_D]
        eps_t = 1e-9 * dt
        # braking (the same for every case): t_b [s] (inf: none), the demand a_b, the target u_t
        t_b = bp[0]
        a_b = bp[1]
        u_t = bp[2]
        braking = t_b < np.inf
        two = np.zeros(LANES, dtype=np.bool_)  # the lane's sub-step is split at t_b
        on0 = np.zeros(LANES, dtype=np.bool_)  # braking on for the whole sub-step
        tpa = np.zeros(LANES)  # the part's start time, step, braking switch (run_case's tp, hp)
        hpa = np.zeros(LANES)
        ona = np.zeros(LANES, dtype=np.bool_)
        tsa = np.zeros(LANES)  # the stage's time
        # the driver of each lane (run_case's): its least sub-steps, delay history and latches
        dd = wk[R_DD * LANES : (R_DD + 1) * LANES]
        drv = np.zeros(LANES, dtype=np.bool_)
        nsl = np.full(LANES, nsub, dtype=np.int64)
        nsb = np.full(LANES, nsub, dtype=np.int64)  # with braking's least count (run_case nsub_b)
        inv_ratio = np.zeros(LANES)
        t_go = np.full(LANES, math.inf)
        nslot = np.ones(LANES, dtype=np.int64)
        spacing = np.zeros(LANES)
        tol_r = np.zeros(LANES)
        nw = np.zeros(LANES, dtype=np.int64)
        ic = np.zeros(LANES, dtype=np.int64)
        t_last = np.zeros(LANES)
        t_detect = np.full(LANES, math.inf)
        started = np.zeros(LANES, dtype=np.bool_)
        lat = np.zeros((3, LANES))  # theta_near, theta_far, delta_sw latched at the start (D3)
        for ln in range(nl):
            _init_summary(summ[ln], ev[ln], env[ln])
            y[S_U, ln] = speeds[ln]
            y[S_Y, ln] = dp[ln, D_Y0]
            v_min[ln] = min(f_min * speeds[ln], speeds[ln] - abs(scales[ln]) * vg_peak)
            live[ln] = True
            drv[ln] = dp[ln, D_ACTIVE] != 0.0
            if drv[ln]:
                inv_ratio[ln] = 1.0 / dp[ln, D_RATIO]
                t_go[ln] = dp[ln, D_T_WARN] + dp[ln, D_REACT]
                if dp[ln, D_TAU] > 0.0:
                    nsl[ln] = max(nsub, int(math.ceil(2.0 * dt / dp[ln, D_TAU] - 1e-9)))
            spacing[ln] = dt / nsl[ln]
            if drv[ln]:
                nslot[ln] = delay_slots(dp[ln, D_TAU], spacing[ln])
            tol_r[ln] = 1e-9 * spacing[ln]
            nsb[ln] = nsl[ln]
            if braking:  # the fade of the demand is a mode of rate 2 a/eps (run_case)
                need_b = 2.0 * a_b / BRAKE_FADE_SPEED * dt / (STEP_SAFETY * RK4_REAL_STABILITY)
                nsb[ln] = max(nsl[ln], int(math.ceil(need_b)))
            nk[ln] = nsb[ln]
            hh[ln] = dt / nsb[ln]
            max_nk[ln] = nsb[ln]
        most = 0  # the longest delay history of the block (a loop: np.max would be one more
        for ln in range(LANES):  # compilation, of numba's generic reduction, on a cold cache)
            most = max(most, nslot[ln])
        rt = np.zeros((LANES, most))  # each lane's delay history (kernel._delay_read)
        rv = np.zeros((LANES, most, 4))
        k = 0
        while k < n:
            last = k == n - 1
            ns_max = 0
            for ln in range(nl):
                stop[ln] = not live[ln]
                if not live[ln]:
                    continue
                if not last:
                    nk_new = substeps_of(
                        y[S_U, ln], y[S_V, ln], y[S_R, ln], aux[A_W, ln], aux[A_W + 1, ln],
                        aux[A_W + 2, ln], aux[A_W + 3, ln], nsb[ln], dt, p,
                    )  # fmt: skip
                    if nk_new > NSUB_MAX:
                        status[ln] = STATUS_UNSTABLE
                        live[ln] = False
                        stop[ln] = True
                        continue
                    if nk_new != nk[ln]:
                        rh[ln] = nk[ln] / nk_new
                        nk[ln] = nk_new
                        hh[ln] = dt / nk_new
                    max_nk[ln] = max(max_nk[ln], nk[ln])
                ns_max = max(ns_max, 1 if last else nk[ln])
                sc = scales[ln]
                for j, g in enumerate((gx, gy, gz)):
                    g0[j, ln] = g[k] * sc
                    dg[j, ln] = 0.0 if last else g[k + 1] * sc - g0[j, ln]
            for s in range(ns_max):
                nsplit = 0
                for ln in range(nl):  # lanes past their own sub-step count wait
                    if live[ln] and not last and s >= nk[ln]:
                        stop[ln] = True
                    two[ln] = False
                    on0[ln] = False
                    if braking and not stop[ln]:  # on, off, or split at t_b (run_case)
                        t = (k + s / nk[ln]) * dt
                        on0[ln] = t_b <= t + eps_t
                        two[ln] = not on0[ln] and not last and t_b < t + hh[ln] - eps_t
                        if two[ln]:
                            nsplit += 1
                for part in range(2):
                    if part == 0 and nsplit == 0:  # no lane splits: one part (the open loop)
                        continue
                    for ln in range(nl):  # the part of each lane: start, step, braking
                        t = (k + s / nk[ln]) * dt
                        tpa[ln] = t
                        hpa[ln] = hh[ln]
                        ona[ln] = on0[ln]
                        if two[ln]:
                            if part == 0:
                                hpa[ln] = t_b - t
                            else:
                                tpa[ln] = t_b
                                hpa[ln] = t + hh[ln] - t_b
                                ona[ln] = True
                    for stage in range(4):
                        for ln in range(LANES):
                            act[ln] = 0.0 if (ln >= nl or stop[ln]) else 1.0
                            if part == 0 and not two[ln]:  # only the splitting lanes
                                act[ln] = 0.0
                            if act[ln] == 0.0:
                                continue
                            nkl = nk[ln]
                            h = hpa[ln]  # the part's step (the sub-step's unless split)
                            tp = tpa[ln]
                            if stage == 0:  # the derivative at the current state (time tp)
                                ts = tp
                                f = (tp - k * dt) / dt if (two[ln] and part == 1) else s / nkl
                                for i in range(NSTATE):
                                    yt[i, ln] = y[i, ln]
                            elif stage == 1:  # tp + h/2
                                ts = tp + 0.5 * h
                                f = (ts - k * dt) / dt if two[ln] else (s + 0.5) / nkl
                                for i in range(NSTATE):
                                    yt[i, ln] = y[i, ln] + 0.5 * h * ks[0, i, ln]
                                if have_prev[ln]:  # linear predictor from the previous sub-step
                                    if rh[ln] == 1.0:
                                        aux[A_DELTA_NEXT, ln] = w1[0, ln] + 0.5 * (
                                            w1[0, ln] - w0[0, ln]
                                        )
                                        aux[A_ALT_NEXT, ln] = w1[1, ln] + 0.5 * (
                                            w1[1, ln] - w0[1, ln]
                                        )
                                        aux[A_ATR_NEXT, ln] = w1[2, ln] + 0.5 * (
                                            w1[2, ln] - w0[2, ln]
                                        )
                                    else:
                                        r_ = rh[ln]
                                        aux[A_DELTA_NEXT, ln] = w1[0, ln] + 0.5 * r_ * (
                                            w1[0, ln] - w0[0, ln]
                                        )
                                        aux[A_ALT_NEXT, ln] = w1[1, ln] + 0.5 * r_ * (
                                            w1[1, ln] - w0[1, ln]
                                        )
                                        aux[A_ATR_NEXT, ln] = w1[2, ln] + 0.5 * r_ * (
                                            w1[2, ln] - w0[2, ln]
                                        )
                                        rh[ln] = 1.0
                                for j in range(3):
                                    w0[j, ln] = w1[j, ln]
                                have_prev[ln] = True
                            elif stage == 2:  # tp + h/2 again
                                ts = tp + 0.5 * h
                                f = (ts - k * dt) / dt if two[ln] else (s + 0.5) / nkl
                                for i in range(NSTATE):
                                    yt[i, ln] = y[i, ln] + 0.5 * h * ks[1, i, ln]
                            else:  # tp + h
                                ts = tp + h
                                f = (ts - k * dt) / dt if two[ln] else (s + 1.0) / nkl
                                for i in range(NSTATE):
                                    yt[i, ln] = y[i, ln] + h * ks[2, i, ln]
                                aux[A_DELTA_NEXT, ln] = 2.0 * aux[A_DELTA_NEXT, ln] - w1[0, ln]
                                aux[A_ALT_NEXT, ln] = 2.0 * aux[A_ALT_NEXT, ln] - w1[1, ln]
                                aux[A_ATR_NEXT, ln] = 2.0 * aux[A_ATR_NEXT, ln] - w1[2, ln]
                            tsa[ln] = ts
                            gxs[ln] = g0[0, ln] + dg[0, ln] * f
                            dd[ln] = yt[S_DSW, ln] * inv_ratio[ln]
                            gys[ln] = g0[1, ln] + dg[1, ln] * f
                            gzs[ln] = g0[2, ln] + dg[2, ln] * f
                            # the driver's demand at this stage's speed (D10), 0 before t_brake
                            ad[ln] = 0.0
                            if ona[ln]:
                                ad[ln] = brake_fade(yt[S_U, ln], u_t, a_b, BRAKE_FADE_SPEED)
                        if not _any_active(act):  # every lane is past its sub-steps or stopped
                            continue
                        if BRAKING:  # the closure's constants: numba prunes the other forms
                            if FLAT:
                                eval_lanes(wk, p, True, True, stage == 0)
                            else:
                                eval_lanes(wk, p, True, full=stage == 0)
                        elif FLAT:
                            eval_lanes(wk, p, flat=True, full=stage == 0)
                        else:  # the open loop's general form (no braking code)
                            eval_lanes(wk, p, full=stage == 0)
                        for ln in range(LANES):  # evaluate's A_ADEM (eval_lanes writes 0)
                            aux[A_ADEM, ln] = ad[ln] if act[ln] != 0.0 else aux[A_ADEM, ln]
                            cntd[ln] = act[ln]  # the lanes whose evaluation counts
                        if stage == 0:  # the state and aux of every lane finite?
                            _finite_lanes(fin, y, aux)
                        for ln in range(nl):
                            if act[ln] == 0.0:
                                continue
                            tp = tpa[ln]
                            ts = tsa[ln]
                            lp = part if two[ln] else 0  # run_case's part of this lane
                            for i in range(NSTATE):
                                ks[stage, i, ln] = dso[i, ln]
                            if drv[ln]:  # run_case's driver code, statement for statement
                                d_near = dp[ln, D_NEAR]
                                t_far = dp[ln, D_FAR_T]
                                tau = dp[ln, D_TAU]
                                if stage == 0:
                                    # a delay-history sample: the angles and their exact rates at tp
                                    if nw[ln] == 0 or tp - t_last[ln] >= spacing[ln] - tol_r[ln]:
                                        sn = nw[ln] % nslot[ln]
                                        rt[ln, sn] = tp
                                        an, bn, af, bf = law.near_far_state(
                                            y[S_Y, ln], y[S_PSI, ln], y[S_U, ln], dso[S_Y, ln],
                                            y[S_R, ln], dso[S_U, ln], d_near, t_far,
                                        )  # fmt: skip
                                        rv[ln, sn, 0] = an
                                        rv[ln, sn, 1] = bn
                                        rv[ln, sn, 2] = af
                                        rv[ln, sn, 3] = bf
                                        nw[ln] += 1
                                        t_last[ln] = tp
                                    if not started[ln]:  # detection (D8) and the start (D9)
                                        t_detect[ln] = law.detect(
                                            tp, aux[A_ATR, ln], y[S_Y, ln], dp[ln, D_THR_ACC],
                                            dp[ln, D_THR_Y], t_detect[ln],
                                        )  # fmt: skip
                                        if t_detect[ln] < math.inf:
                                            t_go[ln] = law.start_time(
                                                t_detect[ln], dp[ln, D_T_WARN], dp[ln, D_REACT]
                                            )
                                if started[ln] or (stage == 0 and tp >= t_go[ln] - eps_t):
                                    # the perceived angles and rates at ts - tau (tau = 0: now)
                                    if tau > 0.0:
                                        nsl_ = nslot[ln]
                                        thn, rn, thf, rf, icn = _delay_read(
                                            rt[ln, :nsl_], rv[ln, :nsl_], nw[ln], ic[ln], ts - tau,
                                            tol_r[ln],
                                        )  # fmt: skip
                                        ic[ln] = icn
                                    else:
                                        thn, rn, thf, rf = law.near_far_state(
                                            yt[S_Y, ln], yt[S_PSI, ln], yt[S_U, ln], dso[S_Y, ln],
                                            yt[S_R, ln], dso[S_U, ln], d_near, t_far,
                                        )  # fmt: skip
                                    if not started[ln]:  # latch the law at t0 (D3)
                                        started[ln] = True
                                        summ[ln, K_T_START] = tp
                                        lat[0, ln] = thn
                                        lat[1, ln] = thf
                                        lat[2, ln] = y[S_DSW, ln]
                                    k_far = dp[ln, D_KFAR]
                                    k_near = dp[ln, D_KNEAR]
                                    k_int = dp[ln, D_KINT]
                                    phi_max = dp[ln, D_PHIMAX]
                                    phi = law.two_point_command(
                                        thn, thf, yt[S_DZ, ln], lat[0, ln], lat[1, ln], lat[2, ln],
                                        k_far, k_near, k_int,
                                    )  # fmt: skip
                                    if dp[ln, D_LEAD] != 0.0:
                                        phi += law.lead_term(
                                            rn, rf, thn, k_far, k_near, k_int, dp[ln, D_LEAD]
                                        )
                                    phi = law.limit_angle(phi, phi_max)
                                    ks[stage, S_DZ, ln] = law.integrator_rate(
                                        thn, phi, phi_max, k_int
                                    )
                                    ks[stage, S_DSW, ln] = law.neuromuscular_rate(
                                        phi, yt[S_DSW, ln], dp[ln, D_TN], dp[ln, D_RATEMAX]
                                    )
                                    if not math.isfinite(thn + thf + rn + rf):
                                        status[ln] = STATUS_DELAY  # outside the stored window
                                        summ[ln, K_DELAY_T] = ts
                                        stop[ln] = True
                                        live[ln] = False
                                        cntd[ln] = 0.0  # (run_case counts nothing of it)
                                        continue
                            if stage != 0:
                                continue
                            w1[0, ln] = aux[A_DELTA_NEXT, ln]
                            w1[1, ln] = aux[A_ALT_NEXT, ln]
                            w1[2, ln] = aux[A_ATR_NEXT, ln]
                            if fin[ln] == 0.0:  # a state or aux value not finite
                                status[ln] = STATUS_FAILED
                                stop[ln] = True
                                live[ln] = False
                                continue
                            if s == 0 and lp == 0:  # a record sample: monitor, envelope, history
                                _lane_copy(y, aux, ln, yl, al)
                                _monitor_point(
                                    tp, yl, al, summ[ln], ev[ln], dp[ln], ks[0, S_DSW, ln], p
                                )
                                ay = abs(yl[S_Y])
                                if ay > max_y[ln]:
                                    max_y[ln] = ay
                                while ie[ln] < nenv and tp >= ie[ln] * env_dt - eps_t:
                                    env[ln, ie[ln]] = max_y[ln]
                                    ie[ln] += 1
                                if history:
                                    _write_row(hist[ln], k, yl, al)
                                rows[ln] = k + 1
                            u_ = y[S_U, ln]
                            v_ = y[S_V, ln]
                            speed = math.sqrt(u_ * u_ + v_ * v_)
                            if summ[ln, K_T_STOP] == np.inf and speed <= STOP_SPEED:
                                summ[ln, K_T_STOP] = tp
                                if sp_prev[ln] > STOP_SPEED:
                                    summ[ln, K_T_STOP] = t_prev[ln] + (tp - t_prev[ln]) * (
                                        (sp_prev[ln] - STOP_SPEED) / (sp_prev[ln] - speed)
                                    )
                            sp_prev[ln] = speed
                            t_prev[ln] = tp
                            if ev[ln, E_SLOW] < 0.0 and (
                                abs(u_) < u_reg or speed - half_d * abs(y[S_R, ln]) < u_reg
                            ):
                                ev[ln, E_SLOW] = tp
                            vm = v_min[ln]
                            if tp >= t_b:  # braking: against the speed the demand alone leaves
                                v0 = speeds[ln]
                                u_cmd = max(min(u_t, v0), v0 - a_b * (tp - t_b))
                                vm = min(f_min * u_cmd, u_cmd - abs(scales[ln]) * vg_peak)
                            if abs(aux[A_BODY_BETA, ln]) > spin_beta or speed < vm:
                                status[ln] = STATUS_SPIN
                                ev[ln, E_SPIN] = tp
                                if s != 0 or lp != 0:  # the state enters the maxima, not the rows
                                    _lane_copy(y, aux, ln, yl, al)
                                    _monitor_point(
                                        tp, yl, al, summ[ln], ev[ln], dp[ln], ks[0, S_DSW, ln], p
                                    )
                                    max_y[ln] = max(max_y[ln], abs(yl[S_Y]))
                                stop[ln] = True
                                live[ln] = False
                                continue
                            if last:
                                stop[ln] = True
                        # the evaluation's counts and events (run_case's), for the lanes that
                        # counted: counts packed; the events' lane loop only when some lane
                        # has one (a loop failure, a lifted or saturated tyre, a short brake)
                        if _count_evaluations(cnt, aux, cntd):
                            for ln in range(nl):
                                if cntd[ln] == 0.0:
                                    continue
                                ts = tsa[ln]
                                if aux[A_CONV, ln] == 0.0:
                                    cnt[3, ln] += 1.0
                                    if ev[ln, E_LOOP] < 0.0:
                                        ev[ln, E_LOOP] = ts
                                for i in range(4):
                                    if aux[A_W + i, ln] <= 0.0 and ev[ln, E_LIFT + i] < 0.0:
                                        ev[ln, E_LIFT + i] = ts
                                    if aux[A_SAT + i, ln] != 0.0 and ev[ln, E_SAT + i] < 0.0:
                                        ev[ln, E_SAT + i] = ts
                                if ev[ln, E_SIDE] < 0.0 and (
                                    (aux[A_W, ln] <= 0.0 and aux[A_W + 2, ln] <= 0.0)
                                    or (aux[A_W + 1, ln] <= 0.0 and aux[A_W + 3, ln] <= 0.0)
                                ):
                                    ev[ln, E_SIDE] = ts
                                if aux[A_BRAKE_SHORT, ln] != 0.0:
                                    cnt[4, ln] += 1.0
                                    if ev[ln, E_BRAKE] < 0.0:
                                        ev[ln, E_BRAKE] = ts
                    for ln in range(nl):  # the RK4 update of the lanes that took this part
                        if stop[ln] or (part == 0 and not two[ln]):
                            continue
                        h6 = hpa[ln] / 6.0
                        for i in range(NSTATE):
                            y[i, ln] = y[i, ln] + h6 * (
                                ks[0, i, ln]
                                + 2.0 * ks[1, i, ln]
                                + 2.0 * ks[2, i, ln]
                                + ks[3, i, ln]
                            )
            anyl = False
            for ln in range(nl):
                if live[ln] and status[ln] != STATUS_OK:
                    live[ln] = False
                anyl = anyl or live[ln]
            if not anyl:
                break
            k += 1
        for ln in range(nl):
            sml = summ[ln]
            while ie[ln] < nenv:
                env[ln, ie[ln]] = max_y[ln]
                ie[ln] += 1
            if sml[K_MIN_W] == np.inf:
                sml[K_MIN_W] = 0.0
            sml[K_N_LOOP_FAIL] = cnt[3, ln]
            sml[K_N_EVAL] = cnt[0, ln]
            sml[K_SUM_ITER] = cnt[1, ln]
            sml[K_MAX_ITER] = cnt[2, ln]
            sml[K_STATUS] = status[ln]
            sml[K_N_ROWS] = rows[ln]
            sml[K_MAX_NSUB] = max_nk[ln]
            sml[K_N_BRAKE_SHORT] = cnt[4, ln]
            sml[K_T_DETECT] = t_detect[ln]
            if sml[K_LANE_MAX_OVER] == -np.inf:
                sml[K_LANE_MAX_OVER] = 0.0

    return run_block


#: the four variants of run_block, (braking, flat tyre) -> dispatcher (compiled on first use)
_RUN_BLOCKS = {(b, f): _make_run_block(b, f) for b in (False, True) for f in (False, True)}
#: the open loop's general form (the names the rest of quakedrive and the docs use)
run_block = _RUN_BLOCKS[(False, False)]


def block_kernel(braking: bool, flat_tyre: bool):
    """The :func:`run_block` variant for a batch: braking or not, a tyre with E = 0 or not."""
    return _RUN_BLOCKS[(bool(braking), bool(flat_tyre))]


def flat_tyre(e_lat: float) -> bool:
    """Whether a tyre of lateral curvature factor ``e_lat`` [-] runs :func:`eval_lanes`' flat
    form (E = 0): the one place this rule lives (:func:`run_batch_lanes`, the paper's
    compile-ahead)."""
    return e_lat == 0.0


def run_batch_lanes(
    gx, gy, gz, dt, nsub, scales, speeds, vg_peak, p, env_dt, history, hist, summ, env, ev, dp,
    bp,
):  # fmt: skip
    """:func:`quakedrive.kernel.run_batch` on the lane kernel (the same arguments): blocks of
    LANES cases (the last block padded: masked lanes, no output), shared out among
    ``numba.get_num_threads()`` threads (:func:`quakedrive.threads.parallel_for`).

    A plain Python loop over :func:`run_block` (compiled ``nogil``), not a numba ``prange``:
    a parallel numba function is one more compilation of the whole kernel (its own typing and
    an O3 pass over the linked block code: ~5 s of a cold compile of ~24 s,
    docs/performance.md), and a block (8 cases x the record) runs for milliseconds, so one
    Python call per block costs nothing measurable.  Each block writes only its own rows, so
    the numbers do not depend on the thread count or on which thread runs a block.

    The variant of :func:`run_block` (:func:`block_kernel`) follows from the batch: braking
    when ``bp`` brakes (``bp[0] < inf``), the flat tyre when E = 0 (:func:`flat_tyre`); the
    variants are separate compilations, so a run that does not brake never compiles the
    braking code."""
    if p.size != NPARAM:
        raise ValueError("p must have NPARAM entries (model.pack_parameters)")
    if dp.shape[0] != scales.size or dp.shape[1] != ND:
        raise ValueError("dp must be (ncase, ND) (driver.pack.pack_drivers)")
    # the parameters as a tuple of scalars: passed by value into the model functions, so the
    # hot loop does no reference counting on an array
    pt = tuple(float(x) for x in p)
    ncase = scales.size
    # the variant of run_block: braking, and eval_lanes' flat form for a tyre without
    # curvature factor (E = 0)
    kern = block_kernel(bp[0] < np.inf, flat_tyre(p[P_ELAT]))

    def block(b: int) -> None:
        c0 = b * LANES
        c1 = min(ncase, c0 + LANES)
        hb = hist[c0:c1] if history else hist
        kern(
            gx, gy, gz, dt, nsub, scales[c0:c1], speeds[c0:c1], vg_peak, pt, env_dt,
            history, hb, summ[c0:c1], env[c0:c1], ev[c0:c1], dp[c0:c1], bp,
        )  # fmt: skip

    parallel_for((ncase + LANES - 1) // LANES, block)


def lanes_apply(p: np.ndarray) -> bool:
    """Whether a batch runs on the lane kernel: any driver and any braking, without a fixed
    slip ratio (Eq. 10 calls exp) and with at least one loop iteration."""
    return p[P_SLIP] == 0.0 and p[P_MAXIT] >= 1
