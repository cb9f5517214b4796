"""Physics at its edge (issue 10): a tyre carries no tension, a lifted wheel makes the status
``lift-off`` and the summary says the model is past its validity, the load-transfer ratio stays
in [0, 1]; the consumers treat lift-off as past validity.

Before: at 3,000 cm/s2 on Kobe the tyre loads reached -1,630 N (the lumped tyre spring of
Eq. 7a pulled the airborne car down), the load-transfer ratio 20, and the status was ``ok``.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

import quakedrive as qd
from quakedrive import criteria
from quakedrive.reference import simulate_reference
from quakedrive.simulation import RoadMotion, prepare, simulate, simulate_batch
from quakedrive.sweep.orchestrate import summarize

G = 9.80665
M1, M2, K1, C1 = 100.0, 1100.0, 784e3, 98.0
W_STATIC = (M1 + M2) * G  # the four tyres' static contact force [N]


def _loads(res):
    return np.vstack([res.W_11, res.W_12, res.W_21, res.W_22])


def _check_lift_off(res):
    s = res.summary()
    lifts = [e for e in res.events if e["type"] == "lift-off"]
    assert lifts and res.status == "lift-off"
    assert s["valid"] is False and "past its validity" in s["validity"]
    for e in lifts:  # each lifted tyre and its time are named in the message
        assert f"{e['tyre']} at t = {e['time_s']:.3f} s" in s["message"]
    assert 0.0 <= s["max_load_transfer_ratio"] <= 1.0
    W = _loads(res)
    fy = np.vstack([res.Fy_11, res.Fy_12, res.Fy_21, res.Fy_22])
    assert np.any(W <= 0) or s["min_tyre_load_n"] > 0  # lifted between samples
    assert not np.any(fy[W <= 0]), "a tyre without load carries no force"
    # the four contact forces together never pull on the road: sum W = (m1+m2) g minus the
    # tyre force change k1 zeta1 + c1 zeta1', which is capped at the static load
    assert np.all(W.sum(axis=0) >= -1e-6 * W_STATIC)
    return s


def test_vertical_shaking_above_1g_lifts_the_car_and_agrees_with_the_reference():
    """Vertical 1.3 g at 1.2 Hz (near the body mode): the car leaves the road.  The capped tyre
    force (no tension) is written independently in the solve_ivp reference: the two agree."""
    dt, n = 0.005, 1201
    t = np.arange(n) * dt
    z = 1300.0 * np.sin(2 * np.pi * 1.2 * t) * np.minimum(1.0, t / 2.0)
    y = 50.0 * np.sin(2 * np.pi * 1.0 * t)
    m = RoadMotion(dt, np.zeros(n), y, z)
    res = simulate(m, dt_sim=0.001)
    s = _check_lift_off(res)
    # the cap was reached: the uncapped tyre force k1 zeta1 + c1 zeta1' exceeds the static load
    assert np.max(K1 * res.zeta1 + C1 * res.zeta1_dot) > W_STATIC
    # the lumped vertical model (7) takes the same load off each tyre (15): at the cap the rear
    # tyres (smaller static load) are at W < 0, the front ones still > 0; only their sum is the
    # airborne car's zero.  Past validity either way (docs/model.md, "Lift-off").
    assert {"21", "22"} <= {e["tyre"] for e in res.events if e["type"] == "lift-off"}
    hist, summ = simulate_reference(m, rtol=1e-9, atol=1e-12)
    assert summ["status"] == "lift-off"
    for key in ("zeta1", "zeta2", "v", "Y"):
        ref = hist[key]
        scale = np.max(np.abs(ref)) + 1e-300
        err = np.max(np.abs(getattr(res, key) - ref)) / scale
        assert err < 1e-3, (key, err)
    assert s["max_load_transfer_ratio"] == pytest.approx(summ["max_load_transfer_ratio"], abs=1e-3)


def test_lateral_lift_off_is_past_validity():
    """The existing lift-off motion (vertical near the body mode and 200 cm/s2 lateral)."""
    dt, n = 0.005, 2001
    t = np.arange(n) * dt
    z = 800.0 * np.sin(2 * np.pi * 1.2 * t) * np.minimum(1.0, t)
    y = 200.0 * np.sin(2 * np.pi * 1.0 * t)
    res = simulate(RoadMotion(dt, np.zeros(n), y, z))
    _check_lift_off(res)
    row = simulate_batch(RoadMotion(dt, np.zeros(n), y, z)).iloc[0]
    assert row.status == "lift-off" and not row.valid


def test_still_ground_nothing_changes():
    z = np.zeros(501)
    s = simulate(RoadMotion(0.01, z, z, z), speed_kmh=100.0).summary()
    assert s["status"] == "ok" and s["valid"] is True and s["validity"] == ""
    assert s["max_load_transfer_ratio"] == 0.0 and json.loads(s["events"]) == []


def test_kobe_3000_is_lift_off_and_800_is_ok(records_dir):
    d = records_dir / "01_kobe_1995_JMA_Kobe"
    gm = qd.read(*(d / f"RSN1106_KOBE_KJM{c}.AT2" for c in ("000", "090", "-UP")))
    m = prepare(gm, pga=3000.0, transverse="NS")
    res = simulate(m)
    s = _check_lift_off(res)
    assert s["max_load_transfer_ratio"] < 1.0  # was 20 (raw loads of 15, some negative)
    assert s["min_tyre_load_n"] > -1630.0  # the tyre no longer pulls the car down
    ok = simulate_batch(m, scales=[800.0 / 3000.0], speeds_kmh=[60, 100, 120])
    assert (ok.status == "ok").all() and ok.valid.all() and (ok.validity == "").all()
    assert (ok.min_tyre_load_n > 0).all() and (ok.max_load_transfer_ratio < 0.5).all()


def _table(status, valid, **cols):
    n = len(status)
    base = {
        "vehicle": ["compact"] * n,
        "max_lateral_velocity_m_s": [0.01] * n,
        "max_yaw_rate_rad_s": [0.001] * n,
        "max_lateral_displacement_m": [0.01] * n,
        "max_abs_acc_transverse_m_s2": [0.1] * n,
        "min_tyre_load_n": [1000.0] * n,
        "max_load_transfer_ratio": [0.1] * n,
        "max_friction_use_front": [0.1] * n,
        "max_friction_use_rear": [0.1] * n,
        "lateral_displacement_envelope_m": [[0.01, 0.01]] * n,
        "envelope_dt_s": [0.5] * n,
        "t_strong_motion_end_s": [0.0] * n,
        "lane_departed": [False] * n,  # the whole run's lane criterion (issue 11)
        "max_lane_excursion_m": [0.0] * n,
        "status": status,
        "valid": valid,
    }
    base.update(cols)
    return pd.DataFrame(base)


@pytest.mark.parametrize("name", sorted(criteria.CRITERIA))
def test_a_lift_off_case_fails_every_criterion(name):
    """A lifted wheel is past the model's validity: small maxima cannot clear the case (like a
    spin-out); an ok case with the same numbers passes; a spin-out after a lift-off (valid
    False) fails too."""
    crit = name + ("=1" if criteria.CRITERIA[name][2] else "")
    df = _table(["ok", "lift-off", "spin-out", "ok"], [True, False, False, False])
    failed = criteria.evaluate(df, crit).tolist()
    assert failed == [False, True, True, True]


def test_sweep_summary_counts_lift_off():
    df = _table(["ok", "lift-off", "lift-off", "spin-out", "failed"], [True] + [False] * 4)
    for col in ("max_lateral_velocity_m_s", "max_yaw_rate_rad_s", "max_lateral_displacement_m"):
        df[col] = 1.0
    s = summarize(df)
    assert (s["ok"], s["lift_off"], s["spin_out"], s["failed"]) == (1, 2, 1, 1)


def test_fragility_and_closure_count_a_lifted_wheel_as_a_failure():
    """Through the analyses: a lift-off case whose sampled loads stayed > 0 (the wheel lifted
    between samples) is a failure of the lift-off criterion, not an 'ok'."""
    from quakedrive import closure, fragility

    pga = np.array([100.0, 200.0, 300.0, 400.0, 500.0, 600.0])
    status = ["ok", "ok", "lift-off", "ok", "lift-off", "lift-off"]
    df = _table(status, [s == "ok" for s in status], pga_transverse_cm_s2=pga)
    df["record"] = ["a", "b", "a", "b", "a", "b"]
    res = fragility.analyse(df, "lift-off", indices=("pga",), n_boot=0)
    assert res.n_cases == 6 and res.n_failures == 3
    df["record"] = list("abcdef")  # one event per case
    out = closure.analyse(df, "lift-off", ["pga>=350"], per="case", indices=["pga"])
    # the rule leaves 100-300 open: the lift-off case at 300 is a missed failure
    assert out.rules[0].cases["missed_failures"] == 1
    assert out.rules[0].cases["needless_closures"] == 1
