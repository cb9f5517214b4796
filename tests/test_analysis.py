"""Closed forms of analysis.py against independent computations, and the simulator against them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from quakedrive.analysis import (
    axle_cornering_stiffness,
    bicycle_frequency_response,
    bicycle_low_frequency_ratio,
    bicycle_state_space,
    fit_harmonic,
    harmonic_input,
    peak_frequency,
    phase_delay_deg,
    vertical_transfer,
)
from quakedrive.errors import ParameterError
from quakedrive.reference import TABLE_I, lateral_mf, reference_parameters, static_loads

G = 9.80665


def _eq7_relative_state_space():
    """Eq. (7) as written (relative coordinates), state (ζ1, ζ1', ζ2, ζ2'), input z̈, out ζ2."""
    m1, m2, k1, k2, c1, c2 = (TABLE_I[k] for k in ("m1", "m2", "k1", "k2", "c1", "c2"))
    a = np.array(
        [
            [0, 1, 0, 0],
            [-(k1 + k2) / m1, -(c1 + c2) / m1, k2 / m1, c2 / m1],
            [0, 0, 0, 1],
            [k2 / m2, c2 / m2, -k2 / m2, -c2 / m2],
        ]
    )
    b = np.array([[0.0], [-1.0], [0.0], [-1.0]])
    c = np.array([[0.0, 0.0, 1.0, 0.0]])
    return a, b, c


def _freqresp(ss, w):
    """C (iw I - A)^-1 B at each w (direct solve, no transfer-function conversion)."""
    a, b, c = ss
    eye = np.eye(a.shape[0])
    return w, np.array([(c @ np.linalg.solve(1j * wk * eye - a, b))[0, 0] for wk in w])


def test_vertical_transfer_matches_the_relative_state_space_of_eq7():
    f = np.geomspace(0.05, 50.0, 300)
    w = 2 * np.pi * f
    _, g = _freqresp(_eq7_relative_state_space(), w)  # zeta2 / zdd_in
    # z2 = zeta2 + z_in and zdd_in = -w^2 z_in  ->  z2 / z_in = 1 - w^2 G
    expected = 1.0 - w**2 * g
    np.testing.assert_allclose(vertical_transfer("compact", f), expected, rtol=1e-9)


def test_vertical_transfer_limits_and_peak_near_1_2_hz():
    h = vertical_transfer("compact", [1e-4, 200.0])
    assert abs(h[0]) == pytest.approx(1.0, abs=1e-6)  # rigid at low frequency
    assert abs(h[1]) < 1e-3  # isolated at high frequency
    fpk = peak_frequency("compact")
    assert 1.0 <= fpk <= 1.4  # the paper's Fig. 4: about 1.2 Hz
    # the undamped body mode of the two springs in series is close by
    k = TABLE_I["k1"] * TABLE_I["k2"] / (TABLE_I["k1"] + TABLE_I["k2"])
    assert fpk == pytest.approx(math.sqrt(k / TABLE_I["m2"]) / (2 * math.pi), rel=0.05)
    fine = np.linspace(0.9, 1.5, 6001)
    _, g = _freqresp(_eq7_relative_state_space(), 2 * np.pi * fine)
    assert fpk == pytest.approx(fine[np.argmax(np.abs(1 - (2 * np.pi * fine) ** 2 * g))], abs=2e-4)


def test_peak_is_the_zero_of_the_analytic_slope_and_agrees_with_a_bounded_search():
    """The slope of |H|^2 (analytic) against a central difference of |H|^2, and the peak
    against scipy's bounded Brent search (an independent optimiser, xatol 1e-12) and the
    largest |H| at its neighbours."""
    from scipy.optimize import minimize_scalar

    from quakedrive.analysis import _vehicle, _vertical_slope

    for name in ("compact", "sedan", "bus", {"m2": 1500.0, "a3": 7000.0}):
        veh = _vehicle(name)
        for f in (0.3, 1.0, 1.2, 3.0, 12.0):
            w, dw = 2 * np.pi * f, 1e-5 * 2 * np.pi * f
            fd = (abs(vertical_transfer(veh, [f * (1 + 1e-5)])[0]) ** 2
                  - abs(vertical_transfer(veh, [f * (1 - 1e-5)])[0]) ** 2) / (2 * dw)  # fmt: skip
            assert _vertical_slope(veh, w) == pytest.approx(fd, rel=1e-6, abs=1e-12)
        fpk = peak_frequency(name)
        ref = minimize_scalar(
            lambda f, v=veh: -abs(vertical_transfer(v, [f])[0]),
            bounds=(0.5 * fpk, 2.0 * fpk), method="bounded", options={"xatol": 1e-12},
        ).x  # fmt: skip
        assert fpk == pytest.approx(ref, rel=1e-7)
        h = np.abs(vertical_transfer(veh, [fpk * (1 - 1e-6), fpk, fpk * (1 + 1e-6)]))
        assert h[1] >= h[0] and h[1] >= h[2]
    # a range that leaves the peak out: the end nearest to it
    assert peak_frequency("compact", 2.0, 30.0) == pytest.approx(2.0)
    assert peak_frequency("compact", 0.1, 0.5) == pytest.approx(0.5)


def test_front_cornering_stiffness_includes_the_steering_compliance():
    # solve the front-axle loop of eq. (17) with the full Magic Formula at a tiny slip angle:
    # beta_t = beta_kin - delta, delta = 2 t(beta_t) Y(beta_t) / Kst
    p = reference_parameters()
    w0f, w0r = static_loads(p)
    beta_kin = 1e-6
    delta = 0.0
    for _ in range(200):
        bt = beta_kin - delta
        y = lateral_mf(bt, w0f, p)[0]
        delta = 2 * p["trail_t0"] * (1 - abs(bt) / p["trail_beta0"]) * y / p["k_st"]
    axle_force = 2 * lateral_mf(beta_kin - delta, w0f, p)[0]
    cf, cr = axle_cornering_stiffness("compact")
    assert cf == pytest.approx(axle_force / beta_kin, rel=1e-5)
    assert cr == pytest.approx(2 * lateral_mf(beta_kin, w0r, p)[0] / beta_kin, rel=1e-5)
    assert 2 * 54.0e3 / cf == pytest.approx(1.07, abs=0.01)  # the loop gain of MODEL.md


def test_low_frequency_ratio_closed_form_and_the_bicycle_limit():
    r100 = bicycle_low_frequency_ratio("compact", 100.0)
    r120 = bicycle_low_frequency_ratio("compact", 120.0)
    assert r100 == pytest.approx(0.7, abs=0.05)  # MODEL.md: about 0.7 (understeer)
    assert r120 < r100 < 1.0
    # the quasi-static algebra equals the state-space model at zero frequency
    for speed, r in ((100.0, r100), (120.0, r120)):
        a, b, c, d = bicycle_state_space("compact", speed)
        dc = (-(c @ np.linalg.solve(a, b)) + d)[0, 0]
        assert dc == pytest.approx(r, rel=1e-12)
        h = bicycle_frequency_response("compact", speed, [1e-5])[0]
        assert abs(h) == pytest.approx(r, rel=1e-8)
    # a neutral-steer car (Cf lf = Cr lr) has ratio 1 at any speed
    cf, cr = axle_cornering_stiffness("compact")
    assert cf * TABLE_I["lf"] != pytest.approx(cr * TABLE_I["lr"], rel=0.01)


@pytest.mark.filterwarnings("ignore::scipy.signal.BadCoefficients")
def test_bicycle_frequency_response_against_scipy_and_high_frequency_limit():
    f = np.array([0.1, 0.3, 1.0, 3.0, 10.0])
    a, b, c, d = bicycle_state_space("compact", 100.0)
    _, h = signal.freqresp(signal.StateSpace(a, b, c, d), w=2 * np.pi * f)
    np.testing.assert_allclose(bicycle_frequency_response("compact", 100.0, f), h, rtol=1e-10)
    # at high frequency the car stays put: v = -yddot/(i w), a_TR = -(Cf+Cr) v/(m u)
    cf, cr = axle_cornering_stiffness("compact")
    u = 100 / 3.6
    fh = 200.0
    hh = bicycle_frequency_response("compact", 100.0, [fh])[0]
    assert hh == pytest.approx((cf + cr) / (TABLE_I["m2"] * u) / (2j * np.pi * fh), rel=0.01)
    assert phase_delay_deg(bicycle_frequency_response("compact", 100.0, [0.01, 1, 200]))[
        -1
    ] == pytest.approx(90.0, abs=1.0)


def test_fit_harmonic_recovers_a_known_sinusoid():
    f = 0.7
    dt, acc, n_fit = harmonic_input(f, 40.0)
    t = np.arange(acc.size) * dt
    sl = slice(acc.size - n_fit, None)
    x = 3.0 * np.sin(2 * np.pi * f * t - 0.4) + 0.2
    amp, ph = fit_harmonic(t[sl], x[sl], f)
    assert amp == pytest.approx(3.0, rel=1e-10) and ph == pytest.approx(-0.4, abs=1e-10)
    amp_in, ph_in = fit_harmonic(t[sl], acc[sl], f)
    assert amp_in == pytest.approx(40.0, rel=1e-10) and ph_in == pytest.approx(0.0, abs=1e-10)
    assert np.all(acc[:10] < 40.0 * 0.01 + 1e-12)  # ramped in
    # the window is whole cycles
    assert ((n_fit - 1) * dt * f) == pytest.approx(round((n_fit - 1) * dt * f), abs=1e-9)


@pytest.mark.parametrize("bad", [[0.0], [-1.0], [float("nan")], [], "x"])
def test_bad_frequencies_are_parameter_errors(bad):
    with pytest.raises(ParameterError):
        vertical_transfer("compact", bad)


def test_bad_speed_is_a_parameter_error():
    with pytest.raises(ParameterError, match="speed_kmh"):
        bicycle_low_frequency_ratio("compact", -5.0)


# ------------------------------------------------------------------------------------------
# the compiled simulator against the closed forms
# ------------------------------------------------------------------------------------------
def test_simulator_fig9_follows_the_linear_bicycle_model_at_small_amplitude():
    from quakedrive.analysis import harmonic_response

    f = np.array([0.1, 0.2, 0.5, 1.0, 2.0, 5.0])
    df = harmonic_response("compact", 100.0, f, amplitude_cm_s2=5.0)
    assert list(df.columns[:3]) == ["frequency_hz", "amplitude_ratio", "phase_delay_deg"]
    assert (df["status"] == "ok").all()
    h = bicycle_frequency_response("compact", 100.0, f)
    np.testing.assert_allclose(df["amplitude_ratio"], np.abs(h), rtol=0.005)
    np.testing.assert_allclose(df["phase_delay_deg"], phase_delay_deg(h), atol=0.5)
    # the paper's Fig. 9: the ratio falls and the phase delay grows with frequency
    assert np.all(np.diff(df["amplitude_ratio"]) < 0)
    assert np.all(np.diff(df["phase_delay_deg"]) > 0)


@pytest.mark.parametrize("speed", [100.0, 120.0])
def test_simulator_low_frequency_ratio_equals_the_closed_form(speed):
    from quakedrive.analysis import harmonic_response

    df = harmonic_response("compact", speed, [0.05], amplitude_cm_s2=10.0)
    ratio = float(df["amplitude_ratio"].iloc[0])
    assert ratio == pytest.approx(bicycle_low_frequency_ratio("compact", speed), rel=0.01)


def test_simulator_vertical_response_matches_eq7():
    from quakedrive.simulation import RoadMotion, simulate

    for f in (0.8, 1.2, 3.0):
        dt, zdd, n_fit = harmonic_input(f, 100.0, settle_s=6.0)
        zeros = np.zeros_like(zdd)
        res = simulate(RoadMotion(dt=dt, x=zeros, y=zeros.copy(), z=zdd), "compact", 100.0)
        for k in ("v", "r", "Y"):
            assert np.all(getattr(res, k) == 0.0), k
        sl = slice(zdd.size - n_fit, zdd.size)
        t = res.t[sl]
        amp_in, ph_in = fit_harmonic(t, zdd[sl] / 100.0, f)
        amp, ph = fit_harmonic(t, res.zeta2[sl], f)
        w = 2 * np.pi * f
        g = (vertical_transfer("compact", [f])[0] - 1.0) * (-1.0 / w**2)  # zeta2 / zdd
        assert amp / amp_in == pytest.approx(abs(g), rel=0.002)
        assert ph - ph_in == pytest.approx(np.angle(g), abs=0.005)


def test_harmonic_response_rejects_bad_input():
    from quakedrive.analysis import harmonic_response

    with pytest.raises(ParameterError, match="freqs_hz"):
        harmonic_response("compact", 100.0, [0.5, -1.0])
    with pytest.raises(ParameterError, match="speed_kmh"):
        harmonic_response("compact", -100.0, [0.5])
    with pytest.raises(ParameterError, match="amplitude"):
        harmonic_response("compact", 100.0, [0.5], amplitude_cm_s2=0.0)


@pytest.mark.parametrize("freq", [1e-6, 0.000999, 100.01, 1e6, 0.0, float("nan")])
def test_harmonic_frequency_outside_0_001_to_100_hz_is_refused(freq):
    """QA: 1e-6 Hz asked for ~5e8 samples (>= 10 s + 5 s of >= 100 samples per cycle)."""
    from quakedrive.analysis import harmonic_input, harmonic_response

    with pytest.raises(ParameterError, match="freq_hz"):
        harmonic_input(freq)
    with pytest.raises(ParameterError, match="freqs_hz"):
        harmonic_response("compact", 100.0, [1.0, freq])


def test_harmonic_input_at_the_frequency_limits():
    from quakedrive.analysis import harmonic_input

    for f in (1e-3, 100.0):
        dt, acc, n_fit = harmonic_input(f)
        period = 1.0 / f
        # an integer number of samples per cycle, >= 100, dt <= 0.01 s
        n_per = round(period / dt)
        assert abs(n_per * dt - period) < 1e-9 * period and n_per >= 100 and dt <= 0.01
        assert acc.size < 2_000_000 and 0 < n_fit < acc.size
