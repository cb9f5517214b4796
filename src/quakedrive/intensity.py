"""Intensity measures of a ground motion: PGA, PGV, PGD, JMA intensity, SI, Arias, CAV, D5-95.

All functions take acceleration arrays [cm/s2] sampled at ``dt`` [s] and treat the record
**as given** (no baseline correction, no filtering: process the record first with
:mod:`quakedrive.processing` if it needs it).  Integrals are exact for an acceleration that is
linear between samples (the same reading as :mod:`quakedrive.spectra`).

JMA instrumental seismic intensity (JMA Notification No. 4, 1996; "計測震度の算出方法"):

1. FFT of each of the three components (zero-padded);
2. multiply by the filter gain (J1) ``G(f) = (1/f)^0.5 * HC(f) * LC(f)`` with the high-cut
   ``HC = (1 + 0.694 X^2 + 0.241 X^4 + 0.0557 X^6 + 0.009664 X^8 + 0.00134 X^10
   + 0.000155 X^12)^-0.5``, ``X = f / 10`` [Hz], and the low-cut
   ``LC = (1 - exp(-(f / 0.5)^3))^0.5``;
3. inverse FFT, vector sum ``v(t) = sqrt(x^2 + y^2 + z^2)`` of the three filtered components;
4. ``a0`` = the largest ``a`` such that the time with ``v(t) >= a`` adds up to at least 0.3 s
   (J2), each sample counting ``dt``;
5. ``I = 2 log10(a0) + 0.94`` (J3); reported value: round ``I`` at the third decimal place,
   then truncate to one decimal (J4); class from the reported value (J5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quakedrive.errors import ParameterError
from quakedrive.records import G_CM_S2, GroundMotion, check_acc
from quakedrive.rotated import RotatedPair
from quakedrive.spectra import sdof_peaks

__all__ = [
    "JmaIntensity",
    "jma_filter_gain",
    "jma_intensity",
    "jma_class",
    "jma_reported",
    "pga",
    "pgv",
    "pgd",
    "velocity",
    "displacement",
    "arias_intensity",
    "husid",
    "cav",
    "significant_duration",
    "si_value",
    "si_value_max_horizontal",
    "record_measures",
]

#: JMA class lower bounds on the reported intensity (J5), highest first
JMA_CLASSES = (
    (6.5, "7"),
    (6.0, "6+"),
    (5.5, "6-"),
    (5.0, "5+"),
    (4.5, "5-"),
    (3.5, "4"),
    (2.5, "3"),
    (1.5, "2"),
    (0.5, "1"),
)

#: SI value: period range [s], damping, and the period step of the trapezoid rule [s]
SI_PERIOD_RANGE = (0.1, 2.5)
SI_DAMPING = 0.2
SI_PERIOD_STEP = 0.05


# ---------------------------------------------------------------------------------------------
# peaks and integrals
# ---------------------------------------------------------------------------------------------
def velocity(acc, dt: float) -> np.ndarray:
    """Ground velocity [cm/s] from acceleration [cm/s2] (trapezoid; exact for linear acc)."""
    a = check_acc(acc, dt)
    v = np.empty_like(a)
    v[0] = 0.0
    np.cumsum(0.5 * dt * (a[1:] + a[:-1]), out=v[1:])
    return v


def displacement(acc, dt: float) -> np.ndarray:
    """Ground displacement [cm]: exact double integral of an acceleration linear between samples.

    ``d_{k+1} = d_k + v_k dt + dt^2 (2 a_k + a_{k+1}) / 6``.
    """
    a = check_acc(acc, dt)
    v = velocity(a, dt)
    inc = v[:-1] * dt + dt * dt * (2.0 * a[:-1] + a[1:]) / 6.0
    d = np.empty_like(a)
    d[0] = 0.0
    np.cumsum(inc, out=d[1:])
    return d


def pga(acc) -> float:
    """Peak ground acceleration max |a| [cm/s2]."""
    return float(np.max(np.abs(np.asarray(acc, dtype=np.float64))))


def pgv(acc, dt: float) -> float:
    """Peak ground velocity [cm/s] of the record as given (no baseline correction)."""
    return float(np.max(np.abs(velocity(acc, dt))))


def pgd(acc, dt: float) -> float:
    """Peak ground displacement [cm] of the record as given (no baseline correction)."""
    return float(np.max(np.abs(displacement(acc, dt))))


def _square_integral_steps(a: np.ndarray, dt: float) -> np.ndarray:
    """Exact integral of a(t)^2 over each sample interval for a linear a."""
    a0 = a[:-1]
    a1 = a[1:]
    return dt * (a0 * a0 + a0 * a1 + a1 * a1) / 3.0


def husid(acc, dt: float) -> np.ndarray:
    """Cumulative integral of a^2 [cm2/s3] at the samples (exact for a linear acc)."""
    a = check_acc(acc, dt)
    h = np.empty_like(a)
    h[0] = 0.0
    np.cumsum(_square_integral_steps(a, dt), out=h[1:])
    return h


def arias_intensity(acc, dt: float) -> float:
    """Arias intensity ``Ia = pi / (2 g) * integral a^2 dt`` [m/s].

    ``a`` is converted to m/s2 and ``g`` = 9.80665 m/s2.
    """
    total = husid(acc, dt)[-1] * 1e-4  # cm2/s3 -> m2/s3
    return float(math.pi / (2.0 * G_CM_S2 / 100.0) * total)


def cav(acc, dt: float) -> float:
    """Cumulative absolute velocity ``CAV = integral |a| dt`` [cm/s] (exact for a linear acc,
    zero crossings inside a sample interval included)."""
    a = check_acc(acc, dt)
    a0 = a[:-1]
    a1 = a[1:]
    same = a0 * a1 >= 0.0
    s = np.abs(a0) + np.abs(a1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cross = np.where(s > 0, (a0 * a0 + a1 * a1) / (2.0 * np.where(s > 0, s, 1.0)), 0.0)
    return float(dt * np.sum(np.where(same, 0.5 * s, cross)))


def _husid_time(a: np.ndarray, dt: float, h: np.ndarray, target: float) -> float:
    """Time at which the exact cumulative integral of a^2 reaches ``target`` (cubic in-step)."""
    k = int(np.searchsorted(h, target, side="left"))
    if k <= 0:
        return 0.0
    if k >= h.size:
        return (h.size - 1) * dt
    k -= 1  # target in (h[k], h[k+1]]
    a0 = a[k]
    da = a[k + 1] - a0
    rest = target - h[k]
    # F(s) = dt (a0^2 s + a0 da s^2 + da^2 s^3 / 3), s in [0, 1]; monotone; Newton from linear
    s = rest / (h[k + 1] - h[k])
    for _ in range(30):
        val = dt * (a0 * a0 * s + a0 * da * s * s + da * da * s**3 / 3.0) - rest
        der = dt * (a0 + da * s) ** 2
        if der <= 0.0:
            break
        step = val / der
        s = min(1.0, max(0.0, s - step))
        if abs(step) < 1e-14:
            break
    return (k + s) * dt


def significant_duration(acc, dt: float, start: float = 0.05, end: float = 0.95):
    """Significant duration from the Husid plot (Trifunac & Brady 1975).

    Returns ``(d_s, t_start_s, t_end_s)``: the times [s] from the first sample at which the
    cumulative ``integral a^2 dt`` reaches ``start`` and ``end`` of its total, and their
    difference (D5-95 by default).  Exact for an acceleration linear between samples.
    """
    a = check_acc(acc, dt)
    if not (0.0 <= start < end <= 1.0):
        raise ParameterError("start/end", f"need 0 <= start < end <= 1, got {start}, {end}")
    h = husid(a, dt)
    total = h[-1]
    if total <= 0.0:
        raise ParameterError("acc", "the record is identically zero: no significant duration")
    t1 = _husid_time(a, dt, h, start * total)
    t2 = _husid_time(a, dt, h, end * total)
    return t2 - t1, t1, t2


# ---------------------------------------------------------------------------------------------
# JMA instrumental seismic intensity
# ---------------------------------------------------------------------------------------------
def jma_filter_gain(f_hz) -> np.ndarray:
    """Gain of the JMA intensity filter (J1) at frequencies ``f_hz`` [Hz] (0 at f = 0).

    ``G(f) = (1/f)^0.5 * HC(X) * LC(f)``, ``X = f/10``.
    """
    f = np.asarray(f_hz, dtype=np.float64)
    fp = np.where(f > 0, f, 1.0)
    x2 = (fp / 10.0) ** 2
    hc = (
        1.0
        + x2
        * (0.694 + x2 * (0.241 + x2 * (0.0557 + x2 * (0.009664 + x2 * (0.00134 + x2 * 0.000155)))))
    ) ** -0.5
    lc = np.sqrt(1.0 - np.exp(-((fp / 0.5) ** 3)))
    return np.where(f > 0, hc * lc / np.sqrt(fp), 0.0)


@dataclass(frozen=True)
class JmaIntensity:
    """JMA instrumental seismic intensity.

    Attributes
    ----------
    intensity : float
        ``I = 2 log10(a0) + 0.94`` (J3), unrounded.
    reported : float
        The value JMA reports: round at the 3rd decimal, truncate to one decimal (J4).
    klass : str
        Seismic intensity class "0".."4", "5-", "5+", "6-", "6+", "7" (J5).
    a0_cm_s2 : float
        The filtered vector acceleration exceeded for a cumulative 0.3 s (J2) [cm/s2].
    """

    intensity: float
    reported: float
    klass: str
    a0_cm_s2: float

    def to_dict(self) -> dict:
        return {
            "intensity": self.intensity,
            "reported": self.reported,
            "class": self.klass,
            "a0_cm_s2": self.a0_cm_s2,
        }


def jma_reported(intensity: float) -> float:
    """JMA's reported value (J4): round at the third decimal place, then truncate (floor) to one
    decimal.  E.g. 5.149 -> 5.15 -> 5.1; 4.4951 -> 4.50 -> 4.5."""
    if not math.isfinite(intensity):
        raise ParameterError("intensity", f"not a finite number: {intensity!r}")
    # 1e-9 guards decimal inputs such as 4.495 (stored as 4.49499999...) against the binary
    # representation; a computed intensity is not that close to a rounding boundary anyway
    hundredths = math.floor(intensity * 100.0 + 0.5 + 1e-9)
    return (hundredths // 10) / 10.0


def jma_class(reported: float) -> str:
    """Class (J5) of a reported intensity: 0 below 0.5, 1 from 0.5, ... 4 from 3.5, 5- from 4.5,
    5+ from 5.0, 6- from 5.5, 6+ from 6.0, 7 from 6.5."""
    tenths = round(reported * 10.0)  # reported values have one decimal
    for lower, name in JMA_CLASSES:
        if tenths >= round(lower * 10):
            return name
    return "0"


def jma_guard_samples(dt: float) -> int:
    """Zero padding [samples] added after the record before the FFT: 10 s."""
    return int(math.ceil(10.0 / dt))


def jma_filtered(ns, ew, ud, dt: float) -> np.ndarray:
    """The three JMA-filtered components (steps 1-3), shape (n_fft, 3) [cm/s2].

    The record is zero-padded to the next power of two of at least ``n + 10 s`` so that the
    filter's response does not wrap around; the padded tail is part of the output.
    """
    arrs = [check_acc(c, dt, name) for c, name in ((ns, "ns"), (ew, "ew"), (ud, "ud"))]
    n = arrs[0].size
    if any(a.size != n for a in arrs):
        raise ParameterError("ns/ew/ud", "the three components differ in length")
    nfft = 1 << int(math.ceil(math.log2(n + jma_guard_samples(dt))))
    data = np.stack(arrs, axis=1)
    spec = np.fft.rfft(data, n=nfft, axis=0)
    spec *= jma_filter_gain(np.fft.rfftfreq(nfft, dt))[:, None]
    return np.fft.irfft(spec, n=nfft, axis=0)


def jma_intensity(ns, ew, ud, dt: float) -> JmaIntensity:
    """JMA instrumental seismic intensity of a three-component record.

    Parameters
    ----------
    ns, ew, ud : array_like
        The three orthogonal components [cm/s2] (any two orthogonal horizontals will do: the
        vector sum does not depend on their azimuth).
    dt : float
        Sampling interval [s].

    Returns
    -------
    JmaIntensity

    Notes
    -----
    ``a0`` (J2) is the ``m``-th largest sample of the vector sum, ``m = ceil(0.3 / dt)``: the
    largest ``a`` for which the samples with ``v >= a`` cover 0.3 s.
    """
    y = jma_filtered(ns, ew, ud, dt)
    v = np.sqrt(np.einsum("ij,ij->i", y, y))
    m = int(math.ceil(0.3 / dt - 1e-9))
    n_record = np.asarray(ns).size
    if m > n_record:  # the padded tail must not make up the 0.3 s of a too-short record
        raise ParameterError(
            "ns/ew/ud", f"the record lasts {n_record * dt:g} s: JMA intensity needs >= 0.3 s"
        )
    a0 = float(np.partition(v, v.size - m)[v.size - m])
    if not a0 > 0.0:
        raise ParameterError("acc", "the record is identically zero: no JMA intensity")
    intensity = 2.0 * math.log10(a0) + 0.94
    reported = jma_reported(intensity)
    return JmaIntensity(intensity, reported, jma_class(reported), a0)


# ---------------------------------------------------------------------------------------------
# SI value
# ---------------------------------------------------------------------------------------------
def _si_periods() -> np.ndarray:
    t0, t1 = SI_PERIOD_RANGE
    return np.linspace(t0, t1, int(round((t1 - t0) / SI_PERIOD_STEP)) + 1)


def _trapezoid(y: np.ndarray, x: np.ndarray) -> np.ndarray | float:
    """Trapezoid rule over the first axis of ``y`` at abscissae ``x``:
    ``sum (x[i+1] - x[i]) (y[i+1] + y[i]) / 2`` (the same operations as
    ``scipy.integrate.trapezoid``, whose import costs 0.3 s and pulls in scipy.optimize)."""
    d = np.diff(x).reshape((-1,) + (1,) * (y.ndim - 1))
    return (d * (y[1:] + y[:-1]) / 2.0).sum(axis=0)


def si_value(acc, dt: float) -> float:
    """Spectrum intensity (SI value) [cm/s] of one component, Housner-type as used in Japan:

    ``SI = 1/2.4 * integral_{0.1}^{2.5} Sv(T, h = 0.2) dT``, ``Sv`` the relative velocity
    response spectrum [cm/s]; trapezoid rule on periods 0.1, 0.15, ..., 2.5 s.
    """
    T = _si_periods()
    sv = sdof_peaks(acc, dt, T, SI_DAMPING)[:, 1]
    return float(_trapezoid(sv, T) / (T[-1] - T[0]))


def si_value_max_horizontal(acc1, acc2, dt: float) -> tuple[float, float]:
    """Largest SI value over horizontal azimuths, as Japanese SI sensors report it.

    The horizontal at angle ``theta`` from ``acc1`` towards ``acc2`` is
    ``acc1 cos(theta) + acc2 sin(theta)``; SI(theta) is evaluated every 5 deg over
    [0, 180) and then every 0.5 deg within 4 deg of the best.  Returns ``(si_cm_s, theta_deg)``.
    """
    T = _si_periods()
    width = T[-1] - T[0]
    pair = RotatedPair(acc1, acc2, dt, T, SI_DAMPING)  # both responses stepped once per period
    coarse = np.arange(0.0, 180.0, 5.0)
    si = _trapezoid(pair.sv(coarse), T) / width
    best = coarse[int(np.argmax(si))]
    fine = best + np.arange(-4.0, 4.01, 0.5)  # 17 angles
    si_f = _trapezoid(pair.sv(fine), T) / width
    if si_f.max() > si.max():
        j = int(np.argmax(si_f))
        return float(si_f[j]), float(fine[j] % 180.0)
    return float(si.max()), float(best)


# ---------------------------------------------------------------------------------------------
# all of them for a record
# ---------------------------------------------------------------------------------------------
def component_measures(acc, dt: float) -> dict:
    """PGA, PGV, PGD, SI, Arias, CAV, D5-95 of one component (JSON-ready, units in keys)."""
    # an identically zero component (e.g. a missing UD filled with zeros) has no duration
    d, t5, t95 = significant_duration(acc, dt) if np.any(acc) else (None, None, None)
    return {
        "pga_cm_s2": pga(acc),
        "pgv_cm_s": pgv(acc, dt),
        "pgd_cm": pgd(acc, dt),
        "si_cm_s": si_value(acc, dt),
        "arias_m_s": arias_intensity(acc, dt),
        "cav_cm_s": cav(acc, dt),
        "d5_95_s": d,
        "t5_s": t5,
        "t95_s": t95,
    }


def record_measures(gm: GroundMotion) -> dict:
    """Intensity measures of a record, JSON-ready.

    Returns
    -------
    dict
        ``{"components": {name: {"pga_cm_s2", "pgv_cm_s", "pgd_cm", "si_cm_s", "arias_m_s",
        "cav_cm_s", "d5_95_s", "t5_s", "t95_s"}}, "jma": {"intensity", "reported", "class",
        "a0_cm_s2"} or None, "jma_reason": None or why not (fewer than three components, a
        record identically zero or shorter than 0.3 s), "si_cm_s": largest SI over
        horizontal azimuths (or the single horizontal's SI, or None), "si_azimuth_deg"}``.
        The record is used as given (no baseline correction).
    """
    dt = gm.dt
    out: dict = {"components": {n: component_measures(c.acc, dt) for n, c in gm.components.items()}}
    hor = gm.horizontals()
    if len(hor) >= 2 and "UD" in gm:
        try:
            out["jma"] = jma_intensity(gm[hor[0]], gm[hor[1]], gm["UD"], dt).to_dict()
            out["jma_reason"] = None
        except ParameterError as err:
            # valid data without an intensity: an all-zero record (a0 = 0, log10 undefined in
            # J3) or one shorter than the 0.3 s of J2
            out["jma"] = None
            out["jma_reason"] = err.message
    else:
        out["jma"] = None
        out["jma_reason"] = (
            "JMA intensity needs three components (two horizontals and UD); "
            f"this record has {', '.join(gm.names)}"
        )
    if len(hor) >= 2:
        si, theta = si_value_max_horizontal(gm[hor[0]], gm[hor[1]], dt)
        az0 = gm.components[hor[0]].azimuth_deg
        az1 = gm.components[hor[1]].azimuth_deg
        # bearing of the best direction when the pair is (az0, az0 + 90)
        if az0 is not None and az1 is not None and abs(((az1 - az0) % 360.0) - 90.0) < 1e-6:
            out["si_azimuth_deg"] = float((az0 + theta) % 180.0)
        else:
            out["si_azimuth_deg"] = None
        out["si_cm_s"] = si
    elif len(hor) == 1:
        out["si_cm_s"] = out["components"][hor[0]]["si_cm_s"]
        out["si_azimuth_deg"] = gm.components[hor[0]].azimuth_deg
    else:
        out["si_cm_s"] = None
        out["si_azimuth_deg"] = None
    return out
