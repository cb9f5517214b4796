"""Butterworth second-order sections and the forward-backward filter, without ``scipy.signal``.

Importing ``scipy.signal`` costs ~1 s (scipy 1.17 parses ~800 docstrings at import to add
array-API notes to them): a fifth of a warm ``quakedrive paper`` run, which needs two
functions of it.  This module computes the same thing with NumPy and one compiled loop:

- :func:`butter_sos` is ``scipy.signal.butter(n, f, btype, fs=fs, output="sos")`` for a
  low- or high-pass: the analog prototype's poles ``-exp(i pi m / 2n)``,
  ``m = -n+1, -n+3, ..., n-1`` (Butterworth), moved to the pre-warped corner
  ``4 tan(pi Wn / 2)`` (``Wn = f / (fs/2)``), mapped by the bilinear transform
  ``z = (4 + s) / (4 - s)``, and paired into sections with zeros nearest to the poles, the
  pole closest to the unit circle last (scipy's ``zpk2sos``, ``pairing="nearest"``);
- :func:`sosfiltfilt` is ``scipy.signal.sosfiltfilt(sos, x, padlen=padlen)``: an odd
  extension of ``padlen`` samples at each end, each section started in its step-response
  steady state times the first sample (``sosfilt_zi``), the sections run forward, then
  backward over the reversed output;
- :func:`sosfilt` is ``scipy.signal.sosfilt``: direct form II transposed, section by
  section, sample by sample.

Each step is written as scipy 1.17 writes it (the same NumPy operations in the same order;
scipy is BSD-3-licensed), so the coefficients and the filtered records are the same bit
for bit: ``tests/test_iir.py`` holds them to ``scipy.signal`` exactly, for orders 1-12,
corners across the band and the lengths around the pad, with scipy as the independent
implementation.  References: S. Butterworth (1930), "On the theory of filter amplifiers",
*Experimental Wireless* 7; F. Gustafsson (1996), "Determining the initial states in
forward-backward filtering", *IEEE Trans. Signal Processing* 44(4), 988-992.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["butter_sos", "default_padlen", "sosfilt", "sosfiltfilt", "sosfilt_zi"]


# ---------------------------------------------------------------------------------------------
# design
# ---------------------------------------------------------------------------------------------
def butter_sos(order: int, corner_hz: float, fs_hz: float, highpass: bool) -> np.ndarray:
    """Second-order sections (rows ``b0 b1 b2 1 a1 a2``) of a digital Butterworth filter.

    Parameters
    ----------
    order : int
        Filter order n (>= 1); ``(n + 1) // 2`` sections.
    corner_hz : float
        -3 dB corner [Hz], 0 < corner < fs/2.
    fs_hz : float
        Sampling rate [Hz].
    highpass : bool
        High-pass (zeros at z = 1) or low-pass (zeros at z = -1).

    Raises
    ------
    ValueError
        If the corner is not inside (0, fs/2) (as ``scipy.signal.butter`` does).
    """
    n = int(order)
    if n < 1:
        raise ValueError(f"filter order must be >= 1, got {order!r}")
    fs_user = float(fs_hz)
    wn = np.asarray(corner_hz, dtype=np.float64) / (fs_user / 2)  # normalised: Nyquist = 1
    if not 0 < wn < 1:  # NaN too
        raise ValueError(f"corner {corner_hz} Hz must be inside (0, {fs_user / 2}) Hz")
    # analog prototype (buttap): no zeros, poles on the unit circle, gain 1
    z = np.asarray([], dtype=np.float64)
    m = np.arange(-n + 1, n, 2, dtype=np.float64)
    p = -np.exp(1j * np.pi * m / (2 * n))  # the middle value of m is 0: an exactly real pole
    k = 1.0
    fs = 2.0
    warped = float(2 * fs * np.tan(np.pi * wn / fs))  # bilinear pre-warp of the corner
    degree = p.shape[0] - z.shape[0]
    if highpass:  # lp2hp_zpk: s -> wo / s
        k = k * np.real(np.prod(-z) / np.prod(-p))  # the gain change of the inversion
        z = np.concatenate((warped / z, np.zeros(degree)))  # zeros at infinity -> at 0
        p = warped / p
    else:  # lp2lp_zpk: s -> s / wo
        z = warped * z
        p = warped * p
        k = k * warped**degree
    # bilinear_zpk: s = 2 fs (z - 1) / (z + 1); zeros at infinity go to Nyquist (z = -1)
    degree = p.shape[0] - z.shape[0]
    fs2 = 2.0 * fs
    z_z = np.concatenate(((fs2 + z) / (fs2 - z), -np.ones(degree)))
    p_z = (fs2 + p) / (fs2 - p)
    k_z = k * np.real(np.prod(fs2 - z) / np.prod(fs2 - p))
    return _zpk2sos(z_z, p_z, k_z)


def _cplxreal(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One of each complex-conjugate pair (averaged, sorted by real part) and the real values
    (sorted): scipy.signal's ``_cplxreal`` with its default tolerance, 100 eps."""
    z = np.atleast_1d(z)
    if z.size == 0:
        return z, z
    tol = 100 * np.finfo((1.0 * z).dtype).eps
    z = z[np.lexsort((abs(z.imag), z.real))]
    real_indices = abs(z.imag) <= tol * abs(z)
    zr = z[real_indices].real
    if len(zr) == len(z):
        return np.array([]), zr
    z = z[~real_indices]
    zp = z[z.imag > 0]
    zn = z[z.imag < 0]
    if len(zp) != len(zn):
        raise ValueError("a complex value has no matching conjugate")
    same_real = np.diff(zp.real) <= tol * abs(zp[:-1])
    diffs = np.diff(np.concatenate(([0], same_real, [0])))
    run_starts = np.nonzero(diffs > 0)[0]
    run_stops = np.nonzero(diffs < 0)[0]
    for i in range(len(run_starts)):  # runs of one real part: sorted by |imag|
        start, stop = run_starts[i], run_stops[i] + 1
        for chunk in (zp[start:stop], zn[start:stop]):
            chunk[...] = chunk[np.lexsort([abs(chunk.imag)])]
    if any(abs(zp - zn.conj()) > tol * abs(zn)):
        raise ValueError("a complex value has no matching conjugate")
    return (zp + zn.conj()) / 2, zr


def _poly(roots) -> np.ndarray:
    """Coefficients of ``prod (x - r)``, highest power first; real when the roots are real
    or come in conjugate pairs (scipy's ``_polyutils.poly``: repeated ``np.convolve``)."""
    seq = np.atleast_1d(np.asarray(roots))
    if seq.shape[0] == 0:
        return np.atleast_1d(np.asarray(1.0, dtype=np.real(seq).dtype))
    a = np.ones((1,), dtype=seq.dtype)
    one = np.ones_like(seq[0])
    for zero in seq:
        a = np.convolve(a, np.stack((one, -zero)), mode="full")
    if np.iscomplexobj(a):
        r = np.asarray(seq, dtype=np.complex128)
        if np.all(np.sort(np.imag(r)) == np.sort(np.imag(np.conj(r)))):
            a = np.array(np.real(a), copy=True)
    return a


def _section(z: list, p: list) -> np.ndarray:
    """One section ``b0 b1 b2 a0 a1 a2`` of unit gain from its zeros and poles (scipy's
    ``_single_zpksos``: coefficients right-aligned)."""
    sos = np.zeros(6)
    zz, pp = np.asarray(z), np.asarray(p)
    k = np.atleast_1d(np.asarray(1, dtype=np.result_type(np.real(zz), np.real(pp), 1)))
    b = np.multiply(k, _poly(zz))
    a = _poly(pp)
    sos[3 - len(b) : 3] = b
    sos[6 - len(a) : 6] = a
    return sos


def _nearest(fro: np.ndarray, to, which: str) -> int:
    """Index in ``fro`` of the value nearest to ``to`` among the real, the complex or any."""
    order = np.argsort(np.abs(fro - to))
    if which == "any":
        return int(order[0])
    mask = np.isreal(fro[order])
    if which == "complex":
        mask = ~mask
    return int(order[np.nonzero(mask)[0][0]])


def _zpk2sos(z: np.ndarray, p: np.ndarray, k) -> np.ndarray:
    """Sections of a digital filter from its zeros, poles and gain: scipy's ``zpk2sos`` with
    ``pairing="nearest"`` -- the pole nearest the unit circle goes last, each pole pair with
    the zeros nearest to it; the gain is put in the first section."""
    z, p, k = np.asarray(z), np.asarray(p), np.asarray(k)
    p = np.concatenate((p, np.zeros(max(len(z) - len(p), 0))))
    z = np.concatenate((z, np.zeros(max(len(p) - len(z), 0))))
    n_sections = (max(len(p), len(z)) + 1) // 2
    if len(p) % 2 == 1:  # an odd order: a pole and a zero at the origin make the pairs whole
        p = np.concatenate((p, [0.0]))
        z = np.concatenate((z, [0.0]))
    z = np.concatenate(_cplxreal(z))
    p = np.concatenate(_cplxreal(p))
    k = k.real

    def idx_worst(q):  # the pole closest to the unit circle
        return np.argmin(np.abs(1 - np.abs(q)))

    sos = np.zeros((n_sections, 6))
    for si in range(n_sections - 1, -1, -1):
        p1_idx = idx_worst(p)
        p1 = p[p1_idx]
        p = np.delete(p, p1_idx)
        if np.isreal(p1) and np.isreal(p).sum() == 0:  # the last real pole
            z1_idx = _nearest(z, p1, "real")
            z1 = z[z1_idx]
            z = np.delete(z, z1_idx)
            sos[si] = _section([z1, 0], [p1, 0])
        elif (
            len(p) + 1 == len(z)
            and not np.isreal(p1)
            and np.isreal(p).sum() == 1
            and np.isreal(z).sum() == 1
        ):  # one real pole and one real zero left: the complex pole takes a complex zero
            z1_idx = _nearest(z, p1, "complex")
            z1 = z[z1_idx]
            z = np.delete(z, z1_idx)
            sos[si] = _section([z1, z1.conj()], [p1, p1.conj()])
        else:
            if np.isreal(p1):
                prealidx = np.flatnonzero(np.isreal(p))
                p2_idx = prealidx[idx_worst(p[prealidx])]
                p2 = p[p2_idx]
                p = np.delete(p, p2_idx)
            else:
                p2 = p1.conj()
            if len(z) > 0:
                z1_idx = _nearest(z, p1, "any")
                z1 = z[z1_idx]
                z = np.delete(z, z1_idx)
                if not np.isreal(z1):
                    sos[si] = _section([z1, z1.conj()], [p1, p2])
                elif len(z) > 0:
                    z2_idx = _nearest(z, p1, "real")
                    z2 = z[z2_idx]
                    z = np.delete(z, z2_idx)
                    sos[si] = _section([z1, z2], [p1, p2])
                else:
                    sos[si] = _section([z1], [p1, p2])
            else:
                sos[si] = _section([], [p1, p2])
    sos[0][:3] *= k
    return sos


# ---------------------------------------------------------------------------------------------
# filtering
# ---------------------------------------------------------------------------------------------
@njit(cache=True)
def _run_sections(sos, x, zi):  # pragma: no cover - compiled
    """Direct form II transposed over ``x`` in place, states ``zi`` (n_sections x 2) in place:
    ``y = b0 x + z0``, ``z0 <- b1 x - a1 y + z1``, ``z1 <- b2 x - a2 y`` per section."""
    for n in range(x.shape[0]):
        x_cur = x[n]
        for s in range(sos.shape[0]):
            x_new = sos[s, 0] * x_cur + zi[s, 0]
            zi[s, 0] = sos[s, 1] * x_cur - sos[s, 4] * x_new + zi[s, 1]
            zi[s, 1] = sos[s, 2] * x_cur - sos[s, 5] * x_new
            x_cur = x_new
        x[n] = x_cur


def _check_sos(sos) -> np.ndarray:
    s = np.asarray(sos, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != 6 or s.shape[0] < 1:
        raise ValueError(f"sos must have shape (n_sections, 6), got {s.shape}")
    if not (s[:, 3] == 1).all():
        raise ValueError("sos[:, 3] should be all ones")
    return s


def sosfilt(sos, x, zi=None) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """The sections run over the 1-D signal ``x``; with ``zi`` (n_sections x 2) the initial
    states, and the final ones are returned too."""
    s = _check_sos(sos)
    y = np.array(x, dtype=np.float64, order="C")  # a copy: filtered in place
    if y.ndim != 1:
        raise ValueError(f"x must be 1-D, got shape {y.shape}")
    state = np.zeros((s.shape[0], 2)) if zi is None else np.array(zi, dtype=np.float64)
    _run_sections(s, y, state)
    return y if zi is None else (y, state)


def _lfilter_zi(b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Steady-state states of one section for a unit step: ``zi = A zi + B`` solved
    (scipy's ``lfilter_zi`` for a0 = 1: ``(I - companion(a)^T) zi = b[1:] - a[1:] b0``)."""
    companion = np.zeros((2, 2))
    companion[0] = -a[1:] / (1.0 * a[0])
    companion[1, 0] = 1
    i_minus_a = np.eye(2) - companion.T
    return np.linalg.solve(i_minus_a, b[1:] - a[1:] * b[0])


def sosfilt_zi(sos) -> np.ndarray:
    """Initial states (n_sections x 2) for a step response in steady state (unit input)."""
    s = _check_sos(sos)
    zi = np.empty((s.shape[0], 2))
    scale = 1.0
    for section in range(s.shape[0]):
        b, a = s[section, :3], s[section, 3:]
        zi[section, ...] = scale * _lfilter_zi(b, a)
        scale *= np.sum(b) / np.sum(a)  # the section's gain at DC
    return zi


def default_padlen(sos) -> int:
    """The forward-backward filter's default odd extension [samples] at each end:
    ``3 (2 n_sections + 1 - zeros)``, ``zeros`` the sections with b2 = a2 = 0 (scipy's
    ``sosfiltfilt``; 27 for the order-4 band-pass)."""
    s = np.asarray(sos)
    return int(3 * (2 * s.shape[0] + 1 - min((s[:, 2] == 0).sum(), (s[:, 5] == 0).sum())))


def sosfiltfilt(sos, x, padlen: int | None = None) -> np.ndarray:
    """Zero-phase filtering of the 1-D signal ``x``: forward, then backward, over an odd
    extension of ``padlen`` samples at each end (default ``3 (2 n_sections + 1 - zeros)``,
    ``zeros`` the sections with b2 = a2 = 0), each pass started in steady state.

    Raises
    ------
    ValueError
        If ``x`` is not longer than ``padlen``.
    numpy.linalg.LinAlgError
        If a section's steady state is singular (a pole at z = 1).
    """
    s = _check_sos(sos)
    xa = np.asarray(x, dtype=np.float64)
    if xa.ndim != 1:
        raise ValueError(f"x must be 1-D, got shape {xa.shape}")
    edge = default_padlen(s) if padlen is None else int(padlen)
    if xa.shape[0] <= edge:
        raise ValueError(
            f"The length of the input vector x must be greater than padlen, which is {edge}."
        )
    if edge > 0:  # odd extension: 2 x[0] - x[edge:0:-1] before, 2 x[-1] - x[-2:-edge-2:-1] after
        ext = np.concatenate(
            (2 * xa[0:1] - xa[edge:0:-1], xa, 2 * xa[-1:] - xa[-2 : -(edge + 2) : -1])
        )
    else:
        ext = xa
    zi = sosfilt_zi(s)
    y, _ = sosfilt(s, ext, zi * ext[0:1])
    y, _ = sosfilt(s, y[::-1], zi * y[-1:])
    y = y[::-1]
    if edge > 0:
        y = y[edge:-edge]
    return np.ascontiguousarray(y)
