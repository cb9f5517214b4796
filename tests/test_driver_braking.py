"""Braking on a warning: slip from eq. (10), friction ellipse, low speed, stopping distance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quakedrive.driver import braking
from quakedrive.errors import ParameterError
from quakedrive.tyre import longitudinal_force

G = 9.80665
B = (-0.0005, 1.2, 0.1, 0.8, 0.005)  # Table I b1..b5
W = 366.3 * G  # static front load [N] (366.3 kgf)


def eq10_by_hand(s: float, w_n: float, e: float = 0.0) -> float:
    """Eq. (10) in kgf, written out here: BCD = (b3 W^2 + b4 W) e^{-b5 W}, D = (b1 W + b2) W."""
    b1, b2, b3, b4, b5 = B
    w = w_n / G
    bcd = (b3 * w * w + b4 * w) * math.exp(-b5 * w)
    d = (b1 * w + b2) * w
    bb = bcd / (1.65 * d)
    phi = bb * s - e * (bb * s - math.atan(bb * s))
    return d * math.sin(1.65 * math.atan(phi)) * G


@pytest.mark.parametrize("e", [0.0, 0.4])
@pytest.mark.parametrize("s", [-0.002, -0.03, -0.08, 0.05])
def test_steady_slip_gives_eq10_and_the_inverse_returns_it(s, e):
    f = eq10_by_hand(s, W, e)
    assert longitudinal_force(s, W, *B, 1.65, e, 0) == pytest.approx(f, rel=1e-12)
    back, sat = braking.slip_for_force(f, W, *B, 1.65, e, 0)
    if abs(s) < 0.39:  # on the rising branch (the peak: B s = tan(pi/2C), |s| = 0.39)
        assert sat == 0.0
        assert back == pytest.approx(s, rel=1e-9, abs=1e-13)


def test_demand_beyond_the_peak_is_flagged():
    d = braking.longitudinal_peak(W, *B)
    assert d == pytest.approx((B[0] * 366.3 + B[1]) * 366.3 * G)
    s, sat = braking.slip_for_force(-1.2 * d, W, *B)
    assert sat == 1.0
    assert abs(longitudinal_force(s, W, *B)) == pytest.approx(d, rel=1e-12)  # at the peak
    assert braking.slip_for_force(-100.0, 0.0, *B) == (0.0, 1.0)  # lifted off: nothing


def test_friction_ellipse():
    assert braking.friction_ellipse(0.0, -1234.0, 5000.0) == -1234.0  # eq. (9) unchanged
    assert braking.friction_ellipse(-3000.0, -1000.0, 5000.0) == pytest.approx(-800.0)
    assert braking.friction_ellipse(-5000.0, -1000.0, 5000.0) == 0.0
    fx, fy0, dx = -2000.0, 4000.0, 4500.0  # the result lies on or inside the ellipse
    fy = braking.friction_ellipse(fx, fy0, dx)
    assert (fx / dx) ** 2 + (fy / fy0) ** 2 == pytest.approx(1.0)


def test_smooth_floor_is_exact_above_eps_and_c1():
    eps = 0.5
    assert braking.smooth_floor(3.0, eps) == 3.0 and braking.smooth_floor(-3.0, eps) == 3.0
    assert braking.smooth_floor(0.0, eps) == 0.25
    h = 1e-7
    left = braking.smooth_floor(eps - h, eps)
    assert left == pytest.approx(eps - h, abs=1e-13)  # value and slope match at eps
    assert math.isfinite(braking.body_slip_regularised(0.0, 0.1, eps))
    assert braking.body_slip_regularised(20.0, 0.1, eps) == math.atan(0.1 / 20.0)


def test_rk4_standstill_bound_is_the_stability_limit():
    """At eps from the bound (margin 1) the largest standstill eigenvalue sits on RK4's limit."""
    from quakedrive.analysis import axle_cornering_stiffness

    h = 0.01
    eps = braking.min_regularisation_speed("compact", h, margin=1.0)
    cf, cr = axle_cornering_stiffness("compact")
    m, iz, lf, lr = 1100.0, 637.0, 1.0, 1.635
    a = -np.array(
        [
            [(cf + cr) / m, (cf * lf - cr * lr) / m],
            [(cf * lf - cr * lr) / iz, (cf * lf**2 + cr * lr**2) / iz],
        ]
    ) / (eps / 2)
    assert np.max(np.abs(np.linalg.eigvals(a))) * h == pytest.approx(braking.RK4_REAL_LIMIT)
    assert braking.min_regularisation_speed("compact", h) == pytest.approx(1.5 * eps)


def test_demand_fades_to_rest_and_waits_for_the_reaction():
    assert braking.brake_demand(0.9, 1.0, 20.0, 0.0, 3.0, 0.5) == 0.0
    assert braking.brake_demand(1.0, 1.0, 20.0, 0.0, 3.0, 0.5) == 3.0
    # a x (2 - x) over the last eps, x = (u - u_t)/eps: 3 * 0.5 * 1.5
    assert braking.brake_demand(2.0, 1.0, 0.25, 0.0, 3.0, 0.5) == 2.25
    assert braking.brake_demand(2.0, 1.0, 0.5, 0.0, 3.0, 0.5) == 3.0  # continuous at eps
    # a stop is held: rolling back at 0.1 m/s, x = -0.2: 3 * (-0.2) * 1.8
    assert braking.brake_demand(2.0, 1.0, -0.1, 0.0, 3.0, 0.5) == pytest.approx(-1.08)
    assert braking.brake_demand(2.0, 1.0, -2.0, 0.0, 3.0, 0.5) == -3.0
    assert braking.brake_demand(2.0, 1.0, 15.0, 15.0, 3.0, 0.5) == 0.0  # target reached
    assert braking.brake_demand(2.0, 1.0, 14.0, 15.0, 3.0, 0.5) == 0.0  # no push below it
    # C1 at x = 1: the slope from below, 3 (2 - 2x)/eps, vanishes there
    lo = braking.brake_fade(0.5 - 1e-7, 0.0, 3.0, 0.5)
    assert (3.0 - lo) / 1e-7 == pytest.approx(0.0, abs=1e-5)


def test_stop_from_100_kmh_at_03g_is_the_closed_form_within_2_percent():
    """u0^2/(2a) + u0 t_r: 165.9 m for the average driver (t_r = 1.25 s)."""
    sc = braking.BrakingScenario(warning_time_s=2.0, decel_g=0.3)
    res = braking.simulate_straight_braking("compact", sc, 1.25, 100.0)
    u0 = 100 / 3.6
    ideal = braking.stopping_distance(u0, 0.3 * G, 1.25)
    travelled = res["x"][-1] - u0 * 2.0  # distance from the warning on
    assert travelled == pytest.approx(ideal, rel=0.02)
    assert abs(res["u"][-1]) < 1e-3 and np.all(res["u"] > -1e-9)  # at rest, never reversing
    assert not res["saturated"] and res["max_slip"] < 0.05
    assert np.all(np.isfinite(res["u"]))


def test_scenario_validation():
    with pytest.raises(ParameterError, match="decel_g"):
        braking.BrakingScenario(decel_g=0.0)
    with pytest.raises(ParameterError, match="warning_time_s"):
        braking.BrakingScenario(warning_time_s=-1.0)
    with pytest.raises(ParameterError, match="target_speed_kmh"):
        braking.BrakingScenario(target_speed_kmh=math.nan)


def test_scenario_table_errors_name_the_key():
    from quakedrive.errors import InputError

    sc = braking.BrakingScenario.from_dict({"warning_time_s": 5.0, "decel_g": 0.3}, "s.toml")
    assert sc.decel_m_s2 == pytest.approx(0.3 * G)
    with pytest.raises(InputError, match=r"s.toml: \[scenario.brake\]"):
        braking.BrakingScenario.from_dict({"brake": 0.3}, "s.toml")
    with pytest.raises(InputError, match=r"\[scenario.decel_g\]"):
        braking.BrakingScenario.from_dict({"decel_g": 3.0}, "s.toml")
