"""THE compiled integrator: RK4 over many cases of one record (internal).

The open loop, the steering driver and braking run on its lane form, :mod:`quakedrive.lanes`
(cases in SIMD lanes, the same model functions, step control, driver and braking code); this
scalar kernel runs a fixed slip ratio, batches of fewer than ``simulation.MIN_LANE_CASES``
cases (the same numbers) and every case with ``simulation.USE_LANES = False``.

One call integrates every case (a (scale, speed) pair on one record) in a ``prange`` loop.  Each
sample interval dt of the record is split into RK4 sub-steps: ``nsub`` (from the user's step
and the vertical modes, chosen by the caller) or more when the lateral/yaw modes of the state at
the start of the interval need it for stability (:func:`substeps`; their decay rate grows as
1/speed).  The ground acceleration is interpolated linearly inside the interval.  Nothing is
allocated per step: each case owns a few length-NSTATE work vectors.

At every record sample the first RK4 stage (the derivative at the current state, so it costs
nothing) feeds the monitors: running maxima, minimum tyre load, the envelope of |Y| and -- in
history mode -- one history row; so the summary is exactly the maxima of the history.  Tyre
events (lift-off, saturation: first time per tyre; two-wheel lift of one side) and loop
failures are checked at every evaluation of the derivatives (every RK4 stage), so that no
force is ever zeroed unflagged.
A case stops at a spin-out (status 1), when a state becomes non-finite (status 2: failed) or
when the step control would need more than NSUB_MAX sub-steps (status 3: failed); its summary
then holds the values up to the last good point.  Lift-off and loop failures do not stop a case:
they are events, and ``simulation`` turns them into the status (``lift-off``, ``failed``).

Structure (for changes to come): one RK4 integrator; per case a state vector, a stage vector,
the 4 x NSTATE block of stage derivatives and the aux vector (allocated once per case); the
sub-step count is chosen per record interval by :func:`substeps`; the four stages call
:func:`quakedrive.model.evaluate` at one inlined site; monitors run at the first stage of each
record sample, events at every stage.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numba.np.unsafe.ndarray import to_fixed_tuple

from quakedrive.driver import law
from quakedrive.driver.braking import BRAKE_FADE_SPEED, STOP_SPEED, brake_fade
from quakedrive.driver.pack import (
    D_ACTIVE,
    D_FAR_T,
    D_FRONT,
    D_HALF_W,
    D_KFAR,
    D_KINT,
    D_KNEAR,
    D_LANE_HALF,
    D_LEAD,
    D_NEAR,
    D_PHIMAX,
    D_RATEMAX,
    D_RATIO,
    D_REACT,
    D_REAR,
    D_T_WARN,
    D_TAU,
    D_THR_ACC,
    D_THR_Y,
    D_TN,
    D_Y0,
    ND,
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
    A_FX,
    A_FY,
    A_ITER,
    A_PHI,
    A_SAT,
    A_SLIP,
    A_THETA,
    A_W,
    NAUX,
    NPARAM,
    NSTATE,
    P_D,
    P_MIN_SPEED_FRACTION,
    P_SPIN_BETA,
    P_U_REG,
    P_W0F,
    S_DSW,
    S_DZ,
    S_PHI,
    S_PHID,
    S_PSI,
    S_R,
    S_U,
    S_V,
    S_X,
    S_Y,
    S_Z1,
    S_Z1D,
    S_Z2,
    S_Z2D,
    evaluate,
    fill_brake_slips,
    lateral_stiffness_bound,
)
from quakedrive.numba_cache import drop_stale_cache

drop_stale_cache(
    __file__,
    ("model.py", "tyre.py", "vecmath.py", "driver/law.py", "driver/pack.py", "driver/braking.py"),
)

# -- summary slots ------------------------------------------------------------------------
(
    K_MAX_V,
    K_MAX_R,
    K_MAX_Y,
    K_FINAL_PSI,
    K_MAX_ATR,
    K_MAX_ALT,
    K_MIN_W,
    K_MAX_LTR,
    K_FU_FRONT,
    K_FU_REAR,
    K_MAX_BODY_BETA,
    K_MAX_PHI,
    K_MAX_DELTA,
    K_STATUS,
    K_T_END,
    K_N_ROWS,
    K_N_LOOP_FAIL,
    K_MAX_ITER,
    K_N_EVAL,
    K_SUM_ITER,
    K_MAX_NSUB,  # most sub-steps taken in one record interval (dt_sim_s = dt / it)
    K_T_DETECT,  # the driver's detection time [s] (D8), inf: never
    K_T_START,  # the driver's start t0 [s] (D9, latched at a step boundary), inf: never
    K_MAX_SW,  # largest |steering-wheel angle| [rad] at the record samples
    K_MAX_SW_RATE,  # largest |steering-wheel rate| [rad/s] at the record samples (D5)
    K_LANE_T_DEPART,  # first time a body corner is beyond a lane edge [s], inf: never
    K_LANE_MAX_OVER,  # largest distance of a corner beyond an edge [m] (<= 0: never out)
    K_LANE_LAST_OVER,  # that distance at the last monitored point [m] (<= 0: inside)
    K_LANE_T_LAST,  # time of the last monitored point [s]
    K_DELAY_T,  # time of a read outside the delay history [s] (STATUS_DELAY), else -1
    K_LANE_LAST_EXACT,  # 1: K_LANE_LAST_OVER is exact, 0: an upper bound <= 0 (_lane_monitor)
    K_LANE_PREV_Y,  # Y [m] and psi [rad] of the last monitored point
    K_LANE_PREV_PSI,
    K_T_STOP,  # first time the speed relative to the road fell to STOP_SPEED [s] (inf: never)
    K_DIST,  # X at the last monitored time [m]: distance travelled along the road
    K_FINAL_SPEED,  # sqrt(u^2 + v^2) at the last monitored time [m/s]
    K_MAX_SLIP,  # max |wheel slip ratio| at the record samples [-]
    K_N_BRAKE_SHORT,  # evaluations in which a wheel's braking share exceeded its peak
) = range(38)
NSUM = 38

#: kernel status codes; STATUS_UNSTABLE: the step control would need more than NSUB_MAX
#: sub-steps per sample interval (the case stops, like a failed one)
STATUS_OK, STATUS_SPIN, STATUS_FAILED, STATUS_UNSTABLE = 0, 1, 2, 3
#: the driver asked its delay history for a time outside the stored window (never guessed)
STATUS_DELAY = 4
STATUS_NAMES = ("ok", "spin-out", "failed", "failed", "failed")

#: RK4's stability interval on the negative real axis: |R(z)| <= 1 for -2.785 <= z <= 0,
#: R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24 (Hairer & Wanner, Solving ODEs II, Sec. IV.2).
RK4_REAL_STABILITY = 2.785
#: fraction of it allowed for h * (decay-rate bound) of the lateral/yaw modes
STEP_SAFETY = 0.5
#: most RK4 sub-steps per sample interval; a state needing more stops with STATUS_UNSTABLE
NSUB_MAX = 100_000

# -- event slots (first time [s], -1 if none) --------------------------------------------
E_LIFT = 0  # 4 tyres
E_SAT = 4  # 4 tyres
E_SPIN = 8
E_LOOP = 9
E_SLOW = 10  # the low-speed regularisation of the slip angles became active
E_SIDE = 11  # both tyres of one side (11 and 21, or 12 and 22) at zero load: rollover onset
E_BRAKE = 12  # a wheel's braking share exceeded its peak Dx (10c): the demand is not met
NEV = 13
TYRES = ("11", "12", "21", "22")

# -- history columns: the state, then these aux entries -----------------------------------
HIST_AUX = np.array(
    [A_DELTA]
    + [A_BETA + i for i in range(4)]
    + [A_W + i for i in range(4)]
    + [A_FY + i for i in range(4)]
    + [A_ALT, A_ATR, A_PHI, A_THETA, A_BODY_BETA]
    + [A_FX + i for i in range(4)]
    + [A_SLIP + i for i in range(4)]
    + [A_ADEM],
    dtype=np.int64,
)
NHIST = NSTATE + HIST_AUX.size


@njit(cache=True, error_model="numpy")
def _init_summary(summ, ev, env) -> None:
    summ[:] = 0.0
    summ[K_MIN_W] = np.inf
    summ[K_T_DETECT] = np.inf
    summ[K_T_START] = np.inf
    summ[K_LANE_T_DEPART] = np.inf
    summ[K_LANE_MAX_OVER] = -np.inf
    summ[K_LANE_T_LAST] = -1.0
    summ[K_DELAY_T] = -1.0
    summ[K_T_STOP] = np.inf
    ev[:] = -1.0
    env[:] = 0.0


@njit(cache=True, error_model="numpy", forceinline=True)
def _monitor(t, y, aux, summ, ev) -> None:
    """Update the running maxima and the first-occurrence events at time t."""
    summ[K_MAX_V] = max(summ[K_MAX_V], abs(y[S_V]))
    summ[K_MAX_R] = max(summ[K_MAX_R], abs(y[S_R]))
    summ[K_MAX_Y] = max(summ[K_MAX_Y], abs(y[S_Y]))
    summ[K_FINAL_PSI] = y[S_PSI]
    summ[K_MAX_ATR] = max(summ[K_MAX_ATR], abs(aux[A_ATR]))
    summ[K_MAX_ALT] = max(summ[K_MAX_ALT], abs(aux[A_ALT]))
    w11 = aux[A_W]
    w12 = aux[A_W + 1]
    w21 = aux[A_W + 2]
    w22 = aux[A_W + 3]
    summ[K_MIN_W] = min(summ[K_MIN_W], min(min(w11, w12), min(w21, w22)))
    # load-transfer ratio of the contact loads that can exist: a lifted tyre (W <= 0) carries
    # none (the raw W of Eq. 15 would put a tyre in tension), so 0 <= LTR <= 1
    left = max(w11, 0.0) + max(w21, 0.0)
    right = max(w12, 0.0) + max(w22, 0.0)
    tot = left + right
    ltr = abs(left - right) / tot if tot > 0.0 else 1.0
    summ[K_MAX_LTR] = max(summ[K_MAX_LTR], ltr)
    df = aux[A_DPK] + aux[A_DPK + 1]
    dr = aux[A_DPK + 2] + aux[A_DPK + 3]
    fuf = abs(aux[A_FY] + aux[A_FY + 1]) / df if df > 0.0 else 1.0
    fur = abs(aux[A_FY + 2] + aux[A_FY + 3]) / dr if dr > 0.0 else 1.0
    summ[K_FU_FRONT] = max(summ[K_FU_FRONT], fuf)
    summ[K_FU_REAR] = max(summ[K_FU_REAR], fur)
    summ[K_MAX_BODY_BETA] = max(summ[K_MAX_BODY_BETA], abs(aux[A_BODY_BETA]))
    summ[K_MAX_PHI] = max(summ[K_MAX_PHI], abs(aux[A_PHI]))
    summ[K_MAX_DELTA] = max(summ[K_MAX_DELTA], abs(aux[A_DELTA]))
    summ[K_T_END] = t
    summ[K_DIST] = y[S_X]
    summ[K_FINAL_SPEED] = math.sqrt(y[S_U] * y[S_U] + y[S_V] * y[S_V])
    for i in range(4):
        summ[K_MAX_SLIP] = max(summ[K_MAX_SLIP], abs(aux[A_SLIP + i]))


# -- the driver's delay history (docs/driver.md, "The true delay") -----------------------
#: channels of a delay-history sample: theta_near, its rate, theta_far, its rate
R_NEAR, R_NEAR_RATE, R_FAR, R_FAR_RATE = 0, 1, 2, 3


@njit(cache=True, error_model="numpy")
def delay_slots(delay_s: float, spacing_s: float) -> int:
    """Samples the delay history keeps for a delay ``delay_s`` at sample spacing ``spacing_s``
    (>= spacing_s, < 2 spacing_s apart, the RK4 step <= spacing_s): ceil(tau/H) + 4.

    A read at t - tau (t a sub-step start, the newest sample at most one spacing back) needs
    the sample before it, at most tau + 2 H behind the newest: tau/H + 3 samples, one spare.
    """
    return int(math.ceil(delay_s / spacing_s - 1e-9)) + 4


@njit(cache=True, error_model="numpy", forceinline=True)
def _delay_read(rt, rv, nw, ic, tq, tol):
    """The perceived (theta_near, rate, theta_far, rate) at ``tq`` from the timed samples.

    Sample i (i < nw, the number written) lives in slot i % n: time ``rt``, values ``rv``.
    Before t = 0 the history is constant (the rates 0); at a sample its stored values; between
    two samples a and b the cubic Hermite interpolant on [t_a, t_b] (error O(H^4), as RK4) and
    its derivative.  A time newer than the newest sample or older than the oldest kept is
    outside the window: NaN (the kernel stops the case, STATUS_DELAY).  ``ic`` is a cursor on
    the sample at or before the last query (the queries run forward in time); returned
    updated with the values.
    """
    n = rt.size
    oldest = max(0, nw - n)
    nan = math.nan
    if tq <= 0.0:
        if oldest > 0:
            return nan, nan, nan, nan, ic
        return rv[0, R_NEAR], 0.0, rv[0, R_FAR], 0.0, ic
    j = nw - 1
    sj = j % n
    if tq > rt[sj] + tol:
        return nan, nan, nan, nan, ic
    if tq >= rt[sj] - tol:
        return rv[sj, 0], rv[sj, 1], rv[sj, 2], rv[sj, 3], ic
    if ic < oldest:
        ic = oldest
    while ic + 1 < nw and rt[(ic + 1) % n] <= tq:
        ic += 1
    while ic > oldest and rt[ic % n] > tq:
        ic -= 1
    a = ic % n
    if rt[a] > tq:
        return nan, nan, nan, nan, ic
    b = (ic + 1) % n
    hab = rt[b] - rt[a]
    x = tq - rt[a]
    thn = law.hermite(rv[a, 0], rv[a, 1], rv[b, 0], rv[b, 1], hab, x)
    rn = law.hermite_rate(rv[a, 0], rv[a, 1], rv[b, 0], rv[b, 1], hab, x)
    thf = law.hermite(rv[a, 2], rv[a, 3], rv[b, 2], rv[b, 3], hab, x)
    rf = law.hermite_rate(rv[a, 2], rv[a, 3], rv[b, 2], rv[b, 3], hab, x)
    return thn, rn, thf, rf, ic


@njit(cache=True, error_model="numpy", forceinline=True)
def _lane_over(yy, psi, lane_half, half_w, front, rear) -> float:
    """Distance [m] of the body's outermost corner beyond a lane edge (< 0: inside): the
    footprint's corners (front, +-half_w), (-rear, +-half_w) at Y + x_b sin psi + y_b cos psi
    (docs/driver.md, "Outcomes")."""
    sp = math.sin(psi)
    cp = math.cos(psi)
    a = front * sp
    b = -rear * sp
    wc = half_w * abs(cp)
    left = (yy + max(a, b)) + wc
    right = (yy + min(a, b)) - wc
    return max(left - lane_half, -lane_half - right)


@njit(cache=True, error_model="numpy", forceinline=True)
def _lane_monitor(t, y, summ, lane_half, half_w, front, rear) -> None:
    """Lane departure at time t (:func:`_lane_over`); the first crossing is interpolated
    linearly from the previous monitored point (as driver.outcomes.lane_departure).

    Cheap while well inside: |Y| + max(front, rear) |psi| + half_w - lane_half bounds the
    excursion from above (|sin psi| <= |psi|, |cos psi| <= 1); when it is <= 0 the body is
    inside and the bound stands in for the excursion (only its sign is used: the reported
    excursion is max(0, .)), and the exact value of that point is computed only if the next
    one is the first outside (for the interpolation).
    """
    yy = y[S_Y]
    psi = y[S_PSI]
    over = abs(yy) + max(front, rear) * abs(psi) + half_w - lane_half
    exact = over > 0.0
    if exact:
        over = _lane_over(yy, psi, lane_half, half_w, front, rear)
    if over > 0.0 and summ[K_LANE_T_DEPART] == math.inf:
        t_prev = summ[K_LANE_T_LAST]
        if t_prev < 0.0:  # out at the first point
            summ[K_LANE_T_DEPART] = t
        else:
            g0 = summ[K_LANE_LAST_OVER]
            if summ[K_LANE_LAST_EXACT] == 0.0:
                g0 = _lane_over(
                    summ[K_LANE_PREV_Y], summ[K_LANE_PREV_PSI], lane_half, half_w, front, rear
                )
            summ[K_LANE_T_DEPART] = t_prev + (-g0 / (over - g0)) * (t - t_prev)
    summ[K_LANE_MAX_OVER] = max(summ[K_LANE_MAX_OVER], over)
    summ[K_LANE_LAST_OVER] = over
    summ[K_LANE_LAST_EXACT] = 1.0 if exact else 0.0
    summ[K_LANE_PREV_Y] = yy
    summ[K_LANE_PREV_PSI] = psi
    summ[K_LANE_T_LAST] = t


@njit(cache=True, error_model="numpy", forceinline=True)
def _monitor_point(t, y, aux, summ, ev, dp, sw_rate, p) -> None:
    """Everything a monitored point updates, in both kernels (a record sample, and the point
    where a case spins out): the slips of the braking wheels (in ``aux``), the maxima and
    events (:func:`_monitor`), the lane (:func:`_lane_monitor`, the footprint from the
    driver row ``dp``), the steering-wheel angle's and rate's maxima (``sw_rate`` [rad/s],
    the state derivative's)."""
    fill_brake_slips(aux, p)
    _monitor(t, y, aux, summ, ev)
    _lane_monitor(t, y, summ, dp[D_LANE_HALF], dp[D_HALF_W], dp[D_FRONT], dp[D_REAR])
    summ[K_MAX_SW] = max(summ[K_MAX_SW], abs(y[S_DSW]))
    summ[K_MAX_SW_RATE] = max(summ[K_MAX_SW_RATE], abs(sw_rate))


@njit(cache=True, error_model="numpy", forceinline=True)
def _write_row(hist, row, y, aux) -> None:
    for i in range(NSTATE):
        hist[row, i] = y[i]
    for j in range(HIST_AUX.size):
        hist[row, NSTATE + j] = aux[HIST_AUX[j]]


@njit(cache=True, error_model="numpy", forceinline=True)
def substeps(y, aux, nsub, dt, p) -> int:
    """RK4 sub-steps for the sample interval starting at state ``y``: ``nsub`` unless the
    lateral/yaw modes need more for stability.

    h = dt / n must satisfy h * lambda <= STEP_SAFETY * RK4_REAL_STABILITY with lambda the
    bound of :func:`quakedrive.model.lateral_stiffness_bound` (it grows as 1/speed, down to
    the slip-speed floor), evaluated with the largest tyre load of the last evaluation
    (``aux``; the static front load at the start).  Returns NSUB_MAX + 1 when even NSUB_MAX
    sub-steps would not do.  At highway speed the bound is far below the limit and this
    returns ``nsub`` itself, so the step is dt / ceil(dt / dt_sim) as without the control.
    """
    return substeps_of(
        y[S_U], y[S_V], y[S_R], aux[A_W], aux[A_W + 1], aux[A_W + 2], aux[A_W + 3], nsub, dt, p
    )


@njit(cache=True, error_model="numpy", forceinline=True)
def substeps_of(u, v, r, w11, w12, w21, w22, nsub, dt, p) -> int:
    """:func:`substeps` from the values (u, v, r of the state, the four loads of the last
    evaluation): the one implementation, for the scalar and the lane kernel."""
    wmax = max(max(w11, w12), max(w21, w22))
    wmax = max(wmax, p[P_W0F])
    lam = lateral_stiffness_bound(u, v, r, wmax, p)
    lim = STEP_SAFETY * RK4_REAL_STABILITY
    if lam * (dt / nsub) <= lim:
        return nsub
    need = lam * dt / lim
    if not need <= NSUB_MAX:  # also catches a NaN bound
        return NSUB_MAX + 1
    return max(nsub, int(math.ceil(need)))


@njit(cache=True, error_model="numpy")
def run_case(
    gx, gy, gz, dt, nsub, scale, v0, vg_peak, p, env_dt, history, hist, summ, env, ev, dp, bp
) -> None:
    """Integrate one case; results go into ``summ`` (NSUM,), ``env``, ``ev`` (NEV,) and, if
    ``history``, ``hist`` (n, NHIST).

    Parameters
    ----------
    gx, gy, gz : ndarray (n,)
        Ground acceleration in road axes [m/s2] at the record's samples (unscaled).
    dt : float
        Sampling interval [s].
    nsub : int
        Least RK4 sub-steps per sample interval (step dt/nsub); :func:`substeps` adds more
        where the state needs them.
    scale : float
        Factor on the ground acceleration.
    v0 : float
        Initial speed [m/s] (0 = standstill).
    vg_peak : float
        Peak horizontal ground speed of the unscaled motion [m/s] (the most the ground alone
        can change the relative speed by; see the spin-out test below).
    p : tuple of float
        Packed parameters (:func:`quakedrive.model.pack_parameters`) as a tuple (see
        :func:`run_batch`).
    env_dt : float
        Interval of the |Y| envelope [s]; ``env`` has one entry per multiple of it.
    dp : ndarray (ND,)
        The case's driver row (:mod:`quakedrive.driver.pack`): lane and footprint always,
        the driver when ``dp[D_ACTIVE]`` (else every driver computation is skipped).

    bp : ndarray (3,)
        Braking (docs/driver.md D10): t_brake [s] (inf: no braking), the deceleration demand
        a [m/s2] and the target speed u_t [m/s].

    Notes
    -----
    The derivatives are :func:`quakedrive.model.evaluate` inlined here on scalars, at one call
    site (a loop over the four RK4 stages), and everything else of an evaluation is written
    out in this function: an array passed into an inlined function costs two atomic
    reference-count operations per call, which were a fifth of the run time.

    Braking: the demand :func:`quakedrive.driver.braking.brake_fade` of the stage's u is
    passed to ``evaluate`` at every stage from t_brake on; the sub-step that contains t_brake
    is split there into two RK4 steps, so that the onset (a jump of the deceleration) falls on
    a step boundary whatever the step.  The fade's slope 2 a/eps enters the step control.

    Spin-out: |body slip| > spin_out_beta, or the speed below v_min = min(f V0, V0 - |scale|
    vg_peak) (f = min_speed_fraction).  The second term keeps the speed test for what it
    means, speed lost to sliding tyres: with free-rolling tyres the ground can change the
    relative speed by at most its own speed, so a crawling or standing car (V0 <= vg_peak)
    is never declared spun out by the ground moving under it.  At highway speed v_min = f V0.
    While braking V0 is replaced by the speed the demand alone leaves, u_cmd(t) = max(min(u_t,
    V0), V0 - a (t - t_brake)): commanded braking is never a spin-out (docs/driver.md, sec. 5).

    The driver (docs/driver.md D1-D9, D17; section 9): its states z, delta_sw are
    the last two of the state; delta_d = delta_sw / i_s enters the loop of Eq. (17) (D7).  The
    perceived angles and their rates are stored at sub-step starts into a timed delay history
    (one per case, allocated here once), at least H = dt / nsub apart (the base step; the
    step-control sub-steps in between are not stored), and read at every stage time minus
    tau by the cubic Hermite interpolant of the two neighbouring samples, whatever the
    current step.  With a delay the step is at most tau / 2, so every read lies inside the
    stored window; a read outside it stops the case (STATUS_DELAY), never a guess.  Detection
    and the start are checked at sub-step starts; the driver starts at the first one at or
    after min(t_detect, t_warning) + t_reaction, where the law is latched.
    """
    n = gx.size
    nenv = env.size
    _init_summary(summ, ev, env)
    y = np.zeros(NSTATE)
    yt = np.zeros(NSTATE)
    ks = np.zeros((4, NSTATE))  # the RK4 stage derivatives k1..k4, one contiguous block
    aux = np.zeros(NAUX)
    y[S_U] = v0
    y[S_Y] = dp[D_Y0]  # 0.0 but for a start off the lane centre (driver.pack)
    spin_beta = p[P_SPIN_BETA]
    f_min = p[P_MIN_SPEED_FRACTION]
    v_min = min(f_min * v0, v0 - abs(scale) * vg_peak)
    u_reg = p[P_U_REG]
    half_d = 0.5 * p[P_D]
    # -- the driver (read once; nothing of it runs when drv is False)
    drv = dp[D_ACTIVE] != 0.0
    tau = dp[D_TAU]
    inv_ratio = 1.0 / dp[D_RATIO] if drv else 0.0
    d_near = dp[D_NEAR]
    t_far = dp[D_FAR_T]
    k_far = dp[D_KFAR]
    k_near = dp[D_KNEAR]
    k_int = dp[D_KINT]
    lead = dp[D_LEAD]
    lag = dp[D_TN]
    phi_max = dp[D_PHIMAX]
    rate_max = dp[D_RATEMAX]
    thr_acc = dp[D_THR_ACC]
    thr_y = dp[D_THR_Y]
    t_go = math.inf  # min(t_detect, t_warning) + t_reaction once known
    if drv:
        t_go = dp[D_T_WARN] + dp[D_REACT]
        if tau > 0.0:  # the step at most tau / 2 (every read inside the stored window)
            nsub = max(nsub, int(math.ceil(2.0 * dt / tau - 1e-9)))
    spacing = dt / nsub  # the delay history's least sample spacing H
    nslot = delay_slots(tau, spacing) if drv else 1
    rt = np.zeros(nslot)  # sample times
    rv = np.zeros((nslot, 4))  # theta_near, rate, theta_far, rate
    nw = 0  # samples written
    ic = 0  # read cursor
    t_last = 0.0
    tol_r = 1e-9 * spacing
    t_detect = math.inf
    started = False
    thn0 = thf0 = phi0 = 0.0
    status = STATUS_OK
    ie = 0
    max_y = 0.0
    rows = 0
    eps_t = 1e-9 * dt
    t_b = bp[0]
    a_b = bp[1]
    u_t = bp[2]
    braking = t_b < np.inf
    nsub_b = nsub  # least sub-steps: the fade of the demand is a mode of rate 2 a/eps
    if braking:
        need_b = 2.0 * a_b / BRAKE_FADE_SPEED * dt / (STEP_SAFETY * RK4_REAL_STABILITY)
        nsub_b = max(nsub, int(math.ceil(need_b)))
    sp_prev = t_prev = 0.0
    n_short = 0.0
    have_prev = False
    w0d = w0l = w0t = 0.0
    w1d = w1l = w1t = 0.0
    n_eval = sum_iter = max_iter = n_fail = 0.0
    f = ts = 0.0
    k = 0
    nk = nsub_b  # sub-steps of this interval
    h = dt / nk
    rh = 1.0  # step ratio h / h_previous for the warm-start predictor
    max_nk = nsub_b
    while k < n:
        last = k == n - 1
        if not last:
            nk_new = substeps(y, aux, nsub_b, dt, p)
            if nk_new > NSUB_MAX:
                status = STATUS_UNSTABLE  # values up to the last sample, like a failed case
                break
            if nk_new != nk:
                rh = nk / nk_new
                nk = nk_new
                h = dt / nk
            max_nk = max(max_nk, nk)
        ns = 1 if last else nk
        gx0 = gx[k] * scale
        gy0 = gy[k] * scale
        gz0 = gz[k] * scale
        if last:
            dgx = dgy = dgz = 0.0
        else:
            dgx = gx[k + 1] * scale - gx0
            dgy = gy[k + 1] * scale - gy0
            dgz = gz[k + 1] * scale - gz0
        stop = False
        for s in range(ns):
            f0 = s / nk
            t = (k + f0) * dt
            # braking from t_b: on for the whole sub-step, off, or split at t_b (two parts)
            brake_on = braking and t_b <= t + eps_t
            nparts = 1
            if braking and not brake_on and not last and t_b < t + h - eps_t:
                nparts = 2
            for part in range(nparts):
                tp = t
                hp = h
                if nparts == 2:
                    if part == 0:
                        hp = t_b - t
                    else:
                        tp = t_b
                        hp = t + h - t_b
                        brake_on = True
                for stage in range(4):
                    if stage == 0:  # the derivative at the current state (time tp)
                        f = f0 if part == 0 else (tp - k * dt) / dt
                        ts = tp
                        for i in range(NSTATE):
                            yt[i] = y[i]
                    elif stage == 1:  # t + h/2
                        if nparts == 1:
                            f = (s + 0.5) / nk
                            ts = t + 0.5 * h
                        else:
                            ts = tp + 0.5 * hp
                            f = (ts - k * dt) / dt
                        for i in range(NSTATE):
                            yt[i] = y[i] + 0.5 * hp * ks[0, i]
                        if have_prev:  # linear predictor from the previous sub-step
                            if rh == 1.0:  # same step h (always at constant sub-step count)
                                aux[A_DELTA_NEXT] = w1d + 0.5 * (w1d - w0d)
                                aux[A_ALT_NEXT] = w1l + 0.5 * (w1l - w0l)
                                aux[A_ATR_NEXT] = w1t + 0.5 * (w1t - w0t)
                            else:  # the step changed: extrapolate by h/2 over the old step
                                aux[A_DELTA_NEXT] = w1d + 0.5 * rh * (w1d - w0d)
                                aux[A_ALT_NEXT] = w1l + 0.5 * rh * (w1l - w0l)
                                aux[A_ATR_NEXT] = w1t + 0.5 * rh * (w1t - w0t)
                                rh = 1.0
                        w0d, w0l, w0t = w1d, w1l, w1t
                        have_prev = True
                    elif stage == 2:  # t + h/2 again, warm start: the solution of stage 1
                        for i in range(NSTATE):
                            yt[i] = y[i] + 0.5 * hp * ks[1, i]
                    else:  # t + h; predictor for t + h from t and t + h/2
                        if nparts == 1:
                            f = (s + 1.0) / nk
                            ts = t + h
                        else:
                            ts = tp + hp
                            f = (ts - k * dt) / dt
                        for i in range(NSTATE):
                            yt[i] = y[i] + hp * ks[2, i]
                        aux[A_DELTA_NEXT] = 2.0 * aux[A_DELTA_NEXT] - w1d
                        aux[A_ALT_NEXT] = 2.0 * aux[A_ALT_NEXT] - w1l
                        aux[A_ATR_NEXT] = 2.0 * aux[A_ATR_NEXT] - w1t
                    a_dem = 0.0
                    if brake_on:  # the driver's demand at this stage's speed (D10)
                        a_dem = brake_fade(yt[S_U], u_t, a_b, BRAKE_FADE_SPEED)
                    ds, ax = evaluate(
                        yt[S_U],
                        yt[S_V],
                        yt[S_R],
                        yt[S_PSI],
                        yt[S_Z1],
                        yt[S_Z1D],
                        yt[S_Z2],
                        yt[S_Z2D],
                        yt[S_PHI],
                        yt[S_PHID],
                        gx0 + dgx * f,
                        gy0 + dgy * f,
                        gz0 + dgz * f,
                        p,
                        aux[A_DELTA_NEXT],
                        aux[A_ALT_NEXT],
                        aux[A_ATR_NEXT],
                        yt[S_DSW] * inv_ratio,
                        a_dem,
                    )
                    for i in range(NSTATE):
                        ks[stage, i] = ds[i]
                    for i in range(NAUX):
                        aux[i] = ax[i]
                    if drv:
                        if stage == 0:
                            # a delay-history sample: the angles and their exact rates at t
                            if nw == 0 or tp - t_last >= spacing - tol_r:
                                sn = nw % nslot
                                rt[sn] = tp
                                an, bn, af, bf = law.near_far_state(
                                    y[S_Y], y[S_PSI], y[S_U], ds[S_Y], y[S_R], ds[S_U], d_near,
                                    t_far,
                                )  # fmt: skip
                                rv[sn, 0] = an
                                rv[sn, 1] = bn
                                rv[sn, 2] = af
                                rv[sn, 3] = bf
                                nw += 1
                                t_last = tp
                            if not started:  # detection (D8) and the start (D9)
                                t_detect = law.detect(
                                    tp, ax[A_ATR], y[S_Y], thr_acc, thr_y, t_detect
                                )
                                if t_detect < math.inf:
                                    t_go = law.start_time(t_detect, dp[D_T_WARN], dp[D_REACT])
                        if started or (stage == 0 and tp >= t_go - eps_t):
                            # the perceived angles and rates at ts - tau (tau = 0: now)
                            if tau > 0.0:
                                thn, rn, thf, rf, ic = _delay_read(rt, rv, nw, ic, ts - tau, tol_r)
                            else:
                                thn, rn, thf, rf = law.near_far_state(
                                    yt[S_Y], yt[S_PSI], yt[S_U], ds[S_Y], yt[S_R], ds[S_U],
                                    d_near, t_far,
                                )  # fmt: skip
                            if not started:  # latch the law at t0 (D3)
                                started = True
                                summ[K_T_START] = tp
                                thn0, thf0, phi0 = thn, thf, y[S_DSW]
                            phi = law.two_point_command(
                                thn, thf, yt[S_DZ], thn0, thf0, phi0, k_far, k_near, k_int
                            )
                            if lead != 0.0:
                                phi += law.lead_term(rn, rf, thn, k_far, k_near, k_int, lead)
                            phi = law.limit_angle(phi, phi_max)
                            ks[stage, S_DZ] = law.integrator_rate(thn, phi, phi_max, k_int)
                            ks[stage, S_DSW] = law.neuromuscular_rate(phi, yt[S_DSW], lag, rate_max)
                            if not math.isfinite(thn + thf + rn + rf):
                                status = STATUS_DELAY  # outside the stored window: never a guess
                                summ[K_DELAY_T] = ts
                                stop = True
                                break
                    # every evaluation: loop failures and tyre events (no force is ever zeroed
                    # without a flag), iteration counts
                    if ax[A_CONV] == 0.0:
                        n_fail += 1.0
                        if ev[E_LOOP] < 0.0:
                            ev[E_LOOP] = ts
                    for i in range(4):
                        if ax[A_W + i] <= 0.0 and ev[E_LIFT + i] < 0.0:
                            ev[E_LIFT + i] = ts
                        if ax[A_SAT + i] != 0.0 and ev[E_SAT + i] < 0.0:
                            ev[E_SAT + i] = ts
                    if ev[E_SIDE] < 0.0 and (
                        (ax[A_W] <= 0.0 and ax[A_W + 2] <= 0.0)
                        or (ax[A_W + 1] <= 0.0 and ax[A_W + 3] <= 0.0)
                    ):
                        ev[E_SIDE] = ts
                    if ax[A_BRAKE_SHORT] != 0.0:
                        n_short += 1.0
                        if ev[E_BRAKE] < 0.0:
                            ev[E_BRAKE] = ts
                    n_eval += 1.0
                    sum_iter += ax[A_ITER]
                    max_iter = max(max_iter, ax[A_ITER])
                    if stage == 0:
                        # loop unknowns at t (for the warm-start predictors of the later stages)
                        w1d, w1l, w1t = ax[A_DELTA_NEXT], ax[A_ALT_NEXT], ax[A_ATR_NEXT]
                        # non-finite state or derived quantity: x * 0 is 0 unless x is inf/nan
                        z = 0.0
                        for i in range(NSTATE):
                            z += y[i] * 0.0
                        for i in range(NAUX):
                            z += aux[i] * 0.0
                        if not math.isfinite(z):
                            status = STATUS_FAILED
                            stop = True
                            break
                        if s == 0 and part == 0:  # a record sample: monitor, envelope, history
                            _monitor_point(t, y, aux, summ, ev, dp, ks[0, S_DSW], p)
                            ay = abs(y[S_Y])
                            if ay > max_y:
                                max_y = ay
                            while ie < nenv and t >= ie * env_dt - eps_t:
                                env[ie] = max_y
                                ie += 1
                            if history:
                                _write_row(hist, k, y, aux)
                            rows = k + 1
                        # the true speed (A_SPEED is the regularised one of the slip angles)
                        speed = math.sqrt(y[S_U] * y[S_U] + y[S_V] * y[S_V])
                        if summ[K_T_STOP] == np.inf and speed <= STOP_SPEED:
                            # at rest relative to the road: linear between the step starts
                            summ[K_T_STOP] = tp
                            if sp_prev > STOP_SPEED:
                                summ[K_T_STOP] = t_prev + (tp - t_prev) * (
                                    (sp_prev - STOP_SPEED) / (sp_prev - speed)
                                )
                        sp_prev = speed
                        t_prev = tp
                        if ev[E_SLOW] < 0.0 and (
                            abs(y[S_U]) < u_reg or speed - half_d * abs(y[S_R]) < u_reg
                        ):
                            ev[E_SLOW] = tp
                        vm = v_min
                        if tp >= t_b:  # braking: against the speed the demand alone leaves
                            u_cmd = max(min(u_t, v0), v0 - a_b * (tp - t_b))
                            vm = min(f_min * u_cmd, u_cmd - abs(scale) * vg_peak)
                        if abs(ax[A_BODY_BETA]) > spin_beta or speed < vm:
                            status = STATUS_SPIN
                            ev[E_SPIN] = tp
                            if s != 0 or part != 0:  # the state enters the maxima, not the rows
                                _monitor_point(tp, y, aux, summ, ev, dp, ks[0, S_DSW], p)
                                max_y = max(max_y, abs(y[S_Y]))
                            stop = True
                            break
                        if last:
                            stop = True
                            break
                if stop:
                    break
                for i in range(NSTATE):
                    y[i] = y[i] + (hp / 6.0) * (
                        ks[0, i] + 2.0 * ks[1, i] + 2.0 * ks[2, i] + ks[3, i]
                    )
            if stop:
                break
        if status != STATUS_OK:
            break
        k += 1
    while ie < nenv:
        env[ie] = max_y
        ie += 1
    if summ[K_MIN_W] == np.inf:  # failed before the first point (cannot happen with finite input)
        summ[K_MIN_W] = 0.0
    summ[K_N_LOOP_FAIL] = n_fail
    summ[K_N_EVAL] = n_eval
    summ[K_SUM_ITER] = sum_iter
    summ[K_MAX_ITER] = max_iter
    summ[K_STATUS] = status
    summ[K_N_ROWS] = rows
    summ[K_MAX_NSUB] = max_nk
    summ[K_N_BRAKE_SHORT] = n_short
    summ[K_T_DETECT] = t_detect
    if summ[K_LANE_MAX_OVER] == -np.inf:  # failed before the first point
        summ[K_LANE_MAX_OVER] = 0.0


@njit(parallel=True, cache=True, error_model="numpy")
def run_batch(
    gx, gy, gz, dt, nsub, scales, speeds, vg_peak, p, env_dt, history, hist, summ, env, ev, dp, bp
):
    """Integrate every case ``c`` (``scales[c]``, ``speeds[c]`` [m/s]) in parallel.

    ``vg_peak`` [m/s] is the peak horizontal ground speed of the unscaled motion (see
    :func:`run_case`).

    ``summ`` (ncase, NSUM), ``env`` (ncase, nenv), ``ev`` (ncase, NEV); ``hist`` is
    (ncase, n, NHIST) in history mode, else a (1, 1, NHIST) dummy; ``dp`` (ncase, ND) the
    driver rows (:func:`quakedrive.driver.pack.pack_drivers`); ``bp`` (3,) the braking
    parameters of every case (t_brake [s], inf: none; a [m/s2]; u_t [m/s]; :func:`run_case`).
    """
    if p.size != NPARAM:
        raise ValueError("p must have NPARAM entries (model.pack_parameters)")
    if dp.shape[0] != scales.size or dp.shape[1] != ND:
        raise ValueError("dp must be (ncase, ND) (driver.pack.pack_drivers)")
    # the parameters as a tuple of scalars: passed by value into the inlined model functions,
    # so the hot loop does no reference counting on the array
    pt = to_fixed_tuple(p, NPARAM)
    ncase = scales.size
    for c in prange(ncase):
        hc = hist[c] if history else hist[0]
        run_case(
            gx,
            gy,
            gz,
            dt,
            nsub,
            scales[c],
            speeds[c],
            vg_peak,
            pt,
            env_dt,
            history,
            hc,
            summ[c],
            env[c],
            ev[c],
            dp[c],
            bp,
        )
