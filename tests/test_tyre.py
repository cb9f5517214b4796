"""Magic Formula (8)-(10), trail and SAT (17): against closed forms worked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quakedrive import tyre
from quakedrive.model import pack_parameters, tyre_eval
from quakedrive.vehicle import Vehicle

G = 9.80665
# Table I, typed from the paper
A1, A2, A3, A4 = -0.0005, 1.2, 6256.0, 612.0
B1, B2, B3, B4, B5 = -0.0005, 1.2, 0.1, 0.8, 0.005
# static front tyre load (12a) [N], by hand: 0.5*1100*g*1.635/2.635 + 100*g/4
W0F = 0.5 * 1100 * G * 1.635 / 2.635 + 100 * G / 4


def test_magic_formula_slope_and_peak():
    b, c, d = 11.0, 1.3, 372.0
    # slope at 0 is B C D (d/dx D sin(C atan(Bx)) = D C B at x = 0)
    h = 1e-7
    slope = (tyre.magic_formula(h, b, c, d, 0.0) - tyre.magic_formula(-h, b, c, d, 0.0)) / (2 * h)
    assert slope == pytest.approx(b * c * d, rel=1e-9)
    # peak D at C atan(B x) = pi/2, x = tan(pi/(2C))/B
    xp = math.tan(math.pi / (2 * c)) / b
    assert tyre.magic_formula(xp, b, c, d, 0.0) == pytest.approx(d, rel=1e-14)
    assert tyre.magic_formula(0.9 * xp, b, c, d, 0.0) < d
    assert tyre.magic_formula(1.1 * xp, b, c, d, 0.0) < d
    # odd
    assert tyre.magic_formula(-0.1, b, c, d, 0.0) == -tyre.magic_formula(0.1, b, c, d, 0.0)
    # with a curvature factor E the peak value is still D (where the phase is tan(pi/2C))
    e = 0.5
    xs = np.linspace(0, 1, 200001)
    ys = np.array([tyre.magic_formula(x, b, c, d, e) for x in xs[::100]])
    assert ys.max() == pytest.approx(d, rel=1e-5)
    assert tyre.peak_phase(c) == pytest.approx(math.tan(math.pi / 2.6))
    assert tyre.peak_phase(1.0) == math.inf


def test_lateral_coefficients_eq9_by_hand():
    w = 400.0  # kgf
    b, c, d, bcd = tyre.lateral_coefficients(w, A1, A2, A3, A4, 1.3)
    assert bcd == pytest.approx(A3 * math.sin(2 * math.atan(w / A4)), rel=1e-14)
    assert d == pytest.approx((A1 * w + A2) * w, rel=1e-15)
    assert b == pytest.approx(bcd / 1.3 / d, rel=1e-15)
    assert c == 1.3


def test_longitudinal_coefficients_eq10_by_hand():
    w = 400.0
    b, c, d, bcd = tyre.longitudinal_coefficients(w, B1, B2, B3, B4, B5, 1.65)
    assert bcd == pytest.approx((B3 * w * w + B4 * w) * math.exp(-B5 * w), rel=1e-14)
    assert d == pytest.approx((B1 * w + B2) * w, rel=1e-15)
    assert b == pytest.approx(bcd / 1.65 / d, rel=1e-15)


def test_kgf_reading_cornering_stiffness_and_friction():
    """MODEL.md: with W in kgf, front cornering stiffness ~54 kN/rad and mu ~1.02."""
    w_kgf = W0F / G
    assert w_kgf == pytest.approx(341.271 + 25.0, abs=0.001)
    h = 1e-7
    c_alpha = -(
        tyre.lateral_force(h, W0F, A1, A2, A3, A4) - tyre.lateral_force(-h, W0F, A1, A2, A3, A4)
    ) / (2 * h)
    assert c_alpha == pytest.approx(54.0e3, rel=0.01)
    # peak force / load = mu = a1 W + a2 (W in kgf)
    b, c, d, _ = tyre.lateral_coefficients(w_kgf, A1, A2, A3, A4, 1.3)
    xp = math.tan(math.pi / 2.6) / b
    mu = -tyre.lateral_force(xp, W0F, A1, A2, A3, A4) / W0F
    assert mu == pytest.approx(1.2 - 0.0005 * w_kgf, rel=1e-12)
    assert 1.01 < mu < 1.03


def test_kn_reading_differs_as_documented():
    """W in kN: mu = a1 W + a2 ~ 1.2 flat (MODEL.md)."""
    w_kn = W0F / 1000.0
    b, c, d, _ = tyre.lateral_coefficients(w_kn, A1, A2, A3, A4, 1.3)
    xp = math.tan(math.pi / 2.6) / b
    f = tyre.lateral_force(xp, W0F, A1, A2, A3, A4, 1.3, 0.0, tyre.LOAD_UNIT_KN)
    assert -f / W0F == pytest.approx(1.2 - 0.0005 * w_kn, rel=1e-12)


def test_lateral_force_sign_and_lift_off():
    assert tyre.lateral_force(0.02, W0F, A1, A2, A3, A4) < 0  # opposes positive slip
    assert tyre.lateral_force(-0.02, W0F, A1, A2, A3, A4) > 0
    assert tyre.lateral_force(0.0, W0F, A1, A2, A3, A4) == 0.0
    assert tyre.lateral_force(0.05, 0.0, A1, A2, A3, A4) == 0.0
    assert tyre.lateral_force(0.05, -100.0, A1, A2, A3, A4) == 0.0
    assert tyre.longitudinal_force(0.0, W0F, B1, B2, B3, B4, B5) == 0.0
    assert tyre.longitudinal_force(0.05, W0F, B1, B2, B3, B4, B5) > 0


def test_trail_and_sat():
    t0, b0 = 0.03, math.radians(10)
    assert tyre.pneumatic_trail(0.0, t0, b0) == t0
    assert tyre.pneumatic_trail(b0 / 2, t0, b0) == pytest.approx(t0 / 2)
    assert tyre.pneumatic_trail(-b0 / 2, t0, b0) == pytest.approx(t0 / 2)
    assert tyre.pneumatic_trail(b0, t0, b0) == 0.0
    assert tyre.pneumatic_trail(0.5, t0, b0) == 0.0
    y = 1234.0
    assert tyre.self_aligning_torque(0.05, y, t0, b0) == pytest.approx(t0 * (1 - 0.05 / b0) * y)


def test_tyre_eval_matches_pieces_and_its_slope():
    p = pack_parameters(Vehicle())
    for beta in (-0.2, -0.03, 0.001, 0.05, 0.15, 0.3):
        fy, fx, sat_t, slope, dpk, sat = tyre_eval(beta, W0F, p, True)
        assert fy == pytest.approx(tyre.lateral_force(beta, W0F, A1, A2, A3, A4), rel=1e-14)
        assert fx == 0.0
        t = tyre.pneumatic_trail(beta, 0.03, math.radians(10))
        assert sat_t == pytest.approx(t * -fy, rel=1e-14)
        h = 1e-7
        fd = (tyre_eval(beta + h, W0F, p, True)[2] - tyre_eval(beta - h, W0F, p, True)[2]) / (2 * h)
        assert slope == pytest.approx(fd, rel=1e-5, abs=1e-6)
        w = W0F / G
        assert dpk == pytest.approx((A1 * w + A2) * w * G)
        b = tyre.lateral_coefficients(w, A1, A2, A3, A4, 1.3)[0]
        assert sat == (1.0 if abs(beta) > math.tan(math.pi / 2.6) / b else 0.0)
    assert tyre_eval(0.1, -5.0, p, True) == (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
