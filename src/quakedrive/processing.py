"""Processing of ground acceleration: demean, detrend, taper, band-pass, resample, rotate, scale,
integrate.

Each step is a pure function on arrays (``acc`` [cm/s2], ``dt`` [s]); the ``*_record`` wrappers
apply it to every component of a :class:`~quakedrive.records.GroundMotion` and append what was
done to ``gm.metadata["processing"]`` (a list of dicts), so a processed record says how it was
processed.

The paper's procedure (MODEL.md, "Ground motion as applied"): mean removed, band-pass 0.2-10 Hz,
rotated into road axes, scaled to a target PGA of the transverse component.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from fractions import Fraction

import numpy as np

from quakedrive import iir
from quakedrive.errors import ParameterError
from quakedrive.records import GroundMotion, check_acc

__all__ = [
    "demean",
    "detrend",
    "taper",
    "bandpass_design",
    "bandpass",
    "resample",
    "rotate",
    "integrate",
    "scale_to_pga",
    "demean_record",
    "detrend_record",
    "taper_record",
    "bandpass_record",
    "resample_record",
    "rotate_record",
    "BandpassWarning",
]


def _signal():
    """``scipy.signal``, imported on first use (~1 s with scipy 1.17: it parses its docstrings
    and pulls in scipy.integrate, stats, optimize and interpolate); the band-pass does without
    it (:mod:`quakedrive.iir`, the same numbers), so the paper study never imports it."""
    from scipy import signal

    return signal


class BandpassWarning(UserWarning):
    """The upper corner was lowered to 0.9 x Nyquist."""


def _dt(dt: float, name: str = "dt") -> float:
    try:
        d = float(dt)
    except (TypeError, ValueError):
        raise ParameterError(name, f"expected a number [s], got {dt!r}") from None
    if not (math.isfinite(d) and d > 0):
        raise ParameterError(name, f"sampling interval must be > 0 s, got {dt!r}")
    return d


def _log(gm: GroundMotion, step: dict) -> dict:
    meta = dict(gm.metadata)
    meta["processing"] = list(meta.get("processing", [])) + [step]
    return meta


# ---------------------------------------------------------------------------------------------
# array functions
# ---------------------------------------------------------------------------------------------
def demean(acc) -> np.ndarray:
    """Remove the mean [cm/s2]."""
    a = check_acc(acc)
    return a - a.mean()


def detrend(acc) -> np.ndarray:
    """Remove the least-squares straight line (linear detrend) [cm/s2]."""
    return _signal().detrend(check_acc(acc), type="linear")


def taper(acc, fraction: float = 0.05) -> np.ndarray:
    """Cosine (Tukey) taper of ``fraction`` of the length at **each** end.

    ``fraction`` in [0, 0.5]; 0 leaves the record unchanged, 0.5 is a full Hann window.
    """
    a = check_acc(acc)
    f = float(fraction)
    if not (math.isfinite(f) and 0.0 <= f <= 0.5):
        raise ParameterError("fraction", f"taper fraction per end must be in [0, 0.5], got {f}")
    return a * _signal().windows.tukey(a.size, alpha=2.0 * f)


def bandpass_design(
    dt: float,
    low_hz: float = 0.2,
    high_hz: float = 10.0,
    order: int = 4,
    zero_phase: bool = True,
) -> tuple[np.ndarray, dict]:
    """Second-order sections of the Butterworth band-pass and what was designed.

    Corner definition: ``low_hz`` and ``high_hz`` are the **-3 dB points of the filter as
    applied**.  A causal filter (``zero_phase=False``) is the Butterworth high-pass times the
    Butterworth low-pass, each of ``order``, with these corners.  The zero-phase filter runs the
    sections forward and backward, which squares the gain, so its design corners are moved
    outwards (bilinear pre-warped, order-dependent) until the squared gain is -3 dB at the
    requested corners: ``tan(pi f_d / fs) = tan(pi f / fs) * r^-1`` (low-pass) and ``* r``
    (high-pass), ``r = (sqrt(2) - 1)^(1/(2 order))`` (one pass then has gain 2^(-1/4)).

    The upper corner is kept below Nyquist: above 0.9 x Nyquist it is lowered to 0.9 x Nyquist
    (``info["high_hz_clipped"]`` is True and a :class:`BandpassWarning` is issued).

    Returns
    -------
    sos : numpy.ndarray
        Second-order sections (scipy.signal format) at fs = 1/dt.
    info : dict
        ``low_hz``, ``high_hz`` (as applied), ``high_hz_requested``, ``high_hz_clipped``, ``order``,
        ``zero_phase``, ``design_low_hz``, ``design_high_hz``, ``fs_hz``.
    """
    return _design(dt, low_hz, high_hz, order, zero_phase)


def _design(dt, low_hz, high_hz, order, zero_phase) -> tuple[np.ndarray, dict]:
    """:func:`bandpass_design`, called directly by the public functions: its warning points
    (``stacklevel=3``) at the line that called the public function."""
    d = _dt(dt)
    fs = 1.0 / d
    nyq = 0.5 * fs
    try:
        lo = float(low_hz)
        hi = float(high_hz)
        n = int(order)
    except (TypeError, ValueError):
        raise ParameterError("band", f"expected numbers, got {low_hz!r}, {high_hz!r}") from None
    if n != order or n < 1 or n > 12:
        raise ParameterError("order", f"filter order must be an integer 1..12, got {order!r}")
    if not (math.isfinite(lo) and lo > 0):
        raise ParameterError("low_hz", f"low corner must be > 0 Hz, got {low_hz!r}")
    if not (math.isfinite(hi) and hi > 0):
        raise ParameterError("high_hz", f"high corner must be > 0 Hz, got {high_hz!r}")
    clipped = False
    hi_req = hi
    if hi > 0.9 * nyq:
        hi = 0.9 * nyq
        clipped = True
        warnings.warn(
            f"band-pass upper corner {hi_req} Hz lowered to 0.9 x Nyquist = {hi} Hz",
            BandpassWarning,
            stacklevel=3,
        )
    if lo >= hi:
        raise ParameterError(
            "low_hz", f"low corner {lo} Hz must be below the high corner {hi} Hz (as applied)"
        )
    r = (math.sqrt(2.0) - 1.0) ** (1.0 / (2 * n)) if zero_phase else 1.0
    w_lo = math.tan(math.pi * lo / fs) * r
    w_hi = math.tan(math.pi * hi / fs) / r
    f_lo = math.atan(w_lo) * fs / math.pi
    f_hi = math.atan(w_hi) * fs / math.pi
    if f_hi >= nyq * 0.999:
        f_hi = nyq * 0.999
    try:
        hp = iir.butter_sos(n, f_lo, fs, highpass=True)
        lp = iir.butter_sos(n, f_hi, fs, highpass=False)
    except ValueError as err:
        raise ParameterError(
            "band", f"the {lo:g}-{hi:g} Hz band-pass cannot be designed at dt {d:g} s ({err})"
        ) from None
    sos = np.vstack([hp, lp])
    info = {
        "low_hz": lo,
        "high_hz": hi,
        "high_hz_requested": hi_req,
        "high_hz_clipped": clipped,
        "order": n,
        "zero_phase": bool(zero_phase),
        "design_low_hz": f_lo,
        "design_high_hz": f_hi,
        "fs_hz": fs,
    }
    return sos, info


def bandpass(
    acc,
    dt: float,
    low_hz: float = 0.2,
    high_hz: float = 10.0,
    order: int = 4,
    zero_phase: bool = True,
) -> np.ndarray:
    """Butterworth band-pass [cm/s2]: zero-phase (:func:`quakedrive.iir.sosfiltfilt`, scipy's
    ``sosfiltfilt``) or causal (:func:`quakedrive.iir.sosfilt`).  Corners are the -3 dB points
    of the filter as applied (see :func:`bandpass_design`); the upper corner is clipped to
    0.9 x Nyquist with a warning.

    Raises
    ------
    ParameterError
        If ``low_hz >= high_hz`` (after clipping) or a corner is not a positive number.
    """
    a = check_acc(acc)
    sos, info = _design(dt, low_hz, high_hz, order, zero_phase)
    return _filter(sos, a, zero_phase, info)


def _filter(sos: np.ndarray, a: np.ndarray, zero_phase: bool, info: dict) -> np.ndarray:
    """Run the sections over ``a``; numerical failures become a :class:`ParameterError`.

    The forward-backward filter pads each end with a reflection of ``padlen`` samples
    (:func:`quakedrive.iir.default_padlen`, 27 for order 4); a record shorter than that (a legal
    0.5 s record at 50 Hz) is padded with ``n - 1`` samples instead of failing.  Corners so low
    that the sections are singular (``--band 1e-9,1e-8``) are refused.
    """
    band = f"{info['low_hz']:g}-{info['high_hz']:g} Hz"
    try:
        with np.errstate(all="ignore"):
            if zero_phase:
                padlen = min(iir.default_padlen(sos), a.size - 1)
                out = iir.sosfiltfilt(sos, a, padlen=padlen)
            else:
                out = iir.sosfilt(sos, a)
    except (np.linalg.LinAlgError, ValueError) as err:
        raise ParameterError(
            "band", f"the {band} band-pass cannot be applied at dt {1 / info['fs_hz']:g} s ({err})"
        ) from None
    if not np.all(np.isfinite(out)):
        raise ParameterError(
            "band",
            f"the {band} band-pass is numerically unstable at dt {1 / info['fs_hz']:g} s "
            "(corners far below the record's frequencies?)",
        )
    return out


def resample(acc, dt: float, new_dt: float) -> tuple[np.ndarray, float]:
    """Resample to the interval ``new_dt`` [s], anti-aliased.

    When ``dt / new_dt`` is a ratio ``up / down`` of integers <= 1000 (within 1e-9 relative),
    polyphase filtering ``scipy.signal.resample_poly(acc, up, down)`` (Kaiser-windowed FIR
    anti-alias filter) and the new interval is exactly ``dt * down / up``.  Otherwise Fourier
    resampling (``scipy.signal.resample``) to ``m = round(n dt / new_dt)`` samples, whose interval
    ``n dt / m`` is returned (it differs from ``new_dt`` by less than ``new_dt / (2 m)``).

    Returns
    -------
    acc : numpy.ndarray
        Resampled acceleration [cm/s2].
    dt : float
        Its sampling interval [s].
    """
    a = check_acc(acc)
    d = _dt(dt)
    nd = _dt(new_dt, "new_dt")
    ratio = Fraction(d / nd).limit_denominator(1000)
    if ratio.numerator > 0 and abs(float(ratio) - d / nd) <= 1e-9 * d / nd:
        up, down = ratio.numerator, ratio.denominator
        if up == down:
            return a.copy(), d
        return _signal().resample_poly(a, up, down), d * down / up
    m = int(round(a.size * d / nd))
    if m < 2:
        raise ParameterError("new_dt", f"{nd} s leaves fewer than 2 samples")
    return _signal().resample(a, m), a.size * d / m


def rotate(ns, ew, azimuth_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotate north and east accelerations into road axes (docs/ARCHITECTURE.md).

    ``x = N cos a + E sin a`` (along the road, bearing ``a``),
    ``y = N sin a - E cos a`` (transverse, positive to the left, bearing ``a - 90``).

    Parameters
    ----------
    ns, ew : array_like
        North and east components [cm/s2].
    azimuth_deg : float
        Road azimuth ``a``: bearing of +X, clockwise from north [deg].
    """
    n = check_acc(ns, name="ns")
    e = check_acc(ew, name="ew")
    if n.size != e.size:
        raise ParameterError("ew", "NS and EW differ in length")
    try:
        az = float(azimuth_deg)
    except (TypeError, ValueError):
        raise ParameterError("azimuth", f"expected degrees, got {azimuth_deg!r}") from None
    if not math.isfinite(az):
        raise ParameterError("azimuth", f"expected a finite bearing [deg], got {azimuth_deg!r}")
    c = math.cos(math.radians(az))
    s = math.sin(math.radians(az))
    # exact values at multiples of 90 deg (no 6e-17 leakage)
    c = round(c) if abs(c - round(c)) < 1e-15 else c
    s = round(s) if abs(s - round(s)) < 1e-15 else s
    return n * c + e * s, n * s - e * c


def integrate(acc, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity [cm/s] and displacement [cm], starting from rest, exact for an acceleration
    linear between samples: ``v_{k+1} = v_k + dt (a_k + a_{k+1}) / 2`` (trapezoid) and
    ``d_{k+1} = d_k + dt v_k + dt^2 (2 a_k + a_{k+1}) / 6``.  No baseline correction."""
    from quakedrive.intensity import displacement, velocity

    a = check_acc(acc)
    d = _dt(dt)
    return velocity(a, d), displacement(a, d)


# ---------------------------------------------------------------------------------------------
# GroundMotion wrappers
# ---------------------------------------------------------------------------------------------
def _apply(gm: GroundMotion, func, step: dict) -> GroundMotion:
    out = gm.with_arrays({n: func(c.acc) for n, c in gm.components.items()})
    return replace(out, metadata=_log(gm, step))


def demean_record(gm: GroundMotion) -> GroundMotion:
    """:func:`demean` of every component."""
    return _apply(gm, demean, {"step": "demean"})


def detrend_record(gm: GroundMotion) -> GroundMotion:
    """:func:`detrend` (linear) of every component."""
    return _apply(gm, detrend, {"step": "detrend", "type": "linear"})


def taper_record(gm: GroundMotion, fraction: float = 0.05) -> GroundMotion:
    """:func:`taper` of every component."""
    return _apply(gm, lambda a: taper(a, fraction), {"step": "taper", "fraction_per_end": fraction})


def bandpass_record(
    gm: GroundMotion,
    low_hz: float = 0.2,
    high_hz: float = 10.0,
    order: int = 4,
    zero_phase: bool = True,
) -> GroundMotion:
    """:func:`bandpass` of every component; the step logged says the corners as applied."""
    sos, info = _design(gm.dt, low_hz, high_hz, order, zero_phase)
    return _apply(gm, lambda a: _filter(sos, a, zero_phase, info), {"step": "bandpass", **info})


def resample_record(gm: GroundMotion, new_dt: float) -> GroundMotion:
    """:func:`resample` of every component; the record's ``dt`` becomes the interval used."""
    arrays = {}
    dt_used = gm.dt
    for n, c in gm.components.items():
        arrays[n], dt_used = resample(c.acc, gm.dt, new_dt)
    step = {"step": "resample", "dt_s": gm.dt, "new_dt_s": dt_used, "requested_dt_s": new_dt}
    return replace(gm.with_arrays(arrays, dt=dt_used), metadata=_log(gm, step))


def rotate_record(gm: GroundMotion, azimuth_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Longitudinal and transverse accelerations ``(x, y)`` [cm/s2] of a record's NS and EW
    components for a road of bearing ``azimuth_deg`` (see :func:`rotate`)."""
    if "NS" not in gm or "EW" not in gm:
        raise ParameterError(
            "azimuth", f"rotation needs NS and EW components; the record has {', '.join(gm.names)}"
        )
    return rotate(gm["NS"], gm["EW"], azimuth_deg)


def scale_to_pga(
    gm: GroundMotion, target_cm_s2: float, component: str
) -> tuple[GroundMotion, float]:
    """Scale every component by one factor so that ``component``'s PGA equals the target.

    Parameters
    ----------
    gm : GroundMotion
    target_cm_s2 : float
        Target PGA [cm/s2], > 0.
    component : str
        The component whose PGA is set (e.g. the transverse one).

    Returns
    -------
    (GroundMotion, float)
        The scaled record and the factor applied.
    """
    t = float(target_cm_s2)
    if not (math.isfinite(t) and t > 0):
        raise ParameterError("pga", f"target PGA must be > 0 cm/s2, got {target_cm_s2!r}")
    if component not in gm:
        raise ParameterError(
            "component", f"no component {component!r}: the record has {', '.join(gm.names)}"
        )
    peak = float(np.max(np.abs(gm[component])))
    if peak == 0.0:
        raise ParameterError("component", f"component {component} is zero: cannot scale")
    factor = t / peak
    step = {"step": "scale", "component": component, "target_cm_s2": t, "factor": factor}
    return _apply(gm, lambda a: a * factor, step), factor
