"""The steering driver inside the compiled kernel (issue 11; docs/driver.md, "Kernel
integration"): the open loop untouched, the true delay, the independent oracle, outcomes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from quakedrive import kernel as K
from quakedrive import model as M
from quakedrive.cli import main
from quakedrive.criteria import LANE_WIDTH_M
from quakedrive.driver import get_driver
from quakedrive.driver.linear import offset_return_time, return_time
from quakedrive.driver.outcomes import lane_departure
from quakedrive.driver.pack import ND, pack_drivers
from quakedrive.errors import InputError, ParameterError
from quakedrive.reference_driver import simulate_reference_driver
from quakedrive.simulation import (
    RoadMotion,
    _status,
    pack_parameters,
    prepare,
    simulate,
    simulate_batch,
)
from quakedrive.synthetic import synthetic_motion
from quakedrive.vehicle import body_extents, get_vehicle

DT = 0.01
DRIVER_COLUMNS = (
    "driver",
    "t_driver_start_s",
    "lane_departed",
    "t_lane_departure_s",
    "max_lane_excursion_m",
    "lane_returned",
    "max_steering_wheel_deg",
    "max_steering_wheel_rate_deg_s",
)


def _pulse(amp_cm_s2: float, t_end: float = 20.0) -> RoadMotion:
    """A transverse half-sine ground acceleration of 1 s at t = 1 s."""
    t = np.arange(int(round(t_end / DT)) + 1) * DT
    y = np.where((t >= 1.0) & (t <= 2.0), amp_cm_s2 * np.sin(np.pi * (t - 1.0)), 0.0)
    z = np.zeros_like(t)
    return RoadMotion(DT, z, y, z)


@pytest.fixture(scope="module")
def quake() -> RoadMotion:
    """The synthetic Kobe-like record (3 components, 30 s) as applied, at 200 cm/s2."""
    return prepare(synthetic_motion("kobe-like"), pga=200.0)


# -- (a) the open loop is untouched ------------------------------------------------------------
def test_open_loop_has_the_new_columns_and_no_driver_state(quake):
    df = simulate_batch(quake, scales=[0.5, 1.0], speeds_kmh=[60.0, 100.0])
    for c in DRIVER_COLUMNS:
        assert c in df.columns
    assert (df["driver"] == "none").all()
    assert np.all(df["t_driver_start_s"] == np.inf)
    assert np.all(df["max_steering_wheel_deg"] == 0.0)
    none = simulate_batch(quake, scales=[0.5, 1.0], speeds_kmh=[60.0, 100.0], driver="none")
    assert none.drop(columns="events").equals(df.drop(columns="events"))
    r = simulate(quake, "compact", 100.0)
    assert np.all(r.driver_z == 0.0) and np.all(r.steering_wheel == 0.0)


def test_a_driver_who_never_starts_leaves_the_run_bit_for_bit_the_open_loop(quake):
    """Every driver computation but the steer (history samples, detection) runs: the car's
    history must not change by one bit (and neither the step: tau = 0.2 s > 2 dt_sim)."""
    never = get_driver("average", threshold_acc_m_s2=1e6, threshold_offset_m=1e6)
    a = simulate(quake, "compact", 100.0)
    b = simulate(quake, "compact", 100.0, driver=never)
    assert b.summary()["t_driver_start_s"] == math.inf
    assert np.array_equal(a.history, b.history)
    sa, sb = a.summary(), b.summary()
    for k, v in sa.items():
        if k != "driver":
            assert sb[k] == v, k


# -- (b) before the start: the open loop exactly -----------------------------------------------
@pytest.mark.parametrize("driver", ["attentive", "average", "startled"])
def test_before_the_drivers_start_the_history_is_the_open_loops_exactly(quake, driver):
    a = simulate(quake, "compact", 100.0)
    b = simulate(quake, "compact", 100.0, driver=driver)
    t0 = b.summary()["t_driver_start_s"]
    d = get_driver(driver)
    # detection by the felt acceleration early in the shaking, then the reaction time
    assert d.reaction_time_s < t0 < 10.0
    before = b.t < t0
    assert before.sum() > 50
    assert np.array_equal(a.history[before], b.history[before])
    after = b.t > t0 + d.perception_delay_s + 0.05
    assert np.any(b.steering_wheel[after] != 0.0)


def test_before_the_start_on_a_real_record(records_dir):
    import quakedrive as qd

    folder = records_dir / "01_kobe_1995_JMA_Kobe"
    gm = qd.read(*(folder / f"RSN1106_KOBE_KJM{c}.AT2" for c in ("000", "090", "-UP")))
    m = prepare(gm, pga=300.0, transverse="NS")
    a = simulate(m, "sedan", 80.0)
    b = simulate(m, "sedan", 80.0, driver="average")
    before = b.t < b.summary()["t_driver_start_s"]
    assert before.sum() > 100
    assert np.array_equal(a.history[before], b.history[before])


# -- (c) the independent oracle ----------------------------------------------------------------
def test_kernel_agrees_with_the_independent_closed_loop_oracle_to_1e_6(quake):
    """Seismic case (the Kobe-like record at 100 cm/s2, its first 15 s, compact car, quasi-
    static roll as the oracle requires, 100 km/h, ``average``: peak steering wheel 1.6 deg,
    far from the 578 deg and 520 deg/s limits).  The kernel at dt_sim = 1 ms against the
    oracle (solve_ivp RK45, method of steps on a dense history, rtol 1e-10) started at the
    kernel's t0: Y, psi and delta_sw within 1e-6 of their peaks at every record sample
    (measured 9e-8, 2e-8, 1e-8); the start within one step after the oracle's detection +
    reaction."""
    m = prepare(synthetic_motion("kobe-like"), pga=100.0)
    n = int(round(15.0 / m.dt)) + 1
    short = dataclasses.replace(m, x=m.x[:n], y=m.y[:n], z=m.z[:n])
    veh = get_vehicle("compact", roll="quasi-static")
    r = simulate(short, veh, 100.0, driver="average", dt_sim=0.001)
    s = r.summary()
    assert s["status"] == "ok" and s["max_steering_wheel_deg"] < 10.0
    t0 = s["t_driver_start_s"]
    assert 1.0 < t0 < 10.0
    h, info = simulate_reference_driver(
        short, veh, 100.0, driver="average", start_time_s=t0, rtol=1e-10, atol=1e-12
    )
    assert info["status"] == "ok" and info["loop_failures"] == 0
    assert h["t"].size == r.t.size
    for ours, theirs in (("Y", "Y"), ("psi", "psi"), ("steering_wheel", "delta_sw")):
        peak = np.max(np.abs(h[theirs]))
        assert peak > 0
        assert np.max(np.abs(getattr(r, ours) - h[theirs])) < 1e-6 * peak, ours
    # the start: the oracle's exact detection + reaction, the kernel's first step after it
    t_go = info["t_detect_s"] + get_driver("average").reaction_time_s
    assert 0.0 <= t0 - t_go < 0.001 + 1e-9


def test_a_delay_shorter_than_the_step_reduces_the_step_and_agrees_with_the_oracle():
    """tau = 8 ms < dt_sim = 10 ms: the kernel takes h <= tau/2 (3 sub-steps of the 10 ms
    samples) and still agrees with the oracle to 1e-6 of the peaks (measured 5e-8) on a 30
    cm/s2 transverse pulse."""
    veh = get_vehicle("compact", roll="quasi-static")
    d = get_driver("average", perception_delay_s=0.008)
    m = _pulse(30.0, 10.0)
    r = simulate(m, veh, 100.0, driver=d)
    s = r.summary()
    assert s["status"] == "ok" and s["dt_sim_s"] == pytest.approx(0.01 / 3)
    h, _ = simulate_reference_driver(
        m, veh, 100.0, driver=d, start_time_s=s["t_driver_start_s"], rtol=1e-10, atol=1e-12
    )
    for ours, theirs in (("Y", "Y"), ("psi", "psi"), ("steering_wheel", "delta_sw")):
        peak = np.max(np.abs(h[theirs]))
        assert np.max(np.abs(getattr(r, ours) - h[theirs])) < 1e-6 * peak, ours


def test_no_delay_reads_the_current_state_and_agrees_with_the_linear_loop():
    """tau = 0 (the angles and rates of the current stage, no history): against the assembled
    linear bicycle + driver (driver.assembly, the same law) on a transverse pulse: within 5e-4
    of the peaks at 3 cm/s2 and about 9x that at 30 cm/s2, the full model's nonlinearity (the
    oracle's pattern against the same linear loop, tests/test_reference_driver.py)."""
    from quakedrive.driver.assembly import simulate_bicycle_driver

    veh = get_vehicle("compact", roll="quasi-static")
    d = get_driver("average", perception_delay_s=0.0, reaction_time_s=0.0)
    d = dataclasses.replace(d, threshold_acc_m_s2=1e-9)  # from the first motion (t = 1.01 s)
    errs = []
    for amp in (3.0, 30.0):
        m = _pulse(amp, 15.0)
        t = np.arange(m.y.size) * DT
        r = simulate(m, veh, 100.0, driver=d)
        assert r.status == "ok" and r.summary()["t_driver_start_s"] == pytest.approx(1.01)
        lin = simulate_bicycle_driver(
            veh, d, 100.0, 15.0, h=DT, start_at_zero=True,
            ground_acc=lambda x, t=t, y=m.y: float(np.interp(x, t, y / 100.0)),
        )  # fmt: skip
        e = [
            np.max(np.abs(lin["x"][:, i] - getattr(r, k))) / np.max(np.abs(getattr(r, k)))
            for i, k in ((3, "Y"), (2, "psi"), (5, "steering_wheel"))
        ]
        errs.append(max(e))
    assert errs[0] < 5e-4
    assert 4.0 < errs[1] / errs[0] < 15.0


# -- (d) the drift returns -----------------------------------------------------------------------
def test_after_moderate_shaking_the_drift_returns_to_the_lane_centre():
    """El Centro-like at 400 cm/s2 then 30 s of still ground: the open loop keeps the yaw angle
    the shaking left and drifts 1.6 m away on a straight line; with the driver |Y| is below a
    centimetre at the end (measured 1e-10 m) and the heading straight again."""
    m = prepare(synthetic_motion("elcentro-like"), pga=400.0)
    pad = np.zeros(3000)
    long = dataclasses.replace(m, x=np.r_[m.x, pad], y=np.r_[m.y, pad], z=np.r_[m.z, pad])
    for driver in ("attentive", "average", "startled"):
        a = simulate(long, "compact", 100.0)
        b = simulate(long, "compact", 100.0, driver=driver)
        assert b.status == "ok"
        assert abs(a.Y[-1]) > 1.0
        assert abs(b.Y[-1]) < 0.01, driver
        assert abs(b.psi[-1]) < 1e-3


# -- (e) low speed -------------------------------------------------------------------------------
def test_no_nan_at_any_speed_down_to_standstill(quake):
    df = simulate_batch(quake, speeds_kmh=[0.0, 1.0, 5.0, 20.0], driver="average")
    assert (df["status"] == "ok").all(), df["message"].tolist()
    never = ["t_lane_departure_s", "t_two_wheel_lift_s", "t_stop_s"]  # inf: never happened
    num = df.select_dtypes("number").drop(columns=never)
    assert np.all(np.isfinite(num.to_numpy(dtype=float)))
    assert np.all(np.isfinite(df["t_driver_start_s"]))
    r = simulate(quake, "compact", 1.0, driver="average")
    assert np.all(np.isfinite(r.history))


# -- (f) the 0.5 m offset, against the linear closed loop -----------------------------------------
def _kernel_history(motion, veh, speed_kmh, driver, initial_offset_m=0.0):
    """kernel.run_batch on one case with the driver row packed by driver.pack."""
    p = pack_parameters(veh, 1e-12, 50, slip_speed_floor=M.SLIP_SPEED_FLOOR)
    dp = pack_drivers(driver, veh, [speed_kmh], LANE_WIDTH_M, initial_offset_m=initial_offset_m)
    n = motion.y.size
    summ, env, ev = np.zeros((1, K.NSUM)), np.zeros((1, 1)), np.zeros((1, K.NEV))
    hist = np.zeros((1, n, K.NHIST))
    g = [np.ascontiguousarray(a * 0.01) for a in (motion.x, motion.y, motion.z)]
    K.run_batch(*g, DT, 1, np.ones(1), np.array([speed_kmh / 3.6]), 0.0, p, 1e9, True, hist,
                summ, env, ev, dp, np.array([np.inf, 0.0, 0.0]))  # fmt: skip
    return np.arange(n) * DT, hist[0], summ[0]


@pytest.mark.parametrize(("vehicle", "speed"), [("compact", 100.0), ("bus", 60.0)])
def test_offset_return_matches_the_linear_closed_loop(vehicle, speed):
    """A car off the lane centre by 0.5 m on still ground, the driver acting from t = 0: the
    return time to within 0.1 m of the full nonlinear kernel within 3 % of the linearised car
    + driver's (driver.linear.offset_return_time, exact delay), and the paths within 2 % of the
    offset (the difference: atan and the tyres' nonlinearity at 0.5 m on 8 m)."""
    from quakedrive.driver.linear import IY, offset_response

    veh = get_vehicle(vehicle, roll="quasi-static")
    drv = get_driver("average", reaction_time_s=0.0)  # detected at t = 0 (|Y| >= 0.2 m)
    still = RoadMotion(DT, *(np.zeros(4001),) * 3)
    t, hist, summ = _kernel_history(still, veh, speed, drv, initial_offset_m=0.5)
    assert summ[K.K_T_START] == 0.0 and summ[K.K_STATUS] == K.STATUS_OK
    y = hist[:, M.S_Y]
    lin = offset_return_time(veh, drv, speed)
    t_ret = return_time(t, y, 0.1)
    assert t_ret == pytest.approx(lin["return_time_s"], rel=0.03)
    tl, xl = offset_response(veh, drv, speed)
    assert np.max(np.abs(np.interp(t, tl, xl[:, IY]) - y)) < 0.02 * 0.5
    assert abs(y[-1]) < 0.01


# -- outcomes ------------------------------------------------------------------------------------
@pytest.mark.parametrize("driver", [None, "average", "startled"])
def test_in_kernel_lane_departure_equals_outcomes_on_the_history(driver):
    """The kernel's monitor (at the record samples) against driver.outcomes.lane_departure on
    the returned Y and psi (the footprint of vehicle.body_extents, the lane of criteria), on a
    1 s transverse pulse of 100 and 400 cm/s2: the open loop departs and drifts on (3 m, 15 m
    beyond the edge), the drivers stay in at 100 and depart and come back at 400."""
    veh = get_vehicle("compact")
    front, rear = body_extents(veh)
    seen = []
    for scale in (1.0, 4.0):
        r = simulate(_pulse(100.0), veh, 100.0, scale=scale, driver=driver)
        s = r.summary()
        o = lane_departure(r.t, r.Y, r.psi, width_m=veh.width, front_m=front, rear_m=rear,
                           lane_width_m=LANE_WIDTH_M)  # fmt: skip
        assert s["lane_departed"] == o["departed"]
        assert s["max_lane_excursion_m"] == pytest.approx(o["max_excursion_m"], abs=1e-12)
        assert s["lane_returned"] == o["returned"]
        if o["departed"]:
            assert s["t_lane_departure_s"] == pytest.approx(o["t_first_departure_s"], abs=1e-9)
        else:
            assert s["t_lane_departure_s"] == math.inf
        seen.append((s["lane_departed"], s["lane_returned"]))
    if driver is None:
        assert seen == [(True, False), (True, False)]
    else:
        assert seen == [(False, False), (True, True)]


def test_body_extents_are_the_length_about_the_wheelbase():
    veh = get_vehicle("compact")
    f, r = body_extents(veh)
    assert f + r == pytest.approx(veh.length)
    assert f - r == pytest.approx(veh.lf - veh.lr)


def test_peak_steering_is_that_of_the_history(quake):
    r = simulate(quake, "compact", 100.0, driver="startled")
    s = r.summary()
    assert s["max_steering_wheel_deg"] == pytest.approx(
        math.degrees(np.max(np.abs(r.steering_wheel))), rel=1e-12
    )
    # the rate monitor is the exact derivative (D5); central differences agree to a few %
    fd = np.max(np.abs(np.gradient(r.steering_wheel, r.t)))
    assert s["max_steering_wheel_rate_deg_s"] == pytest.approx(math.degrees(fd), rel=0.05)


# -- (g) the delay history refuses to guess; bad input -------------------------------------------
def test_delay_history_reads_exactly_inside_and_nan_outside():
    """A cubic stored with its exact rate at uneven times is read back exactly (Hermite); a
    time newer than the newest sample or older than the oldest kept is NaN."""
    n = K.delay_slots(0.05, 0.01)
    assert n == 9
    rt, rv = np.zeros(n), np.zeros((n, 4))
    times = np.cumsum(np.r_[0.0, np.full(14, 0.013), np.full(6, 0.01)])

    def f(t):
        return 1.0 + t - 2.0 * t**2 + 3.0 * t**3, 1.0 - 4.0 * t + 9.0 * t**2

    for i, ti in enumerate(times):
        rt[i % n] = ti
        rv[i % n] = [*f(ti), *(-np.array(f(ti)))]
    nw = times.size
    ic = 0
    for tq in np.linspace(times[nw - n] + 1e-6, times[-1] - 1e-6, 17):
        v, dv, w, dw, ic = K._delay_read(rt, rv, nw, ic, tq, 1e-12)
        assert v == pytest.approx(f(tq)[0], abs=1e-14)
        assert dv == pytest.approx(f(tq)[1], abs=1e-12)
        assert w == pytest.approx(-f(tq)[0], abs=1e-14)
    for tq in (times[-1] + 1e-6, times[nw - n] - 1e-6, 0.0, -1.0):
        assert all(math.isnan(x) for x in K._delay_read(rt, rv, nw, 0, tq, 1e-12)[:4])


def test_a_delay_read_outside_the_window_is_a_failed_case_with_its_message():
    veh = get_vehicle("compact")
    s = np.zeros(K.NSUM)
    s[K.K_STATUS] = K.STATUS_DELAY
    s[K.K_DELAY_T] = 3.25
    status, msgs, validity = _status(veh, s, -np.ones(K.NEV))
    assert status == "failed" and "delay history" in msgs[0] and "3.250" in msgs[0]
    assert validity


def test_bad_driver_input_is_a_clear_error(tmp_path, quake):
    with pytest.raises(ParameterError, match="driver"):
        simulate_batch(quake, driver="nobody")
    bad = tmp_path / "d.toml"
    bad.write_text('[parameters]\nreaction_time_s = "slow"\n')
    with pytest.raises(InputError, match="reaction_time_s"):
        simulate_batch(quake, driver=bad)
    with pytest.raises(InputError, match="d2.toml"):
        simulate(quake, driver=tmp_path / "d2.toml")
    assert pack_drivers(None, get_vehicle("compact"), [50.0], LANE_WIDTH_M).shape == (1, ND)


def test_cli_run_with_a_driver(tmp_path, capsys, records_dir):
    import json

    folder = records_dir / "01_kobe_1995_JMA_Kobe"
    files = [str(folder / f"RSN1106_KOBE_KJM{c}.AT2") for c in ("000", "090", "-UP")]
    assert main(["run", *files, "--pga", "300", "--driver", "average", "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["driver"] == "average" and js["t_driver_start_s"] > 0
    assert "max_steering_wheel_deg" in js and "lane_departed" in js
    bad = tmp_path / "bad.toml"
    bad.write_text("[parameters]\nsteering_ratio = -3\n")
    assert main(["run", *files, "--driver", str(bad)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.toml" in err[0] and "steering_ratio" in err[0]
    assert main(["run", *files, "--driver", "nobody"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "driver" in err[0]


def test_cli_run_brakes_on_a_warning(capsys, records_dir):
    """run --warning T --brake G: the driver brakes from T + their reaction time; on the
    nearly still first seconds of the record the stop is the closed form u0 t_b + u0^2/(2a)
    to well within 2 % (the fade of D10 and the ground's small push make the difference)."""
    import json

    folder = records_dir / "01_kobe_1995_JMA_Kobe"
    files = [str(folder / f"RSN1106_KOBE_KJM{c}.AT2") for c in ("000", "090", "-UP")]
    argv = ["run", *files, "--pga", "100", "--driver", "average", "--warning", "1", "--brake"]
    assert main([*argv, "0.3", "--json"]) == 0
    js = json.loads(capsys.readouterr().out)
    u0, a, t_b = 100 / 3.6, 0.3 * 9.80665, 1.0 + 1.25  # average: reaction 1.25 s (Green 2000)
    assert js["brake_demand_met"] and js["final_speed_kmh"] < 0.1
    assert js["distance_m"] == pytest.approx(u0 * t_b + u0**2 / (2 * a), rel=0.02)
    assert js["t_stop_s"] == pytest.approx(t_b + u0 / a, rel=0.02)
    assert main([*argv[:-1]]) == 2  # --warning without --brake: a usage error
    assert "together" in capsys.readouterr().err
