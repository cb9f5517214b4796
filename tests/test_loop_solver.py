"""The fast path of the algebraic-loop solver (model.solve_loop / evaluate, kernel.run_case).

Checked against independent things: finite differences of the plain tyre functions
(quakedrive.tyre) for the Newton slopes, libm for the small-angle sin/cos, the plain tyre
functions for the residuals of (17) and (21) at the solution, and the array form
model.derivatives for the kernel's inlined evaluation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import quakedrive.model as M
from quakedrive import tyre
from quakedrive.simulation import RoadMotion, simulate
from quakedrive.vehicle import Vehicle, get_vehicle

A1, A2, A3, A4 = -0.0005, 1.2, 6256.0, 612.0
B1, B2, B3, B4, B5 = -0.0005, 1.2, 0.1, 0.8, 0.005
T0, BETA0 = 0.03, math.radians(10)


def _plain_y(beta, w):  # Y = -Fy [N], Eqs. (8), (9), plain functions
    return -tyre.lateral_force(beta, w, A1, A2, A3, A4)


@pytest.mark.parametrize("beta", [-0.25, -0.05, 0.004, 0.03, 0.12, 0.3])
@pytest.mark.parametrize("w", [900.0, 3600.0, 6500.0])
def test_newton_slopes_match_finite_differences_of_plain_tyre(beta, w):
    p = M.pack_parameters(get_vehicle("compact", slip_ratio=0.05))
    fy, fx, sat_t, dsat, _, _, dy, dyw, dfxw, dsatw = M.tyre_eval_full(beta, w, p, True)
    assert fy == pytest.approx(-_plain_y(beta, w), rel=1e-14)
    hb, hw = 1e-7, 1e-3
    fd_b = (_plain_y(beta + hb, w) - _plain_y(beta - hb, w)) / (2 * hb)
    fd_w = (_plain_y(beta, w + hw) - _plain_y(beta, w - hw)) / (2 * hw)
    assert dy == pytest.approx(fd_b, rel=1e-6, abs=1e-3)
    assert dyw == pytest.approx(fd_w, rel=1e-6, abs=1e-8)

    def fxp(wn):
        return tyre.longitudinal_force(0.05, wn, B1, B2, B3, B4, B5)

    assert fx == pytest.approx(fxp(w), rel=1e-13)
    assert dfxw == pytest.approx((fxp(w + hw) - fxp(w - hw)) / (2 * hw), rel=1e-6)

    def satp(b, wn):
        return tyre.self_aligning_torque(b, _plain_y(b, wn), T0, BETA0)

    assert sat_t == pytest.approx(satp(beta, w), rel=1e-13, abs=1e-12)
    if abs(abs(beta) - BETA0) > 1e-3:  # the trail has a kink at beta0
        fd = (satp(beta + hb, w) - satp(beta - hb, w)) / (2 * hb)
        assert dsat == pytest.approx(fd, rel=1e-6, abs=1e-6)
        fdw = (satp(beta, w + hw) - satp(beta, w - hw)) / (2 * hw)
        assert dsatw == pytest.approx(fdw, rel=1e-6, abs=1e-10)
    # no load: nothing
    assert M.tyre_eval_full(beta, -1.0, p, True) == (0.0,) * 10


def test_sin_cos_matches_libm():
    x = np.concatenate([np.linspace(-0.2499, 0.2499, 20001), [0.0, 1e-300, -1e-9, 0.3, -2.0]])
    for xi in x:
        s, c = M.sin_cos(float(xi))
        if abs(xi) >= M.SINCOS_SMALL:  # libm itself
            assert (s, c) == (math.sin(xi), math.cos(xi))
        assert abs(s - math.sin(xi)) <= 2 * np.spacing(abs(math.sin(xi))) + 1e-320
        assert abs(c - math.cos(xi)) <= 2 * np.spacing(abs(math.cos(xi)))
    s, c = M.sin_cos(math.nan)
    assert math.isnan(s) and math.isnan(c)
    s, c = M.sin_cos(math.inf)
    assert math.isnan(s) and math.isnan(c)


def _state(v, r, z1=0.0, z1d=0.0, z2=0.0):
    st = np.zeros(M.NSTATE)
    st[M.S_U], st[M.S_V], st[M.S_R] = 100 / 3.6, v, r
    st[M.S_Z1], st[M.S_Z1D], st[M.S_Z2] = z1, z1d, z2
    return st


@pytest.mark.parametrize(
    "opts", [{}, {"load_transfer": "relative"}, {"slip_ratio": 0.05}, {"slip_ratio": -0.1}]
)
@pytest.mark.parametrize("v, r, gy", [(0.2, 0.05, 1.0), (1.5, 0.3, 4.0), (-2.5, -0.5, -6.0)])
def test_loop_solution_satisfies_17_and_21_with_plain_tyres(opts, v, r, gy):
    veh = get_vehicle("compact", **opts)
    p = M.pack_parameters(veh)
    st = _state(v, r, z1=0.002, z1d=-0.05, z2=0.01)
    out = np.zeros(M.NSTATE)
    aux = np.zeros(M.NAUX)
    M.derivatives(st, 0.5, gy, 0.3, p, out, aux)
    assert aux[M.A_CONV] == 1.0
    delta = aux[M.A_DELTA]
    w = [aux[M.A_W + i] for i in range(4)]
    b = [aux[M.A_BETA + i] for i in range(4)]
    y = [_plain_y(b[i], w[i]) for i in range(4)]
    fx = [tyre.longitudinal_force(veh.slip_ratio, w[i], B1, B2, B3, B4, B5) for i in range(4)]
    sat = sum(tyre.self_aligning_torque(b[i], y[i], T0, BETA0) for i in range(2))
    assert sat / veh.k_st == pytest.approx(delta, rel=1e-10, abs=1e-14)  # (17)
    cd, sd = math.cos(delta), math.sin(delta)
    alt = (sum(fx[i] * cd + y[i] * sd for i in range(2)) + fx[2] + fx[3]) / veh.m2  # (21)
    atr = (sum(fx[i] * sd - y[i] * cd for i in range(2)) - y[2] - y[3]) / veh.m2
    assert aux[M.A_ALT] == pytest.approx(alt, rel=1e-10, abs=1e-10)
    assert aux[M.A_ATR] == pytest.approx(atr, rel=1e-10, abs=1e-10)
    # the loads (13)-(15) are those of the accelerations the forces reproduce
    h = veh.h0 + 0.01
    a_lt, a_tr = alt, atr
    if veh.load_transfer == "relative":
        a_lt, a_tr = alt - 0.5, atr - gy  # psi = 0: body = road axes
    wtr, wtp = veh.m2 * a_tr * h / veh.d, veh.m2 * a_lt * h / (veh.lf + veh.lr)
    dw = (veh.k1 * 0.002 + veh.c1 * -0.05) / 4
    w0f, w0r = M.static_loads(veh.m1, veh.m2, veh.lf, veh.lr)
    expect = M.tyre_loads(w0f - dw, w0r - dw, wtp, wtr)
    for i in range(4):
        assert w[i] == pytest.approx(expect[i], rel=1e-9)
    # from the converged point the Newton step changes nothing: one iteration suffices
    out2 = np.zeros(M.NSTATE)
    M.derivatives(st, 0.5, gy, 0.3, p, out2, aux)
    assert aux[M.A_ITER] == 1.0
    np.testing.assert_allclose(out2, out, rtol=1e-10, atol=1e-12)


def test_newton_converges_fast_from_a_perturbed_warm_start():
    """From a warm start 1e-3 off the solution the chord Newton step needs <= 3 iterations
    (the plain fixed point on a_LT/a_TR needed >= 4 at large slip)."""
    p = M.pack_parameters(Vehicle())
    st = _state(1.5, 0.3)
    out = np.zeros(M.NSTATE)
    aux = np.zeros(M.NAUX)
    M.derivatives(st, 0.0, 4.0, 0.0, p, out, aux)
    ref = out.copy()
    for k, f in ((M.A_DELTA_NEXT, 1.001), (M.A_ALT_NEXT, 1.001), (M.A_ATR_NEXT, 0.999)):
        aux[k] *= f
    M.derivatives(st, 0.0, 4.0, 0.0, p, out, aux)
    assert aux[M.A_CONV] == 1.0 and aux[M.A_ITER] <= 3
    np.testing.assert_allclose(out, ref, rtol=1e-10, atol=1e-12)


def test_aux_layout_of_evaluate():
    """The kernel's tuple form fills every A_* slot with its quantity."""
    veh = Vehicle()
    p = M.pack_parameters(veh)
    st = _state(0.8, 0.2, z2=0.02)
    st[M.S_PSI] = 0.4  # > SINCOS_SMALL: the libm branch of the rotation
    out = np.zeros(M.NSTATE)
    aux = np.zeros(M.NAUX)
    M.derivatives(st, 1.0, 2.0, 0.5, p, out, aux)
    u, v = st[M.S_U], st[M.S_V]
    h = veh.h0 + 0.02
    assert aux[M.A_SPEED] == pytest.approx(math.hypot(u, v), rel=1e-15)
    assert aux[M.A_BODY_BETA] == pytest.approx(math.atan(v / u), rel=1e-15)
    assert aux[M.A_H] == pytest.approx(h, rel=1e-15)
    phi = veh.m2 * aux[M.A_ATR] * h / (veh.k_phi - veh.m2 * tyre.G * h)
    assert aux[M.A_PHI] == pytest.approx(phi, rel=1e-13)
    theta = veh.m2 * aux[M.A_ALT] * h / (2 * veh.k2 / 4 * (veh.lf**2 + veh.lr**2))
    assert aux[M.A_THETA] == pytest.approx(theta, rel=1e-13)
    d = aux[M.A_DELTA]
    for j in range(2):
        fy = aux[M.A_FY + j]
        assert aux[M.A_FP + 2 * j] == pytest.approx(-fy * math.sin(d), rel=1e-13)
        assert aux[M.A_FP + 2 * j + 1] == pytest.approx(fy * math.cos(d), rel=1e-13)
        w = aux[M.A_W + j]
        assert aux[M.A_DPK + j] == pytest.approx((A1 * w / tyre.G + A2) * w, rel=1e-13)
    assert aux[M.A_DELTA_NEXT] == pytest.approx(d, rel=1e-11, abs=1e-14)
    assert aux[M.A_ALT_NEXT] == pytest.approx(aux[M.A_ALT], rel=1e-11, abs=1e-11)
    assert aux[M.A_ATR_NEXT] == pytest.approx(aux[M.A_ATR], rel=1e-11, abs=1e-11)
    assert aux[M.A_SAT : M.A_SAT + 4].tolist() == [0.0] * 4
    # the road-axis ground acceleration rotated into body axes (11), Eq. (6)
    cp, sp = math.cos(0.4), math.sin(0.4)
    assert out[M.S_X] == pytest.approx(u * cp - v * sp, rel=1e-15)
    gyl = -1.0 * sp + 2.0 * cp
    assert out[M.S_V] == pytest.approx(aux[M.A_ATR] - u * st[M.S_R] - gyl, rel=1e-13)


def test_kernel_inlined_evaluation_equals_array_form():
    """Each history row of the kernel (inlined model.evaluate, parameters as a tuple) has the
    loads, forces and steer angle that model.derivatives finds at that state."""
    rng = np.random.default_rng(3)
    n = 301
    t = np.arange(n) * 0.02
    y = 300.0 * np.sin(2 * math.pi * 0.8 * t) + 30.0 * rng.standard_normal(n)
    m = RoadMotion(0.02, 50.0 * np.sin(3.0 * t), y, 80.0 * np.sin(9.0 * t))
    res = simulate(m, speed_kmh=100.0)
    assert res.status == "ok"
    p = M.pack_parameters(res.vehicle)
    out = np.zeros(M.NSTATE)
    hist = res.history
    for row in (5, 100, 200, 300):
        aux = np.zeros(M.NAUX)
        aux[M.A_DELTA_NEXT], aux[M.A_ALT_NEXT], aux[M.A_ATR_NEXT] = (
            res.delta[row],
            res.a_lt[row],
            res.a_tr[row],
        )
        st = hist[row, : M.NSTATE].copy()
        g = (m.x[row] * 0.01, m.y[row] * 0.01, m.z[row] * 0.01)
        M.derivatives(st, *g, p, out, aux)
        for name, k in (("W_11", M.A_W), ("W_22", M.A_W + 3), ("Fy_12", M.A_FY + 1)):
            assert getattr(res, name)[row] == pytest.approx(aux[k], rel=1e-9), name
        assert res.delta[row] == pytest.approx(aux[M.A_DELTA], rel=1e-9, abs=1e-14)
        assert res.a_tr[row] == pytest.approx(aux[M.A_ATR], rel=1e-9, abs=1e-11)
