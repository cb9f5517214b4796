"""Closure rules on a hand-made table: every count below is counted by hand in the comments."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from quakedrive.closure import (
    Rule,
    analyse,
    evaluate_rule,
    events,
    parse_rule,
    roc_curve,
    threshold_for_target,
)
from quakedrive.errors import InputError, ParameterError

# six events (one ground motion each), two speeds per event: (pga, jma, [fails at 100, 120])
EVENTS = {
    "E1": (50.0, 3.9, [False, False]),
    "E2": (80.0, 4.4, [False, True]),  # event fails
    "E3": (120.0, 4.6, [False, False]),
    "E4": (200.0, 5.0, [True, True]),  # event fails
    "E5": (60.0, 4.8, [True, False]),  # event fails
    "E6": (300.0, 4.2, [False, False]),
}


def hand_table() -> pd.DataFrame:
    rows = []
    for name, (pga, jma, fails) in EVENTS.items():
        for speed, fail in zip((100, 120), fails, strict=True):
            rows.append(
                {
                    "record": name,
                    "station": "S",
                    "scale": 1.0,
                    "speed_kmh": speed,
                    "status": "ok",
                    "pga_transverse_cm_s2": pga,
                    "jma_intensity": jma,
                    "si_cm_s": pga / 5,
                    "max_lateral_velocity_m_s": 0.6 if fail else 0.1,
                }
            )
    return pd.DataFrame(rows)


CRIT = "lateral-velocity=0.5"


def failed_of(df):
    return (df["max_lateral_velocity_m_s"] >= 0.5).to_numpy()


def test_parse_rule():
    assert parse_rule("pga>=80") == Rule("pga", ">=", 80.0)
    assert parse_rule(" JMA >= 4.5 ") == Rule("jma", ">=", 4.5)
    assert parse_rule("si>30") == Rule("si", ">", 30.0)
    assert parse_rule("pga>=80").label == "pga>=80"
    for bad in ("pga<=80", "foo>=1", "pga>=abc", "pga>=-5", "pga>=nan", "pga", "pga>=1e999"):
        with pytest.raises(ParameterError) as err:
            parse_rule(bad)
        assert err.value.name == "rule"


def test_events_collapse_cases():
    df = hand_table()
    ev = events(df, failed_of(df), ["pga", "jma"])
    assert len(ev) == 6 and ev["n_cases"].tolist() == [2] * 6
    assert ev["failed"].tolist() == [False, True, False, True, True, False]
    bad = df.copy()
    bad.loc[1, "jma_intensity"] = 4.0  # E1's two cases disagree
    with pytest.raises(InputError) as err:
        events(bad, failed_of(bad), ["jma"])
    assert err.value.key == "jma_intensity"


def test_pga_rule_counts_by_hand():
    df = hand_table()
    out = evaluate_rule(parse_rule("pga>=80"), df, failed_of(df))
    e = out.events
    # closed: E2, E3, E4, E6; failures: E2, E4, E5; needless: E3, E6; missed: E5
    assert (e["n"], e["n_closed"], e["n_failures"]) == (6, 4, 3)
    assert (e["needless_closures"], e["missed_failures"], e["correct_closures"]) == (2, 1, 2)
    assert e["correct_open"] == 1  # E1
    assert e["needless_per_100"] == pytest.approx(100 * 2 / 6)
    assert e["missed_per_100"] == pytest.approx(100 * 1 / 6)
    assert e["missed_fraction"] == pytest.approx(1 / 3)
    assert e["needless_fraction"] == pytest.approx(2 / 3)
    c = out.cases
    # 12 cases, failing: E2/120, E4/100, E4/120, E5/100; closed: 8 (E2, E3, E4, E6)
    # needless: E2/100, E3 x2, E6 x2 = 5; missed: E5/100
    assert (c["n"], c["n_failures"], c["n_closed"]) == (12, 4, 8)
    assert (c["needless_closures"], c["missed_failures"]) == (5, 1)
    assert c["missed_per_100"] == pytest.approx(100 / 12)


def test_jma_rule_counts_by_hand():
    df = hand_table()
    out = evaluate_rule(parse_rule("jma>=4.5"), df, failed_of(df))
    # closed: E3 (4.6), E4 (5.0), E5 (4.8); needless: E3; missed: E2 (4.4)
    assert (out.events["n_closed"], out.events["needless_closures"]) == (3, 1)
    assert out.events["missed_failures"] == 1
    # cases: closed 6; needless: E3 x2, E5/120 = 3; missed: E2/120
    assert (out.cases["n_closed"], out.cases["needless_closures"]) == (6, 3)
    assert out.cases["missed_failures"] == 1
    # strict '>' at a value present: jma>4.6 closes E4, E5 only
    strict = evaluate_rule(parse_rule("jma>4.6"), df, failed_of(df))
    assert strict.events["n_closed"] == 2


def test_roc_by_hand_and_auc_two_ways():
    pga = np.array([50, 80, 120, 200, 60, 300.0])
    fail = np.array([False, True, False, True, True, False])
    roc = roc_curve(pga, fail, index="pga")
    # descending: 300 (safe), 200 (fail), 120 (safe), 80 (fail), 60 (fail), 50 (safe)
    assert roc.thresholds.tolist() == [np.inf, 300, 200, 120, 80, 60, 50]
    assert (roc.tpr * 3).round().tolist() == [0, 0, 1, 1, 2, 3, 3]
    assert (roc.fpr * 3).round().tolist() == [0, 1, 1, 2, 2, 2, 3]
    assert roc.missed.tolist() == [3, 3, 2, 2, 1, 0, 0]
    # AUC: trapezoids (1/3 * 1/3 + 1/3 * 1) = 4/9; Mann-Whitney: 4 of 9 (fail, safe) pairs
    # have the failure higher (200>120, 200>50, 80>50, 60>50)
    assert roc.auc == pytest.approx(4 / 9)
    mw = np.mean([f > s for f in pga[fail] for s in pga[~fail]])
    assert roc.auc == pytest.approx(mw)


def test_roc_ties():
    roc = roc_curve(np.array([1.0, 1.0, 2.0]), np.array([True, False, True]))
    assert roc.thresholds.tolist() == [np.inf, 2.0, 1.0]
    assert roc.tpr.tolist() == [0.0, 0.5, 1.0] and roc.fpr.tolist() == [0.0, 0.0, 1.0]


def test_threshold_for_target_by_hand():
    pga = np.array([50, 80, 120, 200, 60, 300.0])
    fail = np.array([False, True, False, True, True, False])
    # 3 failures (60, 80, 200); target 0.05: none may stay open -> t = 60
    t = threshold_for_target(pga, fail, index="pga", target=0.05)
    assert t.threshold == 60.0 and t.outcome["missed_failures"] == 0
    assert t.outcome["needless_closures"] == 2  # 120 and 300
    # target 0.4: one of three may stay open (1/3 < 0.4) -> t = 80
    t = threshold_for_target(pga, fail, target=0.4)
    assert t.threshold == 80.0 and t.outcome["missed_failures"] == 1
    # target exactly 1/3: "below" is strict, so again none may stay open
    assert threshold_for_target(pga, fail, target=1 / 3).threshold == 60.0
    none = threshold_for_target(pga, np.zeros(6, bool))
    assert none.status == "no-failures" and none.threshold is None
    for bad in (0.0, 1.0, -0.1):
        with pytest.raises(ParameterError):
            threshold_for_target(pga, fail, target=bad)


def test_threshold_for_target_against_brute_force():
    rng = np.random.default_rng(4)
    for _ in range(20):
        x = np.round(rng.lognormal(5, 0.7, 60), 0)  # ties on purpose
        fail = rng.random(60) < 1 / (1 + np.exp(-(np.log(x) - 5) * 3))
        target = rng.uniform(0.02, 0.3)
        nf = fail.sum()
        ok = [t for t in np.unique(x) if np.sum(fail & (x < t)) < target * nf]
        assert threshold_for_target(x, fail, target=target).threshold == max(ok)


def test_analyse_per_event_and_per_case():
    df = hand_table()
    res = analyse(df, CRIT, ["pga>=80", "jma>=4.5"], target=0.05)
    assert res.n_events == 6 and res.n_cases == 12
    assert [r.rule for r in res.rules] == ["pga>=80", "jma>=4.5"]
    assert set(res.roc) == {"pga", "jma"}
    # per event, failures at pga 60, 80, 200 -> 60; jma 4.4, 4.8, 5.0 -> 4.4
    assert res.targets["pga"].threshold == 60.0
    assert res.targets["jma"].threshold == 4.4
    # jma >= 4.4 closes E2..E5 (4.4, 4.6, 5.0, 4.8): needless E3 only
    assert res.targets["jma"].outcome["needless_closures"] == 1
    per_case = analyse(df, CRIT, ["pga>=80"], per="case", indices=["pga"])
    assert per_case.targets["pga"].outcome["n"] == 12
    with pytest.raises(ParameterError):
        analyse(df, CRIT, ["pga>=80"], per="week")


def test_analyse_drops_failed_runs():
    df = hand_table()
    df.loc[0, "status"] = "failed"
    res = analyse(df, CRIT, ["pga>=80"])
    assert res.n_failed_runs == 1 and res.n_cases == 11 and res.n_events == 6


def test_a_level_split_by_float_noise_is_one_level():
    """Two records scaled to 900 cm/s2 that measure 900.0 and 899.9999999999999 (an ulp of
    the scaling's float noise, which differs between machines) are one level: the rule
    pga>=900 closes both, the ROC curve has one point for them, and their tie counts half
    in the AUC (Mann-Whitney with ties), as for exactly equal values."""
    rows = []
    for name, pga, fail in (
        ("A", 900.0, True),
        ("B", 899.9999999999999, False),
        ("C", 500.0, False),
    ):
        rows.append(
            {"record": name, "station": "S", "scale": 1.0, "speed_kmh": 100, "status": "ok",
             "pga_transverse_cm_s2": pga, "jma_intensity": 5.0, "si_cm_s": pga / 5,
             "max_lateral_velocity_m_s": 0.6 if fail else 0.1}
        )  # fmt: skip
    df = pd.DataFrame(rows)
    out = evaluate_rule(parse_rule("pga>=900"), df, failed_of(df))
    assert out.events["n_closed"] == 2 and out.events["needless_closures"] == 1
    res = analyse(df, CRIT, ["pga>=900"])
    assert res.roc["pga"].thresholds.tolist() == [np.inf, 900.0, 500.0]
    # pairs (failure, safe): (A, B) tied -> 1/2, (A, C) higher -> 1: AUC 3/4
    assert res.roc["pga"].auc == pytest.approx(0.75)
    assert res.targets["pga"].threshold == 900.0


def test_index_values_are_rounded_to_twelve_significant_digits():
    """fragility.significant: nice levels come back exactly; every value moves by at most
    half a unit of the 12th digit (5e-12 relative); 0, negative values and inf are handled."""
    from quakedrive.fragility import significant

    nice = np.array([80.0, 100.0, 250.0, 900.0, 4.5, 0.1, 2.5e-5, 1e300, -3.2, 0.0, np.inf])
    assert significant(nice).tolist() == nice.tolist()
    noisy = np.array([899.9999999999999, 900.0000000000001, 499.99999999999994, 4.500000000000001])
    assert significant(noisy).tolist() == [900.0, 900.0, 500.0, 4.5]
    x = np.random.default_rng(0).lognormal(3.0, 3.0, 100_000)
    r = significant(x)
    assert np.max(np.abs(r - x) / x) <= 5.0000001e-12
    assert np.all(
        [
            float(f"{a:.12g}") == pytest.approx(b, rel=1e-15)
            for a, b in zip(x[:500], r[:500], strict=True)
        ]
    )
