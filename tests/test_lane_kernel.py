"""Agreement of the kernel with the summaries frozen from the scalar kernel of main at 57db69c
(tests/lane_cases.py), before the vectorisable transcendental functions and the lane kernel:
every scenario (open loop, dynamic roll, driver, braking, low speed, spin-out, lift-off, the
real Kobe record) within 1e-9 relative, the same status and events, event times to the step."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import lane_cases as L  # noqa: E402

RTOL = 1e-9
#: counters of the run, not results: the iteration counts of the loop may differ by one
#: where an iterate lands within an ulp of the tolerance (the functions differ by 1-2 ulp)
COUNTERS = {"mean_loop_iterations", "max_loop_iterations", "rhs_evaluations"}


@pytest.fixture(scope="module")
def reference():
    with np.load(L.REFERENCE) as z:
        return {k: z[k] for k in z.files}


def _compare(name, df, reference):
    got = L.table(df)
    for col, v in got.items():
        want = reference[f"{name}|{col}"]
        where = f"{name}: {col}"
        if v.dtype.kind == "f" and col not in COUNTERS:
            np.testing.assert_allclose(v, want, rtol=RTOL, atol=1e-300, err_msg=where)
        elif col == "events":
            for a, b in zip(v, want, strict=True):
                ea, eb = json.loads(a), json.loads(b)
                assert [(e["type"], e.get("tyre")) for e in ea] == [
                    (e["type"], e.get("tyre")) for e in eb
                ], where
                ta = np.array([e["time_s"] for e in ea], dtype=float)
                tb = np.array([e["time_s"] for e in eb], dtype=float)
                np.testing.assert_allclose(ta, tb, rtol=RTOL, atol=1e-12, err_msg=where)
        elif col not in COUNTERS:
            assert np.array_equal(v, want), where


@pytest.mark.parametrize("name", list(L.scenarios()))
def test_summaries_agree_with_the_frozen_scalar_kernel(name, reference):
    _compare(name, L.scenarios()[name](), reference)


@pytest.mark.parametrize("name", ["kobe_open_loop", "kobe_driver"])
def test_summaries_agree_on_the_real_kobe_record(name, records_dir, reference):
    _compare(name, L.kobe_scenarios(records_dir)[name](), reference)


# -- the lane kernel against the scalar kernel, case by case ---------------------------------
def _mixed_motion():
    return L._quake(pga=600.0, duration_scale=0.3)


def _both(motion, **kw):
    import quakedrive.simulation as S

    S.USE_LANES = False
    try:
        a = L.table(S.simulate_batch(motion, **kw))
    finally:
        S.USE_LANES = True
    return a, L.table(S.simulate_batch(motion, **kw))


def test_a_block_mixing_speeds_scales_and_a_spin_out_agrees_with_the_scalar_kernel():
    """One block holds cases with different sub-step counts (standstill to 120 km/h), a
    spin-out that stops early and a ragged end (27 cases: 3 blocks of 8 and 3 padded lanes);
    every number equals the scalar kernel's."""
    a, b = _both(
        _mixed_motion(),
        scales=[0.2, 1.0, 3.0],
        speeds_kmh=[0.0, 3.0, 10.0, 40.0, 60.0, 80.0, 100.0, 110.0, 120.0],
        spin_out_beta=0.03,
    )
    assert "spin-out" in set(a["status"]) and "ok" in set(a["status"])
    for col, v in a.items():  # the same functions in both kernels: bit for bit
        if v.dtype.kind == "f":
            assert np.array_equal(b[col], v, equal_nan=True), col
        else:
            assert np.array_equal(b[col], v), col


def test_results_do_not_depend_on_the_block():
    """A case alone (seven padded lanes) and the same case in a full block: bit for bit."""
    import quakedrive.simulation as S

    m = _mixed_motion()
    many = S.simulate_batch(m, scales=np.linspace(0.1, 2.0, 10), speeds_kmh=[5.0, 100.0])
    for i in (0, 7, 13, 19):
        one = S.simulate_batch(m, scales=[many.scale[i]], speeds_kmh=[many.speed_kmh[i]])
        for col in ("max_yaw_rate_rad_s", "max_lateral_displacement_m", "rhs_evaluations"):
            assert one[col][0] == many[col][i], (i, col)


def test_the_lane_kernel_runs_everything_but_a_fixed_slip_ratio():
    """The open loop, drivers and braking run in lanes (lanes_apply looks at the vehicle's
    parameters only); a fixed slip ratio (exp in Eq. 10) and no loop iteration do not."""
    from quakedrive.lanes import lanes_apply
    from quakedrive.model import P_MAXIT, P_SLIP, pack_parameters
    from quakedrive.vehicle import get_vehicle

    p = pack_parameters(get_vehicle("compact"))
    assert lanes_apply(p)
    p[P_SLIP] = 0.01
    assert not lanes_apply(p)
    p[P_SLIP] = 0.0
    p[P_MAXIT] = 0
    assert not lanes_apply(p)


def test_the_lane_evaluation_compiles_to_packed_code():
    """The vector loops of eval_lanes are vectorised: packed double arithmetic dominates, in
    the general form and in the flat-tyre form (E = 0; compiled here without the cache:
    numba inspects only what it compiled itself)."""
    from numba import njit

    import quakedrive.lanes as LN
    from quakedrive.model import pack_parameters
    from quakedrive.vehicle import get_vehicle
    from test_vecmath import _packed_fraction

    f = njit(error_model="numpy")(LN.eval_lanes.py_func)
    wk = np.zeros(LN.NW * LN.LANES)
    wk[LN.R_YT * LN.LANES : (LN.R_YT + 1) * LN.LANES] = 27.0
    wk[LN.R_ACT * LN.LANES : (LN.R_ACT + 1) * LN.LANES] = 1.0
    p = tuple(pack_parameters(get_vehicle("compact")))
    f(wk, p)
    f(wk, p, False, True)
    for asm in f.inspect_asm().values():
        packed, scalar = _packed_fraction(asm)
        assert packed > 500 and packed > 10 * scalar, (packed, scalar)


def test_the_flat_tyre_form_gives_the_general_forms_numbers():
    """For a tyre with E = 0 the flat form of eval_lanes (E the constant 0) writes the same
    work array bit for bit as the general form (E read at run time, selects), on states
    from straight running to beyond the force peak, with and without a braking demand."""
    import quakedrive.lanes as LN
    from quakedrive.model import S_PSI, S_R, S_U, S_V, S_Z1, S_Z2, pack_parameters
    from quakedrive.vehicle import get_vehicle

    p = tuple(pack_parameters(get_vehicle("compact")))
    assert p[LN.P_ELAT] == 0.0
    rng = np.random.default_rng(7)
    for braking in (False, True):
        for _ in range(20):
            wk = np.zeros(LN.NW * LN.LANES)
            row = lambda r: slice(r * LN.LANES, (r + 1) * LN.LANES)  # noqa: E731
            wk[row(LN.R_YT + S_U)] = rng.uniform(2.0, 40.0, LN.LANES)
            wk[row(LN.R_YT + S_V)] = rng.uniform(-3.0, 3.0, LN.LANES)
            wk[row(LN.R_YT + S_R)] = rng.uniform(-0.8, 0.8, LN.LANES)
            wk[row(LN.R_YT + S_PSI)] = rng.uniform(-1.0, 1.0, LN.LANES)
            wk[row(LN.R_YT + S_Z1)] = rng.uniform(-0.01, 0.01, LN.LANES)
            wk[row(LN.R_YT + S_Z2)] = rng.uniform(-0.02, 0.02, LN.LANES)
            for j in range(3):
                wk[row(LN.R_G + j)] = rng.uniform(-8.0, 8.0, LN.LANES)
            wk[row(LN.R_DD)] = rng.uniform(-0.05, 0.05, LN.LANES)
            if braking:
                wk[row(LN.R_AD)] = rng.uniform(0.0, 6.0, LN.LANES)
            wk[row(LN.R_ACT)] = (rng.uniform(size=LN.LANES) < 0.8).astype(float)
            general, flat = wk.copy(), wk.copy()
            if braking:
                LN.eval_lanes(general, p, True)
                LN.eval_lanes(flat, p, True, True)
            else:
                LN.eval_lanes(general, p)
                LN.eval_lanes(flat, p, False, True)
            assert np.array_equal(general, flat, equal_nan=True)
            assert np.isfinite(general).all()


def test_a_partial_evaluation_writes_the_full_ones_rows_and_no_other():
    """eval_lanes(full=False) (RK4 stages 1-3) writes, bit for bit, what the full evaluation
    writes in every row but the aux outputs only the monitors read, and leaves those as they
    were (forces, peaks, slip angles, roll, pitch, ...); the rows it keeps are the ones the
    stage bookkeeping and the next evaluation read (loads, saturation, iterations,
    convergence, warm start, braking flags).  Random states, open loop and braking, the
    general and the flat tyre form."""
    import quakedrive.lanes as LN
    from quakedrive.model import (
        A_ADEM,
        A_ALT_NEXT,
        A_ATR_NEXT,
        A_BRAKE_SHORT,
        A_CONV,
        A_DELTA_NEXT,
        A_ITER,
        A_SAT,
        A_W,
        NAUX,
        S_R,
        S_U,
        S_V,
        pack_parameters,
    )
    from quakedrive.vehicle import get_vehicle

    kept = {A_W, A_W + 1, A_W + 2, A_W + 3, A_SAT, A_SAT + 1, A_SAT + 2, A_SAT + 3, A_ITER}
    kept |= {A_CONV, A_DELTA_NEXT, A_ALT_NEXT, A_ATR_NEXT, A_BRAKE_SHORT, A_ADEM}
    rng = np.random.default_rng(11)
    row = lambda r: slice(r * LN.LANES, (r + 1) * LN.LANES)  # noqa: E731
    for name in ("compact", "sedan"):
        p = tuple(pack_parameters(get_vehicle(name)))
        flat = LN.flat_tyre(p[LN.P_ELAT])
        for braking in (False, True):
            wk = np.full(LN.NW * LN.LANES, -7.25)  # a marker in every row
            wk[row(LN.R_YT + S_U)] = rng.uniform(2.0, 40.0, LN.LANES)
            wk[row(LN.R_YT + S_V)] = rng.uniform(-3.0, 3.0, LN.LANES)
            wk[row(LN.R_YT + S_R)] = rng.uniform(-0.8, 0.8, LN.LANES)
            for r in range(LN.NSTATE):
                if r not in (S_U, S_V, S_R):
                    wk[row(LN.R_YT + r)] = rng.uniform(-0.01, 0.01, LN.LANES)
            for r in range(LN.R_AUX, LN.R_AUX + NAUX):
                wk[row(r)] = 0.0
            for j in range(3):
                wk[row(LN.R_G + j)] = rng.uniform(-8.0, 8.0, LN.LANES)
            wk[row(LN.R_DD)] = rng.uniform(-0.05, 0.05, LN.LANES)
            wk[row(LN.R_AD)] = rng.uniform(0.0, 6.0, LN.LANES) if braking else 0.0
            wk[row(LN.R_ACT)] = 1.0
            wk[row(LN.R_AUX + A_ITER)] = -7.25  # (marked: a kept row must be written)
            full, part = wk.copy(), wk.copy()
            LN.eval_lanes(full, p, braking, flat, True)
            LN.eval_lanes(part, p, braking, flat, False)
            for r in range(LN.NW):
                a = r - LN.R_AUX
                if 0 <= a < NAUX and a not in kept:
                    assert np.array_equal(part[row(r)], wk[row(r)]), (name, braking, a)
                else:
                    assert np.array_equal(part[row(r)], full[row(r)]), (name, braking, r)
            assert not np.array_equal(full[row(LN.R_AUX + A_ITER)], wk[row(LN.R_AUX + A_ITER)])


# -- the driver in lanes ----------------------------------------------------------------------
def _run_kernels(motion, scales, speeds_kmh, dp, bp=None, history=False):
    """Both kernels on the same packed cases (``dp`` rows, braking ``bp``, default none):
    [(summ, env, ev)] scalar, then lanes; with ``history``, (summ, env, ev, hist)."""
    import quakedrive.kernel as K
    import quakedrive.simulation as S
    from quakedrive.lanes import run_batch_lanes
    from quakedrive.model import P_SPIN_BETA, pack_parameters
    from quakedrive.vehicle import get_vehicle

    p = pack_parameters(get_vehicle("compact"), 1e-10, 20)
    p[P_SPIN_BETA] = 0.03  # lowered so that the open-loop lane spins out
    dt, gx, gy, gz = S._check_motion(motion)
    n = gy.size
    vg = S._peak_ground_speed(gx, gy, dt)
    sc = np.asarray(scales, dtype=float)
    sp = np.asarray(speeds_kmh, dtype=float) / 3.6
    bp = np.array([np.inf, 0.0, 0.0]) if bp is None else bp
    out = []
    for lanes in (False, True):
        hist = np.zeros((sc.size, n, K.NHIST)) if history else np.zeros((1, 1, K.NHIST))
        summ, env, ev = (
            np.zeros((sc.size, K.NSUM)),
            np.zeros((sc.size, 3)),
            np.zeros((sc.size, K.NEV)),
        )
        env_dt = (n - 1) * dt / 2.0
        args = (gx, gy, gz, dt, 4, sc, sp, vg, p, env_dt, history, hist, summ, env, ev, dp)
        if not lanes:
            K.run_batch(*args, bp)
        else:
            run_batch_lanes(*args, bp)
        out.append((summ, env, ev, hist) if history else (summ, env, ev))
    return out


def test_driver_blocks_agree_with_the_scalar_kernel_bit_for_bit():
    """Driver cases in lanes: blocks mixing the open loop and drivers (different delays, so
    different least sub-step counts and delay-history lengths), drivers that start at
    different times (detection depends on the scale; one with a warning time), a driver whose
    delayed read is not finite (a NaN near distance: the stored angles are NaN, the case stops
    with STATUS_DELAY at its start), a spin-out and a ragged end (13 cases: 8 + 5 padded);
    every summary number, envelope and event time equals the scalar kernel's."""
    import quakedrive.driver.pack as dpk
    import quakedrive.kernel as K
    from quakedrive.driver.params import get_driver
    from quakedrive.vehicle import get_vehicle

    m = _mixed_motion()
    scales = [0.2, 0.6, 1.0, 1.5, 2.0, 3.0, 1.0, 0.5, 1.2, 2.5, 0.8, 1.0, 9.0]
    speeds = [100.0, 80.0, 60.0, 100.0, 120.0, 90.0, 100.0, 50.0, 70.0, 110.0, 100.0, 30.0, 120.0]
    veh = get_vehicle("compact")
    dp = dpk.pack_drivers(get_driver("average"), veh, speeds, 3.5)
    dp[1] = dpk.pack_drivers(None, veh, [80.0], 3.5)[0]  # open loop inside the block
    dp[12] = dpk.pack_drivers(None, veh, [120.0], 3.5)[0]  # an open loop that spins out
    dp[4, dpk.D_TAU] = 0.0  # no delay: the law on the current state
    dp[6, dpk.D_TAU] = 0.37  # a longer delay: more slots, another least sub-step count
    dp[7, dpk.D_T_WARN] = 0.02  # an early warning: starts before detection
    dp[9, dpk.D_NEAR] = np.nan  # the stored angles are NaN: the delayed read is not finite
    (sa, ea, va), (sb, eb, vb) = _run_kernels(m, scales, speeds, dp)
    st = sa[:, K.K_STATUS]
    assert K.STATUS_DELAY in st and K.STATUS_OK in st and K.STATUS_SPIN in st, st
    assert sa[9, K.K_STATUS] == K.STATUS_DELAY and sa[9, K.K_DELAY_T] == sa[9, K.K_T_START]
    # the warning came first: the start is the warning's, before detection's + reaction
    assert sa[7, K.K_T_START] < sa[7, K.K_T_DETECT] + dp[7, dpk.D_REACT]
    assert np.unique(sa[np.isfinite(sa[:, K.K_T_START]), K.K_T_START]).size >= 3  # starts differ
    assert np.array_equal(sa, sb, equal_nan=True)
    assert np.array_equal(ea, eb, equal_nan=True)
    assert np.array_equal(va, vb, equal_nan=True)


def test_a_driver_batch_runs_in_lanes_and_equals_the_scalar_kernel():
    """simulate_batch with a driver goes to the lane kernel; its table equals the scalar one."""
    kw = {"scales": [0.3, 1.0, 2.0], "speeds_kmh": [60.0, 100.0, 120.0], "driver": "average"}
    a, b = _both(_mixed_motion(), **kw)
    for col, v in a.items():
        if v.dtype.kind == "f":
            assert np.array_equal(b[col], v, equal_nan=True), col
        else:
            assert np.array_equal(b[col], v), col


def test_each_lane_of_an_evaluation_equals_the_scalar_evaluation_bit_for_bit():
    """eval_lanes with lanes that need different numbers of loop iterations (cold and warm
    starts, standstill, a hard transverse shake) and one masked lane: every active lane's
    derivative and aux equal model.derivatives on that lane alone, bit for bit (a lane that has
    converged re-evaluates its last iterate while the others iterate on); the masked lane
    keeps its aux."""
    import quakedrive.lanes as LN
    from quakedrive import model as M
    from quakedrive.vehicle import get_vehicle

    n = LN.LANES
    p = M.pack_parameters(get_vehicle("sedan"), 1e-12, 50, slip_speed_floor=M.SLIP_SPEED_FLOOR)
    rng = np.random.default_rng(3)
    y = np.zeros((M.NSTATE, n))
    y[M.S_U] = rng.uniform(0.0, 35.0, n)
    y[M.S_U, 1] = 0.0  # standstill
    y[M.S_V] = rng.uniform(-1.5, 1.5, n)
    y[M.S_R] = rng.uniform(-0.4, 0.4, n)
    y[M.S_PSI] = rng.uniform(-0.5, 0.5, n)
    y[M.S_Z1] = rng.uniform(-0.01, 0.01, n)
    g = rng.uniform(-9.0, 9.0, (3, n))
    aux0 = np.zeros((M.NAUX, n))
    aux0[M.A_DELTA_NEXT] = rng.uniform(-0.01, 0.01, n) * (np.arange(n) % 2)  # cold/warm
    aux0[:, n - 1] = 7.0  # the masked lane
    wk = np.zeros(LN.NW * n)
    rows = wk.reshape((LN.NW, n))
    rows[LN.R_YT : LN.R_YT + M.NSTATE] = y
    rows[LN.R_G : LN.R_G + 3] = g
    rows[LN.R_AUX : LN.R_AUX + M.NAUX] = aux0
    rows[LN.R_ACT, : n - 1] = 1.0
    LN.eval_lanes(wk, tuple(p))
    iters = rows[LN.R_AUX + M.A_ITER, : n - 1]
    assert len(set(iters)) > 2, iters  # the lanes did converge at different iterations
    for ln in range(n - 1):
        out = np.zeros(M.NSTATE)
        aux = aux0[:, ln].copy()
        M.derivatives(y[:, ln].copy(), g[0, ln], g[1, ln], g[2, ln], p, out, aux)
        assert np.array_equal(rows[LN.R_DS : LN.R_DS + M.NSTATE, ln], out, equal_nan=True), ln
        assert np.array_equal(rows[LN.R_AUX : LN.R_AUX + M.NAUX, ln], aux, equal_nan=True), ln
    assert np.array_equal(rows[LN.R_AUX : LN.R_AUX + M.NAUX, n - 1], aux0[:, n - 1])
