"""Frequency-domain analyses of the vehicle model: Figs. 4 and 9 of the paper, and their oracles.

- :func:`vertical_transfer`: the closed-form transfer function z_in -> z2 of the quarter car,
  eq. (7) (Fig. 4), and :func:`peak_frequency`;
- :func:`axle_cornering_stiffness`, :func:`bicycle_low_frequency_ratio`,
  :func:`bicycle_frequency_response`: the linear two-axle (bicycle) model with the steering
  compliance of eq. (17), the small-amplitude limit of eqs. (2), (11b), (18)-(21);
- :func:`harmonic_response`: the nonlinear model (the compiled simulator) under harmonic
  transverse ground acceleration, amplitude ratio and phase delay of the absolute transverse
  acceleration a_TR (eq. 21) against the input (Fig. 9);
- :func:`fit_harmonic`: least-squares amplitude and phase of a sampled sinusoid.

Parameters come from :func:`quakedrive.vehicle.get_vehicle` (a preset name, a dict, a TOML
path or a :class:`quakedrive.vehicle.Vehicle`); the tyre's small-slip slope from
:func:`quakedrive.tyre.lateral_coefficients` (eq. 9a) and the static loads from
:func:`quakedrive.model.static_loads` (eq. 12) -- the pieces the kernel uses, not the test oracle
:mod:`quakedrive.reference`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import fields
from typing import Any

import numpy as np
import pandas as pd

from quakedrive import tyre as _tyre
from quakedrive.errors import ParameterError
from quakedrive.model import static_loads
from quakedrive.vehicle import Tyre, Vehicle, get_vehicle

#: Frequencies [Hz] accepted by :func:`harmonic_input` / :func:`harmonic_response`: each run
#: lasts 2 ramp cycles + >= 3 cycles and 10 s settling + >= 2 cycles and 5 s fit, with >= 100
#: samples per cycle and dt <= 0.01 s: 7 cycles of 1e5 samples = 7e5 samples at 1e-3 Hz,
#: 1502 cycles of 100 = 1.5e5 at 100 Hz, but 7e8 at 1e-6 Hz.  The CLI uses the same range.
HARMONIC_FREQ_RANGE_HZ = (1e-3, 100.0)


def _harmonic_freq(freq_hz, name: str) -> float:
    lo, hi = HARMONIC_FREQ_RANGE_HZ
    try:
        f = float(freq_hz)
    except (TypeError, ValueError):
        raise ParameterError(name, f"expected a number [Hz], got {freq_hz!r}") from None
    if not (math.isfinite(f) and lo <= f <= hi):
        raise ParameterError(
            name, f"harmonic frequencies must be in [{lo:g}, {hi:g}] Hz, got {f:g}"
        )
    return f


def _freqs(freqs_hz, name: str = "freqs_hz") -> np.ndarray:
    try:
        f = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
    except (TypeError, ValueError):
        raise ParameterError(name, f"expected numbers [Hz], got {freqs_hz!r}") from None
    if f.size == 0:
        raise ParameterError(name, "expected at least one frequency")
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ParameterError(name, "frequencies must be finite and > 0 Hz")
    return f


def _speed(speed_kmh) -> float:
    try:
        s = float(speed_kmh)
    except (TypeError, ValueError):
        raise ParameterError("speed_kmh", f"expected a number, got {speed_kmh!r}") from None
    if not (math.isfinite(s) and s > 0):
        raise ParameterError("speed_kmh", f"must be > 0 km/h, got {speed_kmh}")
    return s


# ------------------------------------------------------------------------------------------
# Fig. 4: vertical transfer function of eq. (7)
# ------------------------------------------------------------------------------------------
def vertical_transfer(vehicle: Any = "compact", freqs_hz=None) -> np.ndarray:
    """Transfer function z2 / z_in of the quarter car, eq. (7), in closed form.

    With ζ1 = z1 − z_in, ζ2 = z2 − z_in, eqs. (7a), (7b) in absolute displacements at
    z_in = Z e^{iωt} are the 2×2 complex system::

        [k1 + k2 + iω(c1 + c2) − ω² m1    −(k2 + iω c2)      ] [Z1]   [(k1 + iω c1) Z]
        [−(k2 + iω c2)                     k2 + iω c2 − ω² m2 ] [Z2] = [0             ]

    solved here by Cramer's rule.

    Parameters
    ----------
    vehicle : str, dict or Vehicle
        Parameters m1, m2 [kg], k1, k2 [N/m], c1, c2 [N s/m] (totals of Table I).
    freqs_hz : array_like
        Frequencies [Hz], > 0.

    Returns
    -------
    numpy.ndarray of complex
        Z2 / Z_in [-] (absolute body displacement over ground displacement).
    """
    veh = _vehicle(vehicle)
    f = _freqs(freqs_hz)
    _, a12, _, rhs1, det = _eq7_terms(veh, 2.0 * np.pi * f)
    return -a12 * rhs1 / det


def _eq7_terms(veh, w):
    """The entries of eq. (7)'s 2x2 system at ``w`` [rad/s] (:func:`vertical_transfer`):
    ``a11, a12, a22``, the right-hand side's ``rhs1`` and the determinant."""
    m1, m2, k1, k2, c1, c2 = (getattr(veh, k) for k in ("m1", "m2", "k1", "k2", "c1", "c2"))
    a11 = k1 + k2 + 1j * w * (c1 + c2) - w**2 * m1
    a12 = -(k2 + 1j * w * c2)
    a22 = k2 + 1j * w * c2 - w**2 * m2
    rhs1 = k1 + 1j * w * c1
    return a11, a12, a22, rhs1, a11 * a22 - a12 * a12


def _vertical_slope(veh, w: float) -> float:
    """d|H|^2/dw [s/rad] of eq. (7) at ``w`` [rad/s]: the derivative of each term of
    :func:`_eq7_terms` (``a11, a12, a22, rhs1`` are polynomials in ``jw``), so
    ``dH/dw = -(a12' rhs1 + a12 rhs1') / det + a12 rhs1 det' / det^2`` and
    ``d|H|^2/dw = 2 Re(conj(H) dH/dw)``."""
    m1, m2, c1, c2 = veh.m1, veh.m2, veh.c1, veh.c2
    a11, a12, a22, rhs1, det = _eq7_terms(veh, w)
    d11, d12, d22, drhs = 1j * (c1 + c2) - 2 * w * m1, -1j * c2, 1j * c2 - 2 * w * m2, 1j * c1
    ddet = d11 * a22 + a11 * d22 - 2 * a12 * d12
    h = -a12 * rhs1 / det
    dh = -(d12 * rhs1 + a12 * drhs) / det + a12 * rhs1 * ddet / det**2
    return float(2.0 * (np.conj(h) * dh).real)


def peak_frequency(vehicle: Any = "compact", fmin: float = 0.1, fmax: float = 30.0) -> float:
    """Frequency [Hz] of the maximum of |z2 / z_in| (eq. 7) between ``fmin`` and ``fmax``.

    A log-spaced grid of 2000 points locates the peak; there the slope of |H|^2
    (:func:`_vertical_slope`, analytic) changes sign from + to -, and bisection on that sign
    brackets the peak to the last bit of the frequency (no optimiser, no scipy.optimize
    import; the bounded Brent search used before stopped within ~1e-8, 4e-11 off for the
    compact car).  A peak at an end of the range is returned as that end.
    """
    veh = _vehicle(vehicle)
    grid = np.geomspace(fmin, fmax, 2000)
    k = int(np.argmax(np.abs(vertical_transfer(veh, grid))))
    pts = [float(grid[i]) for i in range(max(k - 1, 0), min(k + 2, grid.size))]
    slope = [_vertical_slope(veh, 2 * np.pi * f) for f in pts]
    for i in range(len(pts) - 1):
        lo, hi = pts[i], pts[i + 1]
        if slope[i] > 0 > slope[i + 1]:  # the peak is inside [lo, hi]
            while lo < 0.5 * (lo + hi) < hi:
                mid = 0.5 * (lo + hi)
                if _vertical_slope(veh, 2 * np.pi * mid) > 0:
                    lo = mid
                else:
                    hi = mid
            return lo
    return float(grid[k])  # at an end of the range (or exactly on a grid point)


# ------------------------------------------------------------------------------------------
# Fig. 9 oracles: the linear bicycle model
# ------------------------------------------------------------------------------------------
def axle_cornering_stiffness(vehicle: Any = "compact") -> tuple[float, float]:
    """Effective axle cornering stiffnesses (Cf, Cr) [N/rad] at static load.

    Per tyre the small-slip slope of the lateral Magic Formula is Cα = BCD (eq. 9a) at the
    static load (eq. 12).  At the front, the self-aligning torque SAT = t0 Cα β_t of both
    tyres turns the wheels by δ = 2 t0 Cα β_t / Kst (eq. 17), so the tyre slip is
    β_t = β_kin − δ = β_kin / (1 + 2 t0 Cα / Kst) and the front axle force is
    −2 Cα / (1 + 2 t0 Cα / Kst) · β_kin.

    Returns
    -------
    (float, float)
        Cf = 2 Cα_f / (1 + 2 t0 Cα_f / Kst) and Cr = 2 Cα_r [N/rad].
    """
    veh = _vehicle(vehicle)
    w0f, w0r = static_loads(veh.m1, veh.m2, veh.lf, veh.lr)
    caf = tyre_cornering_stiffness(w0f, veh)
    car = tyre_cornering_stiffness(w0r, veh)
    cf = 2.0 * caf / (1.0 + 2.0 * veh.tyre.trail_t0 * caf / veh.k_st)
    return cf, 2.0 * car


def _vehicle(vehicle: Any) -> Vehicle:
    """:func:`quakedrive.vehicle.get_vehicle`; a dict may also give tyre fields at its top level
    (``{"m2": 1500, "a3": 7000}``), as a flat list of Table I."""
    if isinstance(vehicle, dict):
        tyre_keys = {f.name for f in fields(Tyre)}
        flat = {k: v for k, v in vehicle.items() if k in tyre_keys}
        if flat:
            vehicle = {k: v for k, v in vehicle.items() if k not in tyre_keys}
            vehicle["tyre"] = {**dict(vehicle.get("tyre") or {}), **flat}
    return get_vehicle(vehicle)


def tyre_cornering_stiffness(load_n: float, vehicle: Vehicle) -> float:
    """Small-slip slope BCD (eq. 9a) [N/rad] of one tyre of ``vehicle`` at ``load_n`` [N]."""
    if load_n <= 0:
        return 0.0
    ty = vehicle.tyre
    s = _tyre.newtons_per_unit(_tyre.LOAD_UNITS[ty.load_unit])
    return float(
        _tyre.lateral_coefficients(load_n / s, ty.a1, ty.a2, ty.a3, ty.a4, ty.c_lat)[3] * s
    )


def bicycle_low_frequency_ratio(vehicle: Any = "compact", speed_kmh: float = 100.0) -> float:
    """Low-frequency limit of a_TR / ÿ under transverse ground acceleration (linear model).

    In a quasi-static state (v̇ = ṙ = 0) the yaw balance (2) gives lf Ff = lr Fr, and the
    slip angles (20) give r = u (αf − αr)/(lf + lr); with a_TR = u r + ÿ (eq. 11b, 21)::

        a_TR / ÿ = 1 / (1 − m2 u² (Cf lf − Cr lr) / (Cf Cr (lf + lr)²))

    with Cf, Cr from :func:`axle_cornering_stiffness`.

    Parameters
    ----------
    vehicle : str, dict or Vehicle
    speed_kmh : float
        Running speed u [km/h].

    Returns
    -------
    float
        The ratio [-] (< 1 for an understeering car, Cf lf < Cr lr).
    """
    veh = _vehicle(vehicle)
    u = _speed(speed_kmh) / 3.6
    cf, cr = axle_cornering_stiffness(veh)
    L = veh.lf + veh.lr
    return 1.0 / (1.0 - veh.m2 * u**2 * (cf * veh.lf - cr * veh.lr) / (cf * cr * L**2))


def bicycle_state_space(
    vehicle: Any = "compact", speed_kmh: float = 100.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State-space (A, B, C, D) of the linear bicycle model, state (v, r), input ÿ, output a_TR.

    From (11b), (2) with Fyf = −Cf (v + lf r)/u, Fyr = −Cr (v − lr r)/u (small-angle eq. 20)::

        m2 (v̇ + u r + ÿ) = Fyf + Fyr,   Iz ṙ = lf Fyf − lr Fyr,   a_TR = (Fyf + Fyr) / m2.

    Units: v [m/s], r [rad/s], ÿ and a_TR [m/s2].
    """
    veh = _vehicle(vehicle)
    u = _speed(speed_kmh) / 3.6
    cf, cr = axle_cornering_stiffness(veh)
    m, iz, lf, lr = veh.m2, veh.iz, veh.lf, veh.lr
    a = np.array(
        [
            [-(cf + cr) / (m * u), -(cf * lf - cr * lr) / (m * u) - u],
            [-(cf * lf - cr * lr) / (iz * u), -(cf * lf**2 + cr * lr**2) / (iz * u)],
        ]
    )
    b = np.array([[-1.0], [0.0]])
    c = np.array([[-(cf + cr) / (m * u), -(cf * lf - cr * lr) / (m * u)]])
    d = np.array([[0.0]])
    return a, b, c, d


def bicycle_frequency_response(
    vehicle: Any = "compact", speed_kmh: float = 100.0, freqs_hz=None
) -> np.ndarray:
    """Complex a_TR / ÿ of the linear bicycle model at ``freqs_hz`` [Hz].

    H(iω) = C (iω I − A)⁻¹ B + D with the matrices of :func:`bicycle_state_space`.  The
    amplitude ratio is |H|, the phase delay −arg H (positive = lag).
    """
    f = _freqs(freqs_hz)
    a, b, c, d = bicycle_state_space(vehicle, speed_kmh)
    out = np.empty(f.size, dtype=complex)
    for k, fk in enumerate(f):
        x = np.linalg.solve(2j * np.pi * fk * np.eye(2) - a, b)
        out[k] = (c @ x + d)[0, 0]
    return out


def phase_delay_deg(h: np.ndarray) -> np.ndarray:
    """Phase delay [deg] of complex gains (positive = lag), unwrapped along the array."""
    return -np.degrees(np.unwrap(np.angle(np.asarray(h))))


# ------------------------------------------------------------------------------------------
# Fig. 9: harmonic response of the nonlinear model
# ------------------------------------------------------------------------------------------
def fit_harmonic(t: np.ndarray, x: np.ndarray, freq_hz: float) -> tuple[float, float]:
    """Least-squares fit x ≈ A sin ωt + B cos ωt + c; returns (amplitude, phase [rad]).

    ``x ≈ R sin(ωt + θ) + c`` with R = √(A² + B²), θ = atan2(B, A).  Exact for a sampled
    sinusoid plus a constant when the window spans whole cycles.
    """
    w = 2.0 * np.pi * freq_hz
    m = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(m, x, rcond=None)
    return float(math.hypot(a, b)), float(math.atan2(b, a))


def harmonic_input(
    freq_hz: float,
    amplitude_cm_s2: float = 50.0,
    ramp_cycles: float = 2.0,
    settle_s: float = 10.0,
    fit_cycles: int | None = None,
    samples_per_cycle: int = 100,
    max_dt: float = 0.01,
) -> tuple[float, np.ndarray, int]:
    """A harmonic ground acceleration ÿ = A w(t) sin(2π f t) [cm/s2], ramped in.

    w(t) rises as a half cosine over ``ramp_cycles`` cycles, then stays 1 for ``settle_s`` [s]
    (rounded up to whole cycles, at least 3 cycles) and ``fit_cycles`` more whole cycles (default:
    at least 2 cycles and 5 s).

    Returns
    -------
    dt : float
        Sampling interval [s] = min(max_dt, 1 / (f samples_per_cycle)).
    acc : numpy.ndarray
        The input [cm/s2].
    n_fit : int
        Number of final samples spanning the whole fit cycles (the fit window).

    Raises
    ------
    ParameterError
        ``freq_hz`` outside :data:`HARMONIC_FREQ_RANGE_HZ` (1e-3 to 100 Hz) or not finite, or
        a length parameter outside its range (they bound the input's size).
    """
    freq_hz = _harmonic_freq(freq_hz, "freq_hz")
    if not (samples_per_cycle >= 1 and samples_per_cycle <= 10_000):
        raise ParameterError("samples_per_cycle", f"must be in [1, 10000], got {samples_per_cycle}")
    if not (math.isfinite(max_dt) and max_dt > 0):
        raise ParameterError("max_dt", f"must be > 0 s, got {max_dt}")
    if not (math.isfinite(settle_s) and 0 <= settle_s <= 600):
        raise ParameterError("settle_s", f"must be in [0, 600] s, got {settle_s}")
    if not (math.isfinite(ramp_cycles) and 0 <= ramp_cycles <= 100):
        raise ParameterError("ramp_cycles", f"must be in [0, 100], got {ramp_cycles}")
    if fit_cycles is not None and not (1 <= fit_cycles <= 10_000):
        raise ParameterError("fit_cycles", f"must be in [1, 10000], got {fit_cycles}")
    period = 1.0 / freq_hz
    n_per = int(math.ceil(period / max_dt))
    n_per = max(n_per, samples_per_cycle)
    dt = period / n_per  # an integer number of samples per cycle
    if fit_cycles is None:
        fit_cycles = max(2, int(math.ceil(5.0 / period)))
    settle_cycles = max(3, int(math.ceil(settle_s / period)))
    n_ramp = int(round(ramp_cycles * n_per))
    n_total = n_ramp + (settle_cycles + fit_cycles) * n_per + 1
    t = np.arange(n_total) * dt
    env = np.ones(n_total)
    if n_ramp > 0:
        env[:n_ramp] = 0.5 * (1.0 - np.cos(np.pi * np.arange(n_ramp) / n_ramp))
    acc = amplitude_cm_s2 * env * np.sin(2.0 * np.pi * freq_hz * t)
    return dt, acc, fit_cycles * n_per + 1


def _road_motion(dt: float, y: np.ndarray, name: str):
    """A RoadMotion with transverse ``y`` [cm/s2] and still x, z (no filtering, no scaling)."""
    from quakedrive.simulation import RoadMotion

    zeros = np.zeros_like(y)
    return RoadMotion(dt=dt, x=zeros, y=y, z=zeros.copy(), name=name)


def harmonic_response(
    vehicle: Any = "compact",
    speed_kmh: float = 100.0,
    freqs_hz: Sequence[float] = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0),
    amplitude_cm_s2: float = 50.0,
    progress: Any = None,
    **sim_options,
) -> pd.DataFrame:
    """Amplitude ratio and phase delay of a_TR against harmonic transverse ground acceleration.

    For each frequency the compiled simulator (:func:`quakedrive.simulation.simulate`) is driven by
    :func:`harmonic_input` (ramped in, several cycles to reach the steady state); input ÿ and
    response a_TR (eq. 21) are fitted by :func:`fit_harmonic` over the final whole cycles.

    Parameters
    ----------
    vehicle : str, dict or Vehicle
        Passed to the simulator.
    speed_kmh : float
        Running speed [km/h].
    freqs_hz : sequence of float
        Input frequencies [Hz], > 0.
    amplitude_cm_s2 : float
        Input amplitude [cm/s2], > 0 (small amplitude: the paper's linear regime).
    progress : callable, optional
        ``progress(done, total, description)`` after each frequency.
    **sim_options
        Passed to :func:`quakedrive.simulation.simulate`.

    Returns
    -------
    pandas.DataFrame
        Columns ``frequency_hz``, ``amplitude_ratio`` [-], ``phase_delay_deg`` [deg] (positive =
        the response lags the input), ``status``.
    """
    from quakedrive.simulation import simulate

    f = _freqs(freqs_hz)
    for fk in f:
        _harmonic_freq(fk, "freqs_hz")
    speed = _speed(speed_kmh)
    try:
        amp = float(amplitude_cm_s2)
    except (TypeError, ValueError):
        raise ParameterError(
            "amplitude_cm_s2", f"expected a number, got {amplitude_cm_s2!r}"
        ) from None
    if not (math.isfinite(amp) and amp > 0):
        raise ParameterError("amplitude_cm_s2", f"must be > 0 cm/s2, got {amplitude_cm_s2}")
    rows = []
    for fk in f:
        dt, acc, n_fit = harmonic_input(float(fk), amp)
        motion = _road_motion(dt, acc, f"harmonic {fk:g} Hz")
        res = simulate(motion, vehicle=vehicle, speed_kmh=speed, **sim_options)
        t = np.asarray(res.t)
        a_tr = np.asarray(res.a_tr)
        status = res.summary().get("status", "ok")
        if t.size < acc.size or not np.all(np.isfinite(a_tr)):
            raise ParameterError(
                "amplitude_cm_s2",
                f"the run at {fk:g} Hz ended early ({status}): amplitude too large",
            )
        sl = slice(acc.size - n_fit, acc.size)
        r_in, th_in = fit_harmonic(t[sl], acc[sl] / 100.0, fk)
        r_out, th_out = fit_harmonic(t[sl], a_tr[sl], fk)
        rows.append(
            {
                "frequency_hz": float(fk),
                "amplitude_ratio": r_out / r_in,
                "phase_delay_deg": math.degrees(th_in - th_out),
                "status": status,
            }
        )
        if progress is not None:
            progress(len(rows), len(f), f"harmonic {fk:g} Hz")
    df = pd.DataFrame(rows)
    # phase delay continuous along increasing frequency, starting in (-180, 180]
    order = np.argsort(df["frequency_hz"].to_numpy())
    ph = np.radians(df["phase_delay_deg"].to_numpy()[order])
    ph = (ph + np.pi) % (2 * np.pi) - np.pi
    ph = np.unwrap(ph)
    out = np.empty_like(ph)
    out[order] = np.degrees(ph)
    df["phase_delay_deg"] = out
    return df


# ------------------------------------------------------------------------------------------
# Steady-state cornering of the model (docs/vehicles.md)
# ------------------------------------------------------------------------------------------
def _axle_capacity(w0: float, wtr: float, veh: Vehicle) -> float:
    """Peak lateral force [N] of one axle, D(W_in) + D(W_out) (eq. 9c), loads W0 -/+ Wtr/2
    (eqs. 13-14); a tyre whose load is <= 0 carries nothing (reading R3)."""
    ty = veh.tyre
    k = _tyre.newtons_per_unit(_tyre.LOAD_UNITS[ty.load_unit])
    total = 0.0
    for w in (w0 - 0.5 * wtr, w0 + 0.5 * wtr):
        if w > 0:
            wu = w / k
            total += max((ty.a1 * wu + ty.a2) * wu, 0.0) * k
    return total


def steady_state_cornering(vehicle: Any = "compact", max_acc_g: float = 2.0) -> dict:
    """Steady-state cornering of the model: static loads, understeer gradient, limits.

    - static tyre loads W0f, W0r (eq. 12); 2 (W0f + W0r) = (m1 + m2) g;
    - understeer gradient K = m2 / L (lr / Cf - lf / Cr) (linear bicycle model, SAE J670
      sign: K > 0 understeer) with the effective axle stiffnesses of
      :func:`axle_cornering_stiffness` (steering compliance of eq. 17 included) [deg/g];
      the characteristic speed sqrt(g L / K) (K > 0) or the critical speed (K < 0);
    - friction-limited lateral acceleration: the largest a_y for which each axle's peak force
      (eq. 9c at the loads W0 -/+ m2 a_y h0 / (2 d) of eqs. 13-14) carries its share
      m2 a_y lr / L (front), m2 a_y lf / L (rear) of eq. (11b), found on a 1e-4 g grid;
    - lift-off: the a_y at which the lighter axle's inner tyre unloads, 2 d W0 / (m2 h0);
    - static stability factor SSF = d / (2 h0) (the rigid-vehicle rollover threshold in g).

    Returns
    -------
    dict
        ``static_load_front_n``, ``static_load_rear_n``, ``weight_n``,
        ``understeer_gradient_deg_per_g``, ``characteristic_speed_kmh`` (or None),
        ``critical_speed_kmh`` (or None), ``friction_limit_m_s2``, ``lift_off_limit_m_s2``,
        ``lateral_limit_m_s2`` (the smaller), ``lateral_limit_in_g``, ``limited_by``
        (``"friction"`` or ``"lift-off"``),
        ``static_stability_factor``, ``cornering_stiffness_front_n_rad``, ``..._rear_n_rad``.
    """
    veh = _vehicle(vehicle)
    g, m2, h, d = _tyre.G, veh.m2, veh.h0, veh.d
    lf, lr = veh.lf, veh.lr
    L = lf + lr
    w0f, w0r = static_loads(veh.m1, m2, lf, lr)
    cf, cr = axle_cornering_stiffness(veh)
    k_us = m2 / L * (lr / cf - lf / cr)  # [rad/(m/s2)]
    k_deg_g = math.degrees(k_us * g)
    v_char = math.sqrt(L / k_us) * 3.6 if k_us > 0 else None
    v_crit = math.sqrt(-L / k_us) * 3.6 if k_us < 0 else None
    ays = np.arange(1, int(round(max_acc_g / 1e-4)) + 1) * 1e-4 * g
    limit = 0.0
    for ay in ays:
        wtr = m2 * ay * h / d
        if m2 * ay * lr / L > _axle_capacity(w0f, wtr, veh):
            break
        if m2 * ay * lf / L > _axle_capacity(w0r, wtr, veh):
            break
        limit = float(ay)
    lift = 2.0 * d * min(w0f, w0r) / (m2 * h) if h > 0 else math.inf
    return {
        "vehicle": veh.name,
        "static_load_front_n": w0f,
        "static_load_rear_n": w0r,
        "weight_n": (veh.m1 + m2) * g,
        "cornering_stiffness_front_n_rad": cf,
        "cornering_stiffness_rear_n_rad": cr,
        "understeer_gradient_deg_per_g": k_deg_g,
        "characteristic_speed_kmh": v_char,
        "critical_speed_kmh": v_crit,
        "friction_limit_m_s2": limit,
        "lift_off_limit_m_s2": lift,
        "lateral_limit_m_s2": min(limit, lift),
        "lateral_limit_in_g": min(limit, lift) / g,
        "limited_by": "lift-off" if lift <= limit else "friction",
        "static_stability_factor": d / (2.0 * h) if h > 0 else math.inf,
    }
