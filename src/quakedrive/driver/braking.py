"""Braking on an early warning: scenario, wheel slip, combined slip, low-speed regularisation.

The scenario (:class:`BrakingScenario`): a warning at ``warning_time_s`` (an earthquake early
warning some seconds before the strong shaking); the driver brakes after their reaction time
(:attr:`quakedrive.driver.DriverParams.reaction_time_s`, Green 2000) at a deceleration demand
``decel_g`` [g], down to ``target_speed_kmh`` (0: a stop).

Wheel slip (quasi-static).  The driver + brake system is taken as an ideal regulator of the
deceleration: the demanded braking force is shared among the wheels in proportion to their
current loads W_ij (eq. 15) -- the ideal brake distribution, equal friction use on every
wheel (Wong 2001, ch. 3) -- and each wheel runs at the slip ratio that makes the longitudinal
Magic Formula (eq. 10) deliver its share (:func:`slip_for_force`, the exact inverse of
eq. 10 on its rising branch).  The wheel's spin dynamics are left out: with a wheel inertia
of about 1 kg m2 and radius 0.3 m, the slip settles in I_w u/(R^2 dFx/ds) ~ 15 ms at
100 km/h, shorter at lower speed, so the slip follows the demand within an RK4 step.  A share
above the peak D (eq. 10c) is held at the peak slip and flagged (the demand is not met).

Combined slip: the friction ellipse (Wong 2001, sect. 1.4; Pacejka 2006, sect. 4.3.2), the
lateral force of eq. (9) scaled by sqrt(1 - (Fx/Dx)^2) with Dx the longitudinal peak
(:func:`friction_ellipse`); Fx = 0 (the paper's runs) leaves eq. (9) unchanged.

Low speed: :func:`smooth_floor` replaces a speed in a denominator (eqs. 18, 19) by
(x^2 + eps^2)/(2 eps) below ``eps`` (exact above it, C1 at eps, eps/2 at 0), and the brake
demand fades as a x (2 - x), x = (u - u_target)/eps, over the last ``eps`` of speed
(:func:`brake_fade`), so the car stops without reversing and the brake holds it at rest.
The kernel uses :func:`brake_fade` and :data:`BRAKE_FADE_SPEED` itself.
:func:`min_regularisation_speed` gives the smallest eps for which RK4 at a step h stays
stable at standstill.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from quakedrive.errors import ParameterError
from quakedrive.tyre import (
    G,
    longitudinal_coefficients,
    mf_phase,
    newtons_per_unit,
    peak_phase,
)

#: RK4's stability limit on the negative real axis, |lambda h| <= 2.785
RK4_REAL_LIMIT = 2.785293563405282


@dataclass(frozen=True)
class BrakingScenario:
    """An early warning and the braking it triggers.

    Attributes
    ----------
    warning_time_s : float
        Time of the warning [s] from the start of the record (>= 0).
    decel_g : float
        Deceleration demand [g] (0 < a <= 1.5).
    target_speed_kmh : float
        Speed the driver brakes down to [km/h] (>= 0; 0 = a stop).
    """

    warning_time_s: float = 0.0
    decel_g: float = 0.3
    target_speed_kmh: float = 0.0

    def __post_init__(self) -> None:
        for name in ("warning_time_s", "decel_g", "target_speed_kmh"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(name, f"expected a finite number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.warning_time_s < 0:
            raise ParameterError("warning_time_s", "must be >= 0 s")
        if not 0 < self.decel_g <= 1.5:
            raise ParameterError("decel_g", f"must be in (0, 1.5] g, got {self.decel_g}")
        if self.target_speed_kmh < 0:
            raise ParameterError("target_speed_kmh", "must be >= 0 km/h")

    @property
    def decel_m_s2(self) -> float:
        """Deceleration demand [m/s2]."""
        return self.decel_g * G

    @classmethod
    def from_dict(cls, data: dict, source: str | None = None) -> BrakingScenario:
        """From a ``[scenario]`` table (keys: the fields); errors name the key (and ``source``).

        Example: ``[scenario]`` with ``warning_time_s = 5.0``, ``decel_g = 0.3``.
        """
        from dataclasses import fields

        from quakedrive.errors import InputError

        if not isinstance(data, dict):
            raise InputError(source, "expected a table [scenario]", key="scenario")
        names = {f.name for f in fields(cls)}
        for k in data:
            if k not in names:
                msg = f"unknown scenario key {k!r} (known: {', '.join(sorted(names))})"
                raise InputError(source, msg, key=f"scenario.{k}")
        try:
            return cls(**data)
        except ParameterError as err:
            raise InputError(source, err.message, key=f"scenario.{err.name}") from None


def kernel_parameters(braking: Any, driver: Any, slip_ratio: float = 0.0) -> np.ndarray:
    """The kernel's braking parameters ``bp`` = (t_brake [s], a [m/s2], u_target [m/s]).

    ``braking``: None (then (inf, 0, 0): no braking), a :class:`BrakingScenario` or a dict
    of its fields; t_brake = ``warning_time_s`` + the ``reaction_time_s`` of ``driver``
    (:func:`quakedrive.driver.get_driver`: a name, file, dict or DriverParams; Green 2000).
    Errors (:class:`~quakedrive.errors.ParameterError`) name the key: ``braking`` without a
    driver, ``braking.<field>``, or the vehicle's fixed ``slip_ratio`` != 0 (braking sets
    each wheel's slip itself).
    """
    from quakedrive.driver.params import get_driver

    drv = get_driver(driver)
    if braking is None:
        return np.array([np.inf, 0.0, 0.0])
    if isinstance(braking, dict):
        names = set(BrakingScenario.__dataclass_fields__)
        for key in braking:
            if key not in names:
                msg = f"unknown key (known: {', '.join(sorted(names))})"
                raise ParameterError(f"braking.{key}", msg)
        try:
            braking = BrakingScenario(**braking)
        except ParameterError as err:
            raise ParameterError(f"braking.{err.name}", err.message) from None
    if not isinstance(braking, BrakingScenario):
        msg = f"expected a BrakingScenario or a dict of its fields, got {braking!r}"
        raise ParameterError("braking", msg)
    if drv is None:
        msg = "braking needs a driver (their reaction time): give driver=NAME|FILE"
        raise ParameterError("braking", msg)
    if slip_ratio != 0.0:
        msg = f"braking sets each wheel's slip: the fixed slip_ratio must be 0, got {slip_ratio:g}"
        raise ParameterError("braking", msg)
    t_brake = braking.warning_time_s + drv.reaction_time_s
    return np.array([t_brake, braking.decel_m_s2, braking.target_speed_kmh / 3.6])


# -- low speed -----------------------------------------------------------------------------
@njit(cache=True)
def smooth_floor(x: float, eps: float) -> float:
    """|x| for |x| >= eps, else (x^2 + eps^2)/(2 eps): a C1 floor at eps/2 [unit of x]."""
    a = abs(x)
    if a >= eps:
        return a
    return (x * x + eps * eps) / (2.0 * eps)


@njit(cache=True)
def body_slip_regularised(u: float, v: float, eps: float) -> float:
    """Body slip angle arctan(v / smooth_floor(u)) [rad]: eq. (19a), finite at u = 0."""
    return math.atan(v / smooth_floor(u, eps))


def min_regularisation_speed(vehicle: Any, h: float, margin: float = 1.5) -> float:
    """Smallest eps [m/s] keeping RK4 at step ``h`` stable at standstill, times ``margin``.

    At u = 0 the linear tyre forces are -K (v, r)/f with f = smooth_floor(0) = eps/2 and
    K = [[Cf + Cr, Cf lf - Cr lr], [Cf lf - Cr lr, Cf lf^2 + Cr lr^2]]: the eigenvalues of
    -M^-1 K / f (M = diag(m2, Iz)) must satisfy |lambda| h <= 2.785 (RK4 on the real axis),
    i.e. eps >= 2 h lambda_max(M^-1 K) / 2.785.
    """
    from quakedrive.analysis import axle_cornering_stiffness
    from quakedrive.vehicle import get_vehicle

    if not (math.isfinite(h) and h > 0):
        raise ParameterError("h", f"must be > 0 s, got {h}")
    veh = get_vehicle(vehicle)
    cf, cr = axle_cornering_stiffness(veh)
    lf, lr = veh.lf, veh.lr
    k = np.array([[cf + cr, cf * lf - cr * lr], [cf * lf - cr * lr, cf * lf**2 + cr * lr**2]])
    lam = np.max(np.abs(np.linalg.eigvals(np.diag([1 / veh.m2, 1 / veh.iz]) @ k)))
    return float(margin * 2.0 * h * lam / RK4_REAL_LIMIT)


# -- the demand ----------------------------------------------------------------------------
#: eps [m/s] of the fade of the demand (D10): the last 0.5 m/s (1.8 km/h) above the target
BRAKE_FADE_SPEED = 0.5
#: a car slower than this relative to the road [m/s] (0.18 km/h) has stopped (``t_stop_s``)
STOP_SPEED = 0.05


@njit(cache=True)
def brake_fade(u: float, u_target: float, decel: float, eps: float) -> float:
    """The demand of a braking driver at speed ``u`` [m/s] (D10), without the timing [m/s2].

    ``decel`` while u - u_target >= eps, then faded as a x (2 - x), x = (u - u_target)/eps
    (C1 at x = 1, slope 2 a/eps at x = 0), so that the car reaches the target without a kink
    in the deceleration, and 0 below the target.  A stop (``u_target`` = 0) is held: for
    u < 0 the demand is a x (2 - |x|) (negative, down to -``decel``): the pedal stays pressed
    and the brake resists the car rolling backwards as it resisted it rolling forwards.
    """
    x = (u - u_target) / eps
    if x >= 1.0:
        return decel
    if x > 0.0:
        return decel * x * (2.0 - x)
    if u_target != 0.0 or x == 0.0:
        return 0.0
    if x <= -1.0:
        return -decel
    return decel * x * (2.0 + x)


@njit(cache=True)
def brake_demand(
    t: float, t_brake: float, u: float, u_target: float, decel: float, eps: float
) -> float:
    """Deceleration demand [m/s2]: 0 before ``t_brake`` [s], then :func:`brake_fade` (D10)."""
    if t < t_brake:
        return 0.0
    return brake_fade(u, u_target, decel, eps)


@njit(cache=True)
def wheel_brake_force(demand_n: float, w_wheel: float, w_total: float) -> float:
    """Share of the braking force of one wheel, ideal distribution demand W_ij/sum W [N]."""
    if w_wheel <= 0.0 or w_total <= 0.0:
        return 0.0
    return demand_n * w_wheel / w_total


# -- slip: the inverse of eq. (10) ---------------------------------------------------------
@njit(cache=True)
def slip_for_force(
    fx_n: float,
    w_n: float,
    b1: float,
    b2: float,
    b3: float,
    b4: float,
    b5: float,
    c: float = 1.65,
    e: float = 0.0,
    load_unit: int = 0,
):
    """Slip ratio at which eq. (10) gives ``fx_n`` [N] on its rising branch, and a flag.

    E = 0: the closed form s = tan(arcsin(Fx/D)/C)/B; E != 0: bisection on
    [0, s_peak] (the phase of eq. 8a is monotone for E < 1).  Returns ``(s, saturated)``:
    |Fx| >= D (eq. 10c) gives the peak slip and saturated = 1.  Negative Fx (braking) gives
    negative s.  Zero load: (0, 1) -- no force can be delivered.
    """
    if w_n <= 0.0:
        return 0.0, 1.0
    if fx_n == 0.0:
        return 0.0, 0.0
    k = newtons_per_unit(load_unit)
    b, c_, d, _ = longitudinal_coefficients(w_n / k, b1, b2, b3, b4, b5, c)
    sign = 1.0 if fx_n > 0.0 else -1.0
    target = abs(fx_n) / (d * k)  # fraction of the peak
    phi_pk = peak_phase(c_)
    if target >= 1.0:
        target = 1.0
        sat = 1.0
    else:
        sat = 0.0
    if e == 0.0:
        s = math.tan(math.asin(target) / c_) / b
        return sign * s, sat
    # bisection on the phase: find s with sin(C atan(phase(s))) = target, phase <= phi_pk
    lo, hi = 0.0, 1.0
    while mf_phase(hi, b, e) < phi_pk and hi < 1e6:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        ph = mf_phase(mid, b, e)
        if ph > phi_pk or math.sin(c_ * math.atan(ph)) > target:
            hi = mid
        else:
            lo = mid
        if hi - lo <= 1e-15 * hi:
            break
    return sign * 0.5 * (lo + hi), sat


@njit(cache=True)
def longitudinal_peak(w_n, b1, b2, b3, b4, b5, c=1.65, load_unit=0) -> float:
    """Peak longitudinal force D (eq. 10c) [N]; 0 when unloaded."""
    if w_n <= 0.0:
        return 0.0
    k = newtons_per_unit(load_unit)
    w = w_n / k
    return (b1 * w + b2) * w * k


@njit(cache=True)
def friction_ellipse(fx_n: float, fy0_n: float, dx_n: float) -> float:
    """Lateral force under braking, Fy0 sqrt(1 - (Fx/Dx)^2) [N] (0 at or beyond the peak)."""
    if dx_n <= 0.0:
        return 0.0
    q = fx_n / dx_n
    if q * q >= 1.0:
        return 0.0
    return fy0_n * math.sqrt(1.0 - q * q)


# -- closed forms and a reference run ------------------------------------------------------
def stopping_distance(u0_m_s: float, decel_m_s2: float, reaction_s: float) -> float:
    """Ideal stop: reaction distance u0 t_r plus u0^2/(2 a) [m]."""
    return u0_m_s * reaction_s + u0_m_s**2 / (2.0 * decel_m_s2)


def simulate_straight_braking(
    vehicle: Any,
    scenario: BrakingScenario,
    reaction_s: float,
    speed_kmh: float,
    h: float = 0.01,
    eps: float = 0.5,
    t_end: float | None = None,
) -> dict:
    """Straight-line braking on still ground, RK4 on (u, X), numpy: a check of the pieces.

    Per step: demand (:func:`brake_demand`) -> wheel shares by the loads of eqs. (12)-(14)
    with the pitch load transfer of the decelerating car (a_LT = -demand, eq. 13) -> slip
    (:func:`slip_for_force`) -> Fx by eq. (10) (:func:`quakedrive.tyre.longitudinal_force`)
    -> u' = sum Fx / m2 (eq. 11a without lateral motion).  Returns ``t``, ``u``, ``x``, the
    largest slip and whether any wheel saturated.
    """
    from quakedrive.tyre import LOAD_UNITS, longitudinal_force
    from quakedrive.vehicle import get_vehicle

    veh = get_vehicle(vehicle)
    ty = veh.tyre
    m2, m1, lf, lr, h0 = veh.m2, veh.m1, veh.lf, veh.lr, veh.h0
    unit = LOAD_UNITS[ty.load_unit]
    co = (ty.b1, ty.b2, ty.b3, ty.b4, ty.b5, ty.c_long, ty.e_long)
    wb = lf + lr
    w0f = 0.5 * m2 * G * lr / wb + m1 * G / 4.0  # (12a)
    w0r = 0.5 * m2 * G * lf / wb + m1 * G / 4.0  # (12b)
    u0 = speed_kmh / 3.6
    t_brake = scenario.warning_time_s + reaction_s
    u_t = scenario.target_speed_kmh / 3.6
    a = scenario.decel_m_s2
    if t_end is None:
        t_end = t_brake + u0 / a + 5.0
    n = int(math.ceil(t_end / h))
    t = np.arange(n + 1) * h
    state = np.zeros((n + 1, 2))
    state[0] = (u0, 0.0)
    smax, sat_any = 0.0, False

    def rhs(ti, s):
        nonlocal smax, sat_any
        dem = brake_demand(ti, t_brake, s[0], u_t, a, eps)
        wtp = m2 * (-dem) * h0 / wb  # (13): a_LT = -demand
        wf, wr = w0f + wtp / 2.0, w0r - wtp / 2.0  # (14): the front gains load
        total = 2 * (wf + wr)
        fx = 0.0
        for w in (wf, wf, wr, wr):
            share = -wheel_brake_force(m2 * dem, w, total)
            slip, sat = slip_for_force(share, w, *co[:6], co[6], unit)
            smax, sat_any = max(smax, abs(slip)), sat_any or sat > 0
            fx += longitudinal_force(slip, w, *co, unit)
        return np.array([fx / m2, s[0]])

    for k in range(n):
        s, tk = state[k], t[k]
        k1 = rhs(tk, s)
        k2 = rhs(tk + h / 2, s + h / 2 * k1)
        k3 = rhs(tk + h / 2, s + h / 2 * k2)
        k4 = rhs(tk + h, s + h * k3)
        state[k + 1] = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return {"t": t, "u": state[:, 0], "x": state[:, 1], "max_slip": smax, "saturated": sat_any}
