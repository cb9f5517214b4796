"""Intensity measures against JMA's worked example and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from quakedrive.errors import ParameterError
from quakedrive.intensity import (
    arias_intensity,
    cav,
    displacement,
    jma_class,
    jma_filter_gain,
    jma_intensity,
    jma_reported,
    pga,
    pgd,
    pgv,
    record_measures,
    si_value,
    si_value_max_horizontal,
    significant_duration,
    velocity,
)
from quakedrive.records import GroundMotion

G = 9.80665


def _read_jma_csv(path):
    """Small local parser of a JMA strong-motion CSV: header lines, a "NS,EW,UD" line, rows."""
    lines = path.read_bytes().decode("shift_jis", errors="replace").splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.replace(" ", "").upper() == "NS,EW,UD")
    rate = next(ln for ln in lines[:start] if "SAMPLING RATE" in ln.upper())
    hz = float(rate.split("=")[1].upper().replace("HZ", ""))
    data = np.array([[float(x) for x in ln.split(",")] for ln in lines[start + 1 :] if ln.strip()])
    return data, 1.0 / hz


def test_jma_yonago_worked_example(records_dir):
    """JMA's example: Yonago (2000 Tottori-ken Seibu) gives a = 127.85 gal and intensity 5.1."""
    data, dt = _read_jma_csv(records_dir / "03_tottori_2000" / "AA06EA01.csv")
    assert data.shape == (30000, 3) and dt == pytest.approx(0.01)
    j = jma_intensity(data[:, 0], data[:, 1], data[:, 2], dt)
    assert j.a0_cm_s2 == pytest.approx(127.85, rel=1e-3)
    assert j.reported == 5.1
    assert j.klass == "5+"
    assert j.intensity == pytest.approx(2 * math.log10(j.a0_cm_s2) + 0.94, abs=1e-12)


@pytest.mark.parametrize("f_hz", [0.3, 1.0, 2.5, 7.0])
def test_jma_quadrature_sinusoids(f_hz):
    """A cos(wt), A sin(wt) horizontally: the filtered vector sum is the constant A G(f), so
    a0 = A G(f) (the tapered ends only lower the envelope)."""
    dt, dur, amp = 0.01, 200.0, 150.0
    t = np.arange(0.0, dur, dt)
    ramp = 20.0
    env = np.clip(np.minimum(t, dur - t) / ramp, 0.0, 1.0)
    env = 0.5 - 0.5 * np.cos(np.pi * env)
    w = 2 * np.pi * f_hz
    j = jma_intensity(amp * np.cos(w * t) * env, amp * np.sin(w * t) * env, 0 * t, dt)
    # the filter gain from its definition, written out independently
    x = f_hz / 10
    hc = (
        1
        + 0.694 * x**2
        + 0.241 * x**4
        + 0.0557 * x**6
        + 0.009664 * x**8
        + 0.00134 * x**10
        + 0.000155 * x**12
    ) ** -0.5
    gain = math.sqrt(1 / f_hz) * hc * math.sqrt(1 - math.exp(-((f_hz / 0.5) ** 3)))
    assert float(jma_filter_gain(f_hz)) == pytest.approx(gain, rel=1e-12)
    assert j.a0_cm_s2 == pytest.approx(amp * gain, rel=5e-3)


def test_jma_filter_gain_shape():
    f = np.array([0.0, 1e-3, 0.5, 1.0, 10.0, 50.0])
    g = jma_filter_gain(f)
    assert g[0] == 0.0
    # low-cut: G -> (f / 0.5)^1.5 / sqrt(f) = f / 0.5^1.5 as f -> 0
    assert g[1] == pytest.approx(1e-3 / 0.5**1.5, rel=1e-3)
    assert g[3] == pytest.approx(
        (1.00694 + 2.41e-5 + 5.57e-8 + 9.664e-11) ** -0.5 * (1 - math.exp(-8)) ** 0.5
    )
    assert g[-1] < 0.01 * g[3]  # high-cut


def test_jma_scaling_is_exact():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((3, 3000)) * 50
    j1 = jma_intensity(*a, 0.01)
    j2 = jma_intensity(*(3.7 * a), 0.01)
    assert j2.intensity == pytest.approx(j1.intensity + 2 * math.log10(3.7), abs=1e-10)
    assert j2.a0_cm_s2 == pytest.approx(3.7 * j1.a0_cm_s2, rel=1e-12)


@pytest.mark.parametrize(
    "value,reported",
    [
        (5.149, 5.1),
        (5.15, 5.1),
        (4.4949, 4.4),
        (4.4951, 4.5),
        (4.495, 4.5),
        (4.494, 4.4),
        (6.4999, 6.5),
        (0.04, 0.0),
    ],
)
def test_jma_rounding(value, reported):
    assert jma_reported(value) == reported


@pytest.mark.parametrize(
    "reported,klass",
    [
        (0.4, "0"),
        (0.5, "1"),
        (1.4, "1"),
        (1.5, "2"),
        (2.5, "3"),
        (3.4, "3"),
        (3.5, "4"),
        (4.4, "4"),
        (4.5, "5-"),
        (4.9, "5-"),
        (5.0, "5+"),
        (5.4, "5+"),
        (5.5, "6-"),
        (5.9, "6-"),
        (6.0, "6+"),
        (6.4, "6+"),
        (6.5, "7"),
        (7.3, "7"),
        (-0.5, "0"),
    ],
)
def test_jma_classes(reported, klass):
    assert jma_class(reported) == klass


def test_jma_bad_input():
    with pytest.raises(ParameterError):
        jma_intensity(np.zeros(100), np.zeros(100), np.zeros(100), 0.01)
    with pytest.raises(ParameterError):
        jma_intensity(np.ones(100), np.ones(99), np.ones(100), 0.01)
    with pytest.raises(ParameterError):
        jma_intensity(np.ones(100) * np.nan, np.ones(100), np.ones(100), 0.01)


def test_peaks_of_a_sine():
    """a = A sin(wt): v = A/w (1 - cos wt), d = A/w (t - sin(wt)/w), over whole cycles."""
    amp, f, dt = 200.0, 0.5, 0.001
    t = np.arange(0.0, 4.0 + dt / 2, dt)
    w = 2 * np.pi * f
    a = amp * np.sin(w * t)
    assert pga(a) == pytest.approx(amp, rel=1e-6)
    assert pgv(a, dt) == pytest.approx(2 * amp / w, rel=1e-6)
    assert pgd(a, dt) == pytest.approx(amp / w * t[-1], rel=1e-6)


def test_integrals_exact_for_piecewise_linear():
    """A ramp a = c (t - t0) is linear: its integrals are exact, sign change included."""
    c, t0, dt = 30.0, 0.337, 0.01
    t = np.arange(0.0, 1.0 + dt / 2, dt)
    a = c * (t - t0)
    dur = t[-1]
    assert arias_intensity(a, dt) == pytest.approx(
        math.pi / (2 * G) * (c / 100) ** 2 * ((dur - t0) ** 3 + t0**3) / 3, rel=1e-12
    )
    assert cav(a, dt) == pytest.approx(c * ((dur - t0) ** 2 + t0**2) / 2, rel=1e-12)
    np.testing.assert_allclose(velocity(a, dt), c * (t**2 / 2 - t0 * t), atol=1e-12)
    np.testing.assert_allclose(displacement(a, dt), c * (t**3 / 6 - t0 * t**2 / 2), atol=1e-12)


def test_arias_cav_of_a_sine():
    amp, f, dt, cycles = 150.0, 2.0, 0.001, 10
    t = np.arange(0.0, cycles / f + dt / 2, dt)
    a = amp * np.sin(2 * np.pi * f * t)
    dur = t[-1]
    # mean square of the linear interpolant of the sampled sine (whole cycles, integer samples
    # per cycle): A^2/2 (2 + cos(w dt)) / 3 -> the sine's A^2/2 as dt -> 0
    wdt = 2 * np.pi * f * dt
    assert arias_intensity(a, dt) == pytest.approx(
        math.pi / (2 * G) * (amp / 100) ** 2 * dur / 2 * (2 + math.cos(wdt)) / 3, rel=1e-10
    )
    assert arias_intensity(a, dt) == pytest.approx(
        math.pi / (2 * G) * (amp / 100) ** 2 * dur / 2, rel=1e-4
    )
    # trapezoid of sin over a half cycle sampled at its zeros: h cot(h / 2), h = w dt
    w = 2 * np.pi * f
    assert cav(a, dt) == pytest.approx(2 * cycles * amp / w * wdt / math.tan(wdt / 2), rel=1e-10)
    assert cav(a, dt) == pytest.approx(2 * amp * dur / math.pi, rel=1e-4)


def test_significant_duration_constant_amplitude():
    dt = 0.01
    n = 2001
    dur = (n - 1) * dt
    d, t5, t95 = significant_duration(np.full(n, -42.0), dt)
    assert d == pytest.approx(0.9 * dur, rel=1e-12)
    assert t5 == pytest.approx(0.05 * dur, rel=1e-12)
    assert t95 == pytest.approx(0.95 * dur, rel=1e-12)
    # a constant-amplitude sine over whole cycles: 0.9 x duration to within a sample
    t = np.arange(n) * dt
    d2, _, _ = significant_duration(np.sin(2 * np.pi * 5 * t), dt)
    assert d2 == pytest.approx(0.9 * dur, abs=dt)
    with pytest.raises(ParameterError):
        significant_duration(np.zeros(10), dt)


def test_si_value_of_harmonic_input():
    """Long, slowly ramped harmonic input: Sv(T) is the steady-state A R r / w; its SI by
    adaptive quadrature of the closed form."""
    amp, f_in, dt, zeta = 100.0, 1.0, 0.01, 0.2
    big_w = 2 * np.pi * f_in
    ramp = 150.0
    t = np.arange(0.0, 2 * ramp + 80.0, dt)
    env = np.where(t < ramp, 0.5 - 0.5 * np.cos(np.pi * t / ramp), 1.0)
    a = amp * np.sin(big_w * t) * env
    a_eff = amp * np.sinc(big_w * dt / (2 * np.pi)) ** 2

    def sv(period):
        w = 2 * np.pi / period
        r = big_w / w
        return a_eff / math.sqrt((1 - r * r) ** 2 + (2 * zeta * r) ** 2) * r / w

    expected = integrate.quad(sv, 0.1, 2.5, limit=200)[0] / 2.4
    assert si_value(a, dt) == pytest.approx(expected, rel=2e-3)


def test_si_max_horizontal_polarised():
    """Motion polarised along bearing 35 deg: the largest SI is the SI of the motion itself."""
    rng = np.random.default_rng(5)
    x = np.convolve(rng.standard_normal(2000), np.ones(5) / 5, "same") * 100
    beta = math.radians(35.0)
    si, theta = si_value_max_horizontal(x * math.cos(beta), x * math.sin(beta), 0.01)
    assert theta == pytest.approx(35.0, abs=1.0)
    assert si == pytest.approx(si_value(x, 0.01), rel=1e-3)
    si0, _ = si_value_max_horizontal(x, np.zeros_like(x), 0.01)
    assert si0 == pytest.approx(si_value(x, 0.01), rel=1e-5)  # same up to sub-steps


def test_record_measures_keys_and_missing_components():
    rng = np.random.default_rng(2)
    a = rng.standard_normal((3, 1500)) * 30
    gm = GroundMotion.from_arrays(0.01, NS=a[0], EW=a[1], UD=a[2])
    m = record_measures(gm)
    keys = {"pga_cm_s2", "pgv_cm_s", "pgd_cm", "si_cm_s", "arias_m_s", "cav_cm_s", "d5_95_s"}
    assert set(m["components"]) == {"NS", "EW", "UD"}
    assert keys <= set(m["components"]["NS"])
    assert set(m["jma"]) == {"intensity", "reported", "class", "a0_cm_s2"}
    assert m["jma"]["a0_cm_s2"] == pytest.approx(jma_intensity(a[0], a[1], a[2], 0.01).a0_cm_s2)
    assert m["si_cm_s"] >= max(m["components"][c]["si_cm_s"] for c in ("NS", "EW")) * (1 - 1e-3)
    m2 = record_measures(GroundMotion.from_arrays(0.01, NS=a[0], EW=a[1]))
    assert m2["jma"] is None and "three components" in m2["jma_reason"]


def test_all_zero_record_is_valid_data():
    """QA: ``info`` on an all-zero record failed with "the record is identically zero"."""
    z = np.zeros(1000)
    m = record_measures(GroundMotion.from_arrays(0.01, NS=z, EW=z, UD=z))
    for c in ("NS", "EW", "UD"):
        comp = m["components"][c]
        for key in ("pga_cm_s2", "pgv_cm_s", "pgd_cm", "si_cm_s", "arias_m_s", "cav_cm_s"):
            assert comp[key] == 0.0, (c, key)
        assert comp["d5_95_s"] is None
    assert m["jma"] is None and "zero" in m["jma_reason"]
    assert m["si_cm_s"] == 0.0


def test_info_on_an_all_zero_record_json_has_no_nan(tmp_path, capsys):
    import json

    from quakedrive.cli import main

    f = tmp_path / "zero.txt"
    np.savetxt(f, np.zeros((500, 3)), fmt="%.1f")
    argv = ["info", str(f), "--format", "text", "--columns", "NS,EW,UD", "--units", "cm/s2"]
    rc = main([*argv, "--dt", "0.01", "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "NaN" not in cap.out and "Infinity" not in cap.out
    doc = json.loads(cap.out)
    assert doc["jma"] is None and "zero" in doc["jma_reason"]
    assert doc["components"]["NS"]["pga_cm_s2"] == 0.0


def test_jma_intensity_refuses_a_record_shorter_than_0_3_s():
    """The 0.3 s of the definition must lie within the record, not in the zero padding."""
    rng = np.random.default_rng(3)
    a = 100.0 * rng.standard_normal((3, 20))  # 0.2 s at 100 Hz
    with pytest.raises(ParameterError, match="needs >= 0.3 s"):
        jma_intensity(a[0], a[1], a[2], 0.01)
    b = 100.0 * rng.standard_normal((3, 30))  # exactly 0.3 s: accepted
    assert jma_intensity(b[0], b[1], b[2], 0.01).a0_cm_s2 > 0
