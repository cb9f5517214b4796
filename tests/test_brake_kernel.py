"""Braking on an early warning inside the compiled kernel (issue 11; docs/driver.md sec. 4-5).

Independent checks: the closed-form stop of the demand D10 (constant deceleration, then the
fade a x (2 - x), whose solution is logistic), eq. (10) written out here, the friction ellipse
from eq. (9) of :mod:`quakedrive.tyre`, the ideal distribution over the loads of eqs. (12)-(14)
and the friction-limited deceleration solved here with brentq.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from quakedrive import simulation as S
from quakedrive import tyre
from quakedrive.driver import get_driver
from quakedrive.driver.braking import BRAKE_FADE_SPEED, STOP_SPEED, BrakingScenario
from quakedrive.errors import ParameterError
from quakedrive.motion import RoadMotion
from quakedrive.synthetic import synthetic_motion
from quakedrive.tyre import G
from quakedrive.vehicle import get_vehicle

DT = 0.01
U0 = 100.0 / 3.6
A = 0.3 * G
#: off the sample grid, so that the onset falls inside an RK4 step (the kernel splits it)
WARNING = 2.003
T_R = get_driver("average").reaction_time_s
T_B = WARNING + T_R


def _still(duration=30.0):
    n = int(round(duration / DT)) + 1
    return RoadMotion(DT, np.zeros(n), np.zeros(n), np.zeros(n))


def _closed_form_speed(t):
    """u(t) of u' = -D10(u): u0 until t_b, a straight line down to eps, then the fade
    u' = -(a/eps) u (2 - u/eps), whose solution is u = 2 eps / (1 + exp(2 a (t - t1)/eps))."""
    eps = BRAKE_FADE_SPEED
    t1 = T_B + (U0 - eps) / A
    u = np.where(t < T_B, U0, U0 - A * (t - T_B))
    tail = 2.0 * eps / (1.0 + np.exp(np.minimum(2.0 * A * (t - t1) / eps, 700.0)))
    return np.where(t > t1, tail, u)


@pytest.fixture(scope="module")
def still_stop():
    sc = BrakingScenario(warning_time_s=WARNING, decel_g=0.3)
    return S.simulate(_still(), "compact", 100.0, braking=sc, driver="average")


def test_stop_on_still_ground_is_the_closed_form(still_stop):
    res, s = still_stop, still_stop.summary()
    eps = BRAKE_FADE_SPEED
    ideal = U0 * T_B + U0**2 / (2 * A)  # reaction distance + u0^2/(2a), from t = 0
    assert s["distance_m"] == pytest.approx(ideal, rel=0.02)
    assert abs(s["distance_m"] / ideal - 1) < 1e-4  # seen: 7.4e-5 (the fade, 0.017 m)
    # exact with the fade: (u0^2 - eps^2)/(2a) + the logistic tail's eps^2 ln 2 / a
    exact = U0 * T_B + (U0**2 - eps**2) / (2 * A) + eps**2 * math.log(2.0) / A
    assert s["distance_m"] == pytest.approx(exact, rel=1e-9)
    t1 = T_B + (U0 - eps) / A
    t_stop = t1 + eps / (2 * A) * math.log(2 * eps / STOP_SPEED - 1)
    assert s["t_stop_s"] == pytest.approx(t_stop, abs=1e-4)
    # u(t) at every record sample against the closed form (an independent solution)
    assert np.max(np.abs(res.u - _closed_form_speed(res.t))) < 1e-6
    # before t_b nothing changes, bit for bit
    before = res.t < T_B
    assert np.all(res.u[before] == U0) and np.all(res.brake_demand[before] == 0.0)


def test_stop_ends_at_rest_never_reverses_and_runs_on(still_stop):
    res, s = still_stop, still_stop.summary()
    assert s["status"] == "ok" and s["brake_demand_met"]
    assert s["t_end_s"] == pytest.approx(res.t[-1]) and res.t[-1] == pytest.approx(30.0)
    assert np.all(np.isfinite(res.history))
    assert np.all(res.u >= 0.0) and np.all(np.diff(res.X) >= 0.0)
    assert s["final_speed_kmh"] < 1e-6
    assert np.all(res.v == 0.0) and np.all(res.r == 0.0)  # still ground: straight
    assert s["loop_nonconverged_evaluations"] == 0 and s["max_loop_iterations"] <= 4
    # the slip-speed floor makes the standstill stiff: the step control takes more sub-steps,
    # within its bound
    assert 0.0 < s["dt_sim_s"] <= DT


def test_stop_does_not_depend_on_the_step():
    sc = BrakingScenario(warning_time_s=WARNING, decel_g=0.3)
    a = S.simulate_batch(_still(20.0), speeds_kmh=[100.0], braking=sc, driver="average")
    b = S.simulate_batch(
        _still(20.0), speeds_kmh=[100.0], braking=sc, driver="average", dt_sim=0.0025
    )
    assert a["distance_m"][0] == pytest.approx(b["distance_m"][0], rel=1e-10)


def _eq10(s, w_n, t):
    """Eq. (10) written out: D sin(C arctan(B s - E (B s - arctan B s))), load in kgf."""
    w = w_n / G
    bcd = (t.b3 * w * w + t.b4 * w) * math.exp(-t.b5 * w)  # (10a)
    d = (t.b1 * w + t.b2) * w  # (10c)
    b = bcd / (t.c_long * d)  # (10d)
    phi = b * s - t.e_long * (b * s - math.atan(b * s))
    return d * math.sin(t.c_long * math.atan(phi)) * G


@pytest.mark.parametrize("vehicle", ["compact", "sedan"])  # E = 0 and E != 0 (Newton)
def test_steady_braking_slip_and_force_satisfy_eq10(vehicle):
    veh = get_vehicle(vehicle)
    assert veh.tyre.load_unit == "kgf"
    sc = BrakingScenario(warning_time_s=0.5, decel_g=0.3)
    res = S.simulate(_still(4.0), veh, 100.0, braking=sc, driver="average")
    i = int(np.searchsorted(res.t, 3.0))  # braking, steady: u' = -a, loads constant
    w = np.array([getattr(res, f"W_{j}")[i] for j in ("11", "12", "21", "22")])
    fx = np.array([getattr(res, f"Fx_{j}")[i] for j in ("11", "12", "21", "22")])
    slip = np.array([getattr(res, f"slip_{j}")[i] for j in ("11", "12", "21", "22")])
    assert np.all(slip < 0) and np.all(slip > -0.2)
    for k in range(4):
        assert fx[k] == pytest.approx(_eq10(slip[k], w[k], veh.tyre), rel=1e-9)
        t = veh.tyre
        assert fx[k] == pytest.approx(
            tyre.longitudinal_force(
                slip[k], w[k], t.b1, t.b2, t.b3, t.b4, t.b5, t.c_long, t.e_long
            ),
            rel=1e-9,
        )
    # the ideal distribution (D11) on the loads of eq. (14) with the pitch transfer (13)
    m2, wb = veh.m2, veh.lf + veh.lr
    assert fx == pytest.approx(-m2 * A * w / w.sum(), rel=1e-12)
    w0f = 0.5 * m2 * G * veh.lr / wb + veh.m1 * G / 4  # (12a)
    wtp = m2 * (-A) * veh.h0 / wb  # (13), a_LT = -a
    assert w[0] == pytest.approx(w0f - wtp / 2, rel=1e-9)
    assert res.a_lt[i] == pytest.approx(-A, rel=1e-12)
    assert res.summary()["max_wheel_slip_ratio"] == pytest.approx(np.max(np.abs(slip)), rel=0.05)


@pytest.fixture(scope="module")
def shaking_brake():
    """0.3 g after a warning, braking during the strong motion of a synthetic record."""
    motion = S.prepare(synthetic_motion("kobe-like"), pga=400.0)
    sc = BrakingScenario(warning_time_s=3.0, decel_g=0.3)
    res = S.simulate(motion, "compact", 100.0, braking=sc, driver="average")
    return motion, res


def test_friction_ellipse_on_the_kernels_history(shaking_brake):
    _, res = shaking_brake
    t = res.vehicle.tyre
    on = res.brake_demand > 0.5 * A  # braking and not yet in the fade
    assert on.sum() > 100
    n = 0
    for j in ("11", "12", "21", "22"):
        w, fx, fy = (getattr(res, f"{q}_{j}")[on] for q in ("W", "Fx", "Fy"))
        beta = getattr(res, f"beta_{j}")[on]
        fy0 = np.array(
            [
                tyre.lateral_force(b, wi, t.a1, t.a2, t.a3, t.a4, t.c_lat, t.e_lat)
                for b, wi in zip(beta, w, strict=True)
            ]
        )
        dx = (t.b1 * (w / G) + t.b2) * (w / G) * G  # (10c)
        ok = np.abs(fy0) > 10.0
        ratio = fy[ok] / fy0[ok]
        assert ratio == pytest.approx(np.sqrt(1 - (fx[ok] / dx[ok]) ** 2), rel=1e-9)
        assert np.all(ratio < 1.0)
        n += ok.sum()
    assert n > 400


def test_braking_during_shaking_is_truthful(shaking_brake):
    motion, res = shaking_brake
    s = res.summary()
    assert np.all(np.isfinite(res.history))
    assert s["status"] in ("ok", "lift-off") and s["loop_nonconverged_evaluations"] == 0
    assert res.t[-1] == pytest.approx((motion.y.size - 1) * motion.dt)  # ran to the end
    # the speed fell below 50 % of V0 by the command alone: not a spin-out
    assert np.min(np.hypot(res.u, res.v)) < 0.5 * U0
    assert s["t_stop_s"] < math.inf and s["final_speed_kmh"] < 1.0
    assert np.min(res.u) > -0.05  # held: at most a slight roll back on the moving ground
    # before the driver acts (brakes at the warning + reaction, steers from the earlier of
    # that and detection + reaction: D9) the run is the open loop bit for bit
    open_loop = S.simulate(motion, "compact", 100.0)
    t_act = min(3.0 + T_R, s["t_driver_start_s"])
    assert 0.0 < t_act <= 3.0 + T_R
    before = res.t < t_act
    assert before.sum() > 10
    assert np.array_equal(res.history[before, :18], open_loop.history[before, :18])


def test_real_record_braking_during_shaking(records_dir):
    import quakedrive as qd

    folder = records_dir / "01_kobe_1995_JMA_Kobe"
    gm = qd.read(*(folder / f"RSN1106_KOBE_KJM{c}.AT2" for c in ("000", "090", "-UP")))
    motion = S.prepare(gm, pga=600.0, transverse="NS")
    sc = BrakingScenario(warning_time_s=2.0, decel_g=0.3)
    res = S.simulate(motion, "compact", 100.0, braking=sc, driver="average")
    s = res.summary()
    assert np.all(np.isfinite(res.history))
    assert s["status"] in ("ok", "lift-off"), s["message"]
    assert s["loop_nonconverged_evaluations"] == 0
    assert np.min(np.hypot(res.u, res.v)) < 0.5 * U0  # the old speed rule would have fired
    assert s["t_stop_s"] < 20.0 and res.t[-1] == pytest.approx(s["t_end_s"])
    assert s["t_end_s"] == pytest.approx((motion.y.size - 1) * motion.dt)


def test_no_braking_is_the_open_loop_bit_for_bit(shaking_brake):
    motion, _ = shaking_brake
    a = S.simulate(motion, "compact", 100.0)
    late = BrakingScenario(warning_time_s=1e6, decel_g=0.3)  # never within the record
    # the same steering driver with and without a braking scenario that never triggers
    b0 = S.simulate(motion, "compact", 100.0, driver="average")
    b = S.simulate(motion, "compact", 100.0, braking=late, driver="average")
    assert np.array_equal(b0.history, b.history)
    assert b0.summary() == b.summary()
    # and no driver at all: the open loop, no braking outputs
    sa = a.summary()
    assert sa["t_stop_s"] == math.inf and sa["brake_demand_met"]
    assert np.all(a.brake_demand == 0.0) and np.all(a.Fx_11 == 0.0)


def _friction_limited_decel(veh, demand):
    """The deceleration of the shares -m2 a_dem W_ij / sum W (D11), each held at its peak
    Dx (10c), on the loads of the pitch transfer (13)-(14) of the deceleration reached:
    a = sum min(share_ij, Dx(W_ij(a))) / m2, solved by brentq."""
    t, m2, wb = veh.tyre, veh.m2, veh.lf + veh.lr
    w0f = 0.5 * m2 * G * veh.lr / wb + veh.m1 * G / 4
    w0r = 0.5 * m2 * G * veh.lf / wb + veh.m1 * G / 4

    def dx(w_n):
        w = w_n / G
        return (t.b1 * w + t.b2) * w * G

    def resid(a):
        wtp = m2 * (-a) * veh.h0 / wb
        wf, wr = w0f - wtp / 2, w0r + wtp / 2
        total = 2 * (wf + wr)
        fx = [min(m2 * demand * w / total, dx(w)) for w in (wf, wr)]
        return 2 * (fx[0] + fx[1]) / m2 - a

    return brentq(resid, 0.1, 30.0, xtol=1e-14)


def test_demand_above_friction_is_flagged_and_held_at_the_peak():
    veh = get_vehicle("compact")
    sc = BrakingScenario(warning_time_s=0.5, decel_g=1.2)
    res = S.simulate(_still(6.0), veh, 100.0, braking=sc, driver="attentive")
    s = res.summary()
    assert not s["brake_demand_met"]
    assert "brake-demand-not-met" in s["events"] and "brake demand not met" in s["message"]
    assert s["status"] == "ok" and s["loop_nonconverged_evaluations"] == 0
    a_max = _friction_limited_decel(veh, 1.2 * G)
    assert a_max < 1.2 * G
    i = int(np.searchsorted(res.t, 2.0))
    assert -res.a_lt[i] == pytest.approx(a_max, rel=1e-9)
    assert res.Fy_11[i] == 0.0  # at the peak the ellipse leaves no lateral force
    assert res.slip_11[i] < res.slip_21[i] < 0  # the front at its peak slip, the rear below
    # reachable: no flag
    ok = S.simulate_batch(
        _still(6.0), speeds_kmh=[100.0], braking={"decel_g": 0.95}, driver="average"
    )
    assert bool(ok["brake_demand_met"][0])


def test_target_speed_is_reached_and_the_car_does_not_stop():
    sc = BrakingScenario(warning_time_s=1.0, decel_g=0.4, target_speed_kmh=40.0)
    df = S.simulate_batch(_still(15.0), speeds_kmh=[100.0], braking=sc, driver="average")
    assert df["final_speed_kmh"][0] == pytest.approx(40.0, abs=1e-6)
    assert df["t_stop_s"][0] == math.inf


def test_braking_errors_name_the_key():
    m = _still(1.0)
    with pytest.raises(ParameterError) as e:
        S.simulate_batch(m, braking=BrakingScenario())
    assert e.value.name == "braking"
    with pytest.raises(ParameterError) as e:
        S.simulate(m, braking={"decel": 0.3}, driver="average")
    assert e.value.name == "braking.decel"
    with pytest.raises(ParameterError) as e:
        S.simulate(m, braking={"decel_g": 3.0}, driver="average")
    assert e.value.name == "braking.decel_g"
    with pytest.raises(ParameterError) as e:
        S.simulate(m, braking=0.3, driver="average")
    assert e.value.name == "braking"
    with pytest.raises(ParameterError) as e:
        S.simulate(m, braking={}, driver="average", slip_ratio=0.01)
    assert e.value.name == "braking"


def test_friction_limited_stop_agrees_with_solve_ivp():
    """u(t) of a stop from 1.2 g on the compact car: a longitudinal model integrated by
    solve_ivp (DOP853, rtol 1e-12) with its own loads (12)-(14), shares (D11), peaks (10c)
    and demand (D10), the deceleration solved at each evaluation by brentq: the kernel's u at
    every record sample, through the saturated phase and the fade.  Seen: 2.8e-6 m/s (1e-7 of
    u0), at the kink where the front wheels leave their peak (min(share, Dx) makes the
    right-hand side only C0 in u; RK4 at the step control's 1.4 ms there); exact to 1e-14 in
    the saturated phase itself.  The unsaturated stop meets 1e-6 with a margin (1.5e-9, the
    closed-form test above)."""
    from scipy.integrate import solve_ivp

    veh = get_vehicle("compact")
    t, m2, wb = veh.tyre, veh.m2, veh.lf + veh.lr
    w0f = 0.5 * m2 * G * veh.lr / wb + veh.m1 * G / 4
    w0r = 0.5 * m2 * G * veh.lf / wb + veh.m1 * G / 4
    eps, a_dem = BRAKE_FADE_SPEED, 1.2 * G
    t_b = 0.5 + get_driver("attentive").reaction_time_s

    def demand(u):
        x = u / eps
        return a_dem if x >= 1 else (a_dem * x * (2 - x) if x > 0 else 0.0)

    def decel(dem):
        def resid(a):
            wtp = m2 * (-a) * veh.h0 / wb
            loads = (w0f - wtp / 2, w0r + wtp / 2)
            total = 2 * sum(loads)
            f = sum(min(m2 * dem * w / total, (t.b1 * w / G + t.b2) * w) for w in loads)
            return 2 * f / m2 - a

        return 0.0 if dem == 0.0 else brentq(resid, 0.0, 30.0, xtol=1e-15, rtol=1e-15)

    res = S.simulate(_still(6.0), veh, 100.0, braking=BrakingScenario(0.5, 1.2), driver="attentive")
    after = res.t >= t_b
    sol = solve_ivp(
        lambda _, y: [-decel(demand(y[0]))],
        (t_b, res.t[-1]),
        [U0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        t_eval=res.t[after],
    )
    assert sol.success
    assert np.all(res.u[~after] == U0)
    err = np.abs(res.u[after] - sol.y[0])
    assert np.max(err) < 1e-5
    assert np.max(err[res.u[after] > 1.0]) < 1e-9  # before the fade: decelerating at the peak
    assert res.u[-1] < 1e-3 and np.all(res.u >= 0)


def test_model_derivatives_with_a_demand_give_the_shares_the_slip_and_the_ellipse():
    """The array form of the model (``derivatives``) under a demand, at a state with slip."""
    from quakedrive import model as M

    veh = get_vehicle("sedan")
    p = M.pack_parameters(veh)
    st = np.zeros(M.NSTATE)
    st[M.S_U], st[M.S_V], st[M.S_R] = 20.0, 0.3, 0.05
    out, aux = np.zeros(M.NSTATE), np.zeros(M.NAUX)
    M.derivatives(st, 0.0, 0.0, 0.0, p, out, aux, 2.0)
    out0, aux0 = np.zeros(M.NSTATE), np.zeros(M.NAUX)
    M.derivatives(st, 0.0, 0.0, 0.0, p, out0, aux0)
    w, fx = aux[M.A_W : M.A_W + 4], aux[M.A_FX : M.A_FX + 4]
    assert fx == pytest.approx(-veh.m2 * 2.0 * w / w.sum(), rel=1e-12)
    t = veh.tyre
    for i in range(4):
        s = aux[M.A_SLIP + i]
        assert _eq10(s, w[i], t) == pytest.approx(fx[i], rel=1e-9)
    assert aux0[M.A_SLIP] == 0.0 and np.all(aux0[M.A_FX : M.A_FX + 4] == 0.0)
    assert aux[M.A_ADEM] == 2.0 and aux[M.A_BRAKE_SHORT] == 0.0
    assert aux[M.A_CONV] == 1.0
    # the braking car decelerates by the demand (plus the lateral forces' part at this state)
    assert out[M.S_U] - out0[M.S_U] == pytest.approx(-2.0, rel=0.02)
