"""quakedrive.iir: the Butterworth sections and the forward-backward filter without
scipy.signal, held to scipy.signal (an independent implementation) bit for bit and to the
closed-form gain of a bilinear Butterworth filter."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from quakedrive import iir


@pytest.mark.parametrize("order", range(1, 13))
def test_sections_are_scipys_bit_for_bit(order):
    for fs in (50.0, 100.0, 200.0):
        for f in (0.05, 0.17913653322421466, 0.2, 1.0, 10.0, 11.07716599059181, 0.4 * fs):
            for hp in (False, True):
                ref = signal.butter(
                    order, f, btype="highpass" if hp else "lowpass", fs=fs, output="sos"
                )
                got = iir.butter_sos(order, f, fs, highpass=hp)
                assert got.shape == ref.shape == ((order + 1) // 2, 6)
                assert np.array_equal(got, ref), (order, fs, f, hp)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 7, 12])
def test_gain_is_the_closed_form_of_a_bilinear_butterworth(order):
    """|H|^2 = 1 / (1 + (tan(w/2) / tan(wc/2))^(2n)) (low-pass; the ratio inverted for the
    high-pass): the analog Butterworth response through the bilinear transform."""
    fs, fc = 100.0, 7.3
    f = np.linspace(0.05, 49.0, 300)
    z = np.exp(1j * 2 * np.pi * f / fs)
    ratio = np.tan(np.pi * f / fs) / np.tan(np.pi * fc / fs)
    closed_form = {False: 1 / (1 + ratio ** (2 * order)), True: 1 / (1 + ratio ** (-2 * order))}
    for hp, expected in closed_form.items():
        sos = iir.butter_sos(order, fc, fs, highpass=hp)
        h = np.ones_like(z)
        for b0, b1, b2, a0, a1, a2 in sos:
            h *= (b0 + b1 / z + b2 / z**2) / (a0 + a1 / z + a2 / z**2)
        np.testing.assert_allclose(np.abs(h) ** 2, expected, rtol=1e-9, atol=1e-13)


def _band(n: int) -> np.ndarray:
    return np.vstack(
        [
            signal.butter(n, 0.13, btype="highpass", fs=100.0, output="sos"),
            signal.butter(n, 12.0, btype="lowpass", fs=100.0, output="sos"),
        ]
    )


@pytest.mark.parametrize("order", [1, 2, 3, 4, 8])
def test_forward_backward_filter_is_scipys_bit_for_bit(order):
    sos = _band(order)
    rng = np.random.default_rng(order)
    for length in (2, 3, 10, 26, 27, 28, 100, 6000):
        x = rng.normal(0.0, 100.0, length)
        for padlen in (None, 0, 1, min(27, length - 1), length - 1):
            try:
                ref = signal.sosfiltfilt(sos, x, padlen=padlen)
            except ValueError as err:  # x not longer than the pad: the same refusal
                with pytest.raises(ValueError, match="greater than padlen"):
                    iir.sosfiltfilt(sos, x, padlen=padlen)
                assert "greater than padlen" in str(err)
                continue
            assert np.array_equal(iir.sosfiltfilt(sos, x, padlen=padlen), ref)
        assert np.array_equal(iir.sosfilt(sos, x), signal.sosfilt(sos, x))
        zi = rng.normal(0.0, 1.0, (sos.shape[0], 2))
        y, zf = iir.sosfilt(sos, x, zi)
        y_ref, zf_ref = signal.sosfilt(sos, x, zi=zi)
        assert np.array_equal(y, y_ref) and np.array_equal(zf, zf_ref)
    assert np.array_equal(iir.sosfilt_zi(sos), signal.sosfilt_zi(sos))


def test_steady_state_start_passes_a_constant_through_unchanged():
    """A constant input to a low-pass started in its steady state stays that constant (DC
    gain 1); the forward-backward filter of a constant under a high-pass is ~0."""
    lp = iir.butter_sos(4, 5.0, 100.0, highpass=False)
    y, _ = iir.sosfilt(lp, np.full(200, 3.0), iir.sosfilt_zi(lp) * 3.0)
    np.testing.assert_allclose(y, 3.0, rtol=1e-12)
    hp = iir.butter_sos(4, 0.5, 100.0, highpass=True)
    assert np.max(np.abs(iir.sosfiltfilt(hp, np.full(500, 3.0)))) < 1e-9


def test_bad_input_is_refused_with_what_was_expected():
    sos = _band(2)
    with pytest.raises(ValueError, match=r"inside \(0, 50.0\) Hz"):
        iir.butter_sos(4, 50.0, 100.0, highpass=False)
    with pytest.raises(ValueError, match="inside"):
        iir.butter_sos(4, 0.0, 100.0, highpass=True)
    with pytest.raises(ValueError, match="inside"):
        iir.butter_sos(4, float("nan"), 100.0, highpass=True)
    with pytest.raises(ValueError, match="order must be >= 1"):
        iir.butter_sos(0, 1.0, 100.0, highpass=True)
    with pytest.raises(ValueError, match=r"shape \(n_sections, 6\)"):
        iir.sosfiltfilt(sos[:, :5], np.zeros(100))
    bad = sos.copy()
    bad[0, 3] = 2.0
    with pytest.raises(ValueError, match="all ones"):
        iir.sosfilt(bad, np.zeros(10))
    with pytest.raises(ValueError, match="1-D"):
        iir.sosfiltfilt(sos, np.zeros((2, 100)))
