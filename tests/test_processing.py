"""Processing steps against closed forms and geometry."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import signal

from quakedrive.errors import ParameterError
from quakedrive.processing import (
    BandpassWarning,
    bandpass,
    bandpass_design,
    bandpass_record,
    demean,
    demean_record,
    detrend,
    integrate,
    resample,
    resample_record,
    rotate,
    rotate_record,
    scale_to_pga,
    taper,
)
from quakedrive.records import GroundMotion


def test_demean_detrend():
    t = np.arange(0, 10, 0.01)
    x = np.sin(2 * np.pi * t)  # zero mean, no trend over whole cycles
    np.testing.assert_allclose(demean(x + 3.0), x, atol=1e-12)
    np.testing.assert_allclose(detrend(x + 3.0 + 0.7 * t), detrend(x), atol=1e-12)
    line = 2.0 - 5.0 * t
    np.testing.assert_allclose(detrend(line), 0.0, atol=1e-10)


def test_taper():
    x = np.ones(1001)
    y = taper(x, 0.1)
    assert y[0] == 0.0 and y[-1] == 0.0
    np.testing.assert_allclose(y[101:900], 1.0)  # the middle 80 % is untouched
    assert y[50] == pytest.approx(0.5 * (1 - math.cos(math.pi * 50 / 100)), rel=1e-12)
    with pytest.raises(ParameterError):
        taper(x, 0.7)


@pytest.mark.parametrize("azimuth", [0.0, 30.0, 90.0, 200.0, -45.0])
def test_rotation_is_the_projection(azimuth):
    """A ground motion of unit amplitude along bearing b: along the road x = cos(b - a),
    transverse (bearing a - 90, to the left) y = cos(b - (a - 90))."""
    b = np.radians(np.array([0.0, 17.0, 90.0, 133.0, 270.0]))
    ns, ew = np.cos(b), np.sin(b)
    x, y = rotate(ns, ew, azimuth)
    a = math.radians(azimuth)
    np.testing.assert_allclose(x, np.cos(b - a), atol=1e-12)
    np.testing.assert_allclose(y, np.cos(b - (a - math.pi / 2)), atol=1e-12)


def test_rotation_by_90_swaps_axes():
    rng = np.random.default_rng(0)
    n, e = rng.standard_normal((2, 50))
    x0, y0 = rotate(n, e, 0.0)
    np.testing.assert_array_equal(x0, n)  # road north: x = N
    np.testing.assert_array_equal(y0, -e)  # +Y west = -E
    x90, y90 = rotate(n, e, 90.0)
    np.testing.assert_array_equal(x90, e)  # road east: x = E
    np.testing.assert_array_equal(y90, n)  # +Y north = N (transverse="NS")
    # turning the road by +90 deg: new x = old -y ... x(a+90) = -y(a), y(a+90) = x(a)
    xa, ya = rotate(n, e, 25.0)
    xb, yb = rotate(n, e, 115.0)
    np.testing.assert_allclose(xb, -ya, atol=1e-12)
    np.testing.assert_allclose(yb, xa, atol=1e-12)


def test_rotate_record_needs_ns_ew():
    gm = GroundMotion.from_arrays(0.01, NS=np.ones(5), UD=np.ones(5))
    with pytest.raises(ParameterError):
        rotate_record(gm, 0.0)
    with pytest.raises(ParameterError):
        rotate(np.ones(5), np.ones(5), float("nan"))


def _sine_gain_phase(y, x, f, dt, keep):
    """Amplitude ratio and phase lag [rad] of y against x at f, by least squares on a window."""
    t = np.arange(x.size) * dt
    basis = np.column_stack([np.cos(2 * np.pi * f * t), np.sin(2 * np.pi * f * t)])[keep]
    cx = np.linalg.lstsq(basis, x[keep], rcond=None)[0]
    cy = np.linalg.lstsq(basis, y[keep], rcond=None)[0]
    zx = cx[0] - 1j * cx[1]
    zy = cy[0] - 1j * cy[1]
    return abs(zy) / abs(zx), np.angle(zy / zx)


@pytest.mark.parametrize("order", [2, 4])
@pytest.mark.parametrize("zero_phase", [True, False])
def test_bandpass_corners_and_phase(order, zero_phase):
    """-3 dB at both corners of the filter as applied; zero phase at mid-band (zero-phase)."""
    dt = 0.01
    t = np.arange(0, 400.0, dt)
    keep = slice(int(100 / dt), int(300 / dt))  # away from the ends
    for f, expected in ((0.2, 1 / math.sqrt(2)), (10.0, 1 / math.sqrt(2)), (1.4, 1.0)):
        x = np.sin(2 * np.pi * f * t + 0.3)
        y = bandpass(x, dt, 0.2, 10.0, order=order, zero_phase=zero_phase)
        g, ph = _sine_gain_phase(y, x, f, dt, keep)
        assert g == pytest.approx(expected, rel=2e-3 if f != 1.4 else 1e-3)
        if zero_phase:
            assert abs(ph) < 1e-6
    # the same from the frequency response of the sections
    sos, info = bandpass_design(dt, 0.2, 10.0, order, zero_phase)
    w, h = signal.sosfreqz(sos, worN=[0.2, 10.0], fs=1 / dt)
    mag = np.abs(h) ** (2 if zero_phase else 1)
    np.testing.assert_allclose(mag, 1 / math.sqrt(2), rtol=1e-6)
    assert info["high_hz_clipped"] is False


def test_bandpass_clips_upper_corner_and_rejects_bad_band():
    dt = 0.02  # Nyquist 25 Hz
    with pytest.warns(BandpassWarning):
        sos, info = bandpass_design(dt, 0.2, 24.0)
    assert info["high_hz_clipped"] and info["high_hz"] == pytest.approx(22.5)
    gm = GroundMotion.from_arrays(dt, NS=np.random.default_rng(1).standard_normal(2000))
    with pytest.warns(BandpassWarning):
        out = bandpass_record(gm, 0.2, 30.0)
    step = out.metadata["processing"][-1]
    assert step["step"] == "bandpass" and step["high_hz"] == pytest.approx(22.5)
    assert step["high_hz_requested"] == 30.0
    with pytest.raises(ParameterError):
        bandpass(np.ones(100), 0.01, 5.0, 2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BandpassWarning)
        with pytest.raises(ParameterError):
            bandpass(np.ones(100), 0.1, 4.6, 10.0)  # 0.9 x Nyquist = 4.5 Hz < low corner
    with pytest.raises(ParameterError):
        bandpass(np.ones(100), 0.01, -1.0, 10.0)


def test_integrate_sine_gives_cosine():
    amp, f, dt = 50.0, 1.5, 0.0005
    w = 2 * np.pi * f
    t = np.arange(0, 4.0, dt)
    v, d = integrate(amp * np.sin(w * t), dt)
    # the trapezoid's error on a sine is (w dt)^2 / 12 relative = 1.9e-6 here
    tol = (w * dt) ** 2 / 12 * 1.2
    np.testing.assert_allclose(v, amp / w * (1 - np.cos(w * t)), rtol=0, atol=2 * tol * amp / w)
    np.testing.assert_allclose(
        d, amp / w * (t - np.sin(w * t) / w), rtol=0, atol=tol * amp / w * t[-1]
    )


def test_integrate_exact_for_linear():
    dt = 0.1
    t = np.arange(0, 3.0, dt)
    v, d = integrate(4.0 * t, dt)
    np.testing.assert_allclose(v, 2.0 * t**2, atol=1e-12)
    np.testing.assert_allclose(d, 4.0 * t**3 / 6, atol=1e-12)


@pytest.mark.parametrize("new_dt", [0.005, 0.02, 0.0125])
def test_resample_sine(new_dt):
    dt = 0.01
    t = np.arange(0, 20.0, dt)
    f = 1.3
    x = np.sin(2 * np.pi * f * t) * signal.windows.tukey(t.size, 0.2)
    y, dt_new = resample(x, dt, new_dt)
    assert dt_new == pytest.approx(new_dt, rel=1e-12)
    tn = np.arange(y.size) * dt_new
    ref = np.sin(2 * np.pi * f * tn) * np.interp(tn, t, signal.windows.tukey(t.size, 0.2))
    mid = (tn > 5) & (tn < 15)
    np.testing.assert_allclose(y[mid], ref[mid], atol=2e-3)


def test_resample_anti_aliasing_and_fft_path():
    dt = 0.01
    t = np.arange(0, 20.0, dt)
    x = np.sin(2 * np.pi * 40.0 * t)  # above the new Nyquist (25 Hz)
    y, _ = resample(x, dt, 0.02)
    assert np.abs(y[200:-200]).max() < 0.01  # > 40 dB down, not aliased to 10 Hz
    # an irrational ratio goes through the FFT; the interval used is returned
    y2, dt2 = resample(np.sin(2 * np.pi * 0.5 * t), dt, math.pi / 300)
    assert dt2 == pytest.approx(math.pi / 300, rel=1e-3)
    assert y2.size * dt2 == pytest.approx(t.size * dt, rel=1e-12)
    gm = GroundMotion.from_arrays(dt, NS=x, EW=x)
    out = resample_record(gm, 0.02)
    assert out.dt == pytest.approx(0.02) and out.npts == 1000
    assert out.metadata["processing"][-1]["step"] == "resample"


def test_scale_to_pga():
    rng = np.random.default_rng(4)
    a = rng.standard_normal((3, 500))
    gm = GroundMotion.from_arrays(0.01, NS=a[0], EW=a[1], UD=a[2])
    out, k = scale_to_pga(gm, 300.0, "EW")
    assert np.abs(out["EW"]).max() == pytest.approx(300.0, rel=1e-14)
    assert k == pytest.approx(300.0 / np.abs(a[1]).max())
    np.testing.assert_allclose(out["NS"], k * a[0])
    np.testing.assert_allclose(out["UD"], k * a[2])
    assert out.metadata["processing"][-1]["factor"] == k
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ParameterError):
            scale_to_pga(gm, bad, "EW")
    with pytest.raises(ParameterError):
        scale_to_pga(gm, 100.0, "H1")


def test_record_wrappers_log_steps():
    gm = GroundMotion.from_arrays(0.01, NS=np.arange(10.0) + 5)
    out = demean_record(gm)
    assert out["NS"].mean() == pytest.approx(0.0, abs=1e-12)
    assert out.metadata["processing"] == [{"step": "demean"}]
    assert "processing" not in gm.metadata  # the input is not changed


def test_bandpass_warning_points_at_the_caller():
    # every public entry point warns once, at the line of this file that called it (no lambda
    # in between: the warning's frame must be this test's own)
    dt = 0.02  # Nyquist 25 Hz: a 24 Hz corner is clipped to 22.5 Hz
    gm = GroundMotion.from_arrays(dt, NS=np.random.default_rng(2).standard_normal(500))
    match = "lowered to 0.9 x Nyquist = 22.5 Hz"
    with pytest.warns(BandpassWarning, match=match) as rec1:
        bandpass_design(dt, 0.2, 24.0)
    with pytest.warns(BandpassWarning, match=match) as rec2:
        bandpass(gm["NS"], dt, 0.2, 24.0)
    with pytest.warns(BandpassWarning, match=match) as rec3:
        bandpass_record(gm, 0.2, 24.0)
    for rec in (rec1, rec2, rec3):
        assert len(rec) == 1
        assert rec[0].filename == __file__


def test_record_wrappers_keep_component_metadata():
    # resample_record and scale_to_pga replace the arrays only: azimuth and source stay
    from quakedrive.records import Component

    rng = np.random.default_rng(5)
    comps = {
        "H1": Component("H1", rng.standard_normal(400), 23.0, "a.AT2"),
        "UD": Component("UD", rng.standard_normal(400), None, "b.AT2"),
    }
    gm = GroundMotion(dt=0.01, components=comps, sources=("a.AT2", "b.AT2"))
    for out in (resample_record(gm, 0.02), scale_to_pga(gm, 50.0, "H1")[0]):
        assert out.components["H1"].azimuth_deg == 23.0
        assert out.components["H1"].source == "a.AT2"
        assert out.components["UD"].azimuth_deg is None
        assert out.components["UD"].source == "b.AT2"
        assert out.sources == gm.sources
        assert all(c.acc.flags.c_contiguous for c in out.components.values())
