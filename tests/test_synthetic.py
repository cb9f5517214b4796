"""Synthetic strong motions (quakedrive.synthetic): reproducible, and of the character claimed."""

from __future__ import annotations

import numpy as np
import pytest

from quakedrive.errors import ParameterError
from quakedrive.synthetic import (
    PRESETS,
    SUITE,
    envelope,
    kanai_tajimi_clough_penzien,
    mp_pulse,
    synthetic_motion,
    synthetic_suite,
)


def _velocity(a, dt):
    return np.concatenate(([0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * dt)))


def _predominant_period(a, dt, smooth_hz=0.2):
    """Period [s] of the peak of the Fourier amplitude spectrum smoothed over ``smooth_hz``."""
    f = np.fft.rfftfreq(a.size, dt)
    amp = np.abs(np.fft.rfft(a))
    k = max(1, int(smooth_hz / f[1]))
    amp = np.convolve(amp, np.ones(k) / k, mode="same")
    m = f > 0.1
    return 1.0 / f[m][np.argmax(amp[m])]


@pytest.fixture(scope="module")
def suite():
    return synthetic_suite(seed=7)


def test_reproducible_with_a_seed(suite):
    again = synthetic_suite(seed=7)
    other = synthetic_suite(seed=8)
    for (n1, g1, _), (n2, g2, _), (_, g3, _) in zip(suite, again, other, strict=True):
        assert n1 == n2
        for c in ("NS", "EW", "UD"):
            np.testing.assert_array_equal(g1[c], g2[c])
            assert not np.allclose(g1[c], g3[c])


def test_suite_shape_and_metadata(suite):
    assert [n for n, _, _ in suite] == list(SUITE)
    for name, gm, opts in suite:
        assert gm.dt == 0.01
        assert gm.names == ("NS", "EW", "UD")
        assert gm.metadata["synthetic"] is True
        assert "Kanai-Tajimi" in gm.metadata["model"]
        assert opts["transverse"] in ("NS", "EW")
        for c in ("NS", "EW", "UD"):
            assert np.max(np.abs(gm[c])) == pytest.approx(PRESETS[name]["pga_cm_s2"][c])
        # the transverse component is the strong horizontal one (as in the paper's Fig. 10)
        other = "EW" if opts["transverse"] == "NS" else "NS"
        assert np.max(np.abs(gm[opts["transverse"]])) > np.max(np.abs(gm[other]))
    assert dict((n, o["fig12_pga"]) for n, _, o in suite)["sct-like"] == 300.0


def test_sct_like_predominant_period_is_about_2_s(suite):
    gm = dict((n, g) for n, g, _ in suite)["sct-like"]
    assert 1.7 <= _predominant_period(gm["EW"], gm.dt) <= 2.3
    assert 1.7 <= _predominant_period(gm["NS"], gm.dt) <= 2.3
    assert gm.duration >= 100.0


def test_tottori_like_is_short_period_and_shortest(suite):
    periods = {n: _predominant_period(g[o["transverse"]], g.dt) for n, g, o in suite}
    assert periods["tottori-like"] < 0.3
    assert periods["tottori-like"] == min(periods.values())
    assert periods["sct-like"] == max(periods.values())


def test_kobe_like_velocity_has_the_pulse():
    p = PRESETS["kobe-like"]["pulse"]
    half = p["gamma"] * p["tp_s"] / 2.0
    for seed in range(4):
        gm = synthetic_motion("kobe-like", seed=seed)
        bg = synthetic_motion("kobe-like", seed=seed, with_pulse=False)
        v = _velocity(gm["NS"], gm.dt)
        v0 = _velocity(bg["NS"], bg.dt)
        t_pgv = np.argmax(np.abs(v)) * gm.dt
        assert p["t0_s"] - half <= t_pgv <= p["t0_s"] + half  # the peak velocity is the pulse
        assert np.max(np.abs(v)) > 1.15 * np.max(np.abs(v0))  # at equal PGA
        # PGV/PGA of a near-fault pulse record (JMA Kobe: 81 cm/s / 818 cm/s2 ~ 0.1 s)
        assert np.max(np.abs(v)) / np.max(np.abs(gm["NS"])) > 0.08


def test_final_velocity_and_mean_velocity_are_zero(suite):
    for _, gm, _ in suite:
        for c in gm.names:
            v = _velocity(gm[c], gm.dt)
            pgv = np.max(np.abs(v))
            assert np.all(np.isfinite(v))
            assert abs(v[-1]) < 1e-9 * pgv
            d = _velocity(v, gm.dt)  # displacement
            assert abs(d[-1]) < 1e-9 * np.max(np.abs(d))
            assert abs(np.mean(v)) < 1e-3 * pgv


def test_duration_scale_shortens():
    gm = synthetic_motion("sct-like", duration_scale=0.25)
    assert gm.duration == pytest.approx(30.0)
    with pytest.raises(ParameterError, match="duration_scale"):
        synthetic_motion("sct-like", duration_scale=0.0)
    with pytest.raises(ParameterError, match="unknown synthetic motion"):
        synthetic_motion("loma-prieta-like")


def test_envelopes_closed_form():
    t = np.linspace(0, 20, 2001)
    sh = envelope(t, {"type": "saragoni-hart", "t_peak_s": 5.0, "b": 2.0})
    assert t[np.argmax(sh)] == pytest.approx(5.0)
    assert sh.max() == pytest.approx(1.0)
    assert sh[1000] == pytest.approx(2.0**2 * np.exp(2.0 * (1 - 2.0)))  # t = 10 s: x = 2
    jn = envelope(t, {"type": "jennings", "t1_s": 2.0, "t2_s": 8.0, "c_per_s": 0.5})
    assert jn[50] == pytest.approx((0.5 / 2.0) ** 2)  # t = 0.5 s
    assert np.all(jn[(t >= 2) & (t <= 8)] == 1.0)
    assert jn[1500] == pytest.approx(np.exp(-0.5 * 7.0))
    with pytest.raises(ParameterError):
        envelope(t, {"type": "boxcar"})


def test_kanai_tajimi_at_ground_frequency():
    # |H_KT(wg)|^2 = (1 + 4 zg^2)/(4 zg^2); Clough-Penzien -> 1 far above wf, -> 0 at 0
    zg = 0.3
    h = kanai_tajimi_clough_penzien(np.array([2.0]), 2.0, zg, 0.001, 0.6)
    assert abs(h[0]) ** 2 == pytest.approx((1 + 4 * zg**2) / (4 * zg**2), rel=1e-6)
    assert abs(kanai_tajimi_clough_penzien(np.array([0.0]), 2.0, zg, 0.2, 0.6)[0]) == 0.0


def test_mp_pulse_acceleration_is_its_velocity_derivative():
    t = np.linspace(0, 10, 100001)
    v, a = mp_pulse(t, 80.0, 1.0, 2.0, 0.3, 5.0)
    np.testing.assert_allclose(np.gradient(v, t), a, atol=1e-3 * np.abs(a).max())
    assert v[0] == 0.0 and v[-1] == 0.0
    assert np.max(np.abs(v)) <= 80.0 + 1e-9
    assert v[50000] == pytest.approx(80.0 * np.cos(0.3))  # at t0: A cos(nu)
