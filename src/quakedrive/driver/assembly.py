"""The driver's pieces assembled as the kernel must assemble them, on the linear bicycle car.

An executable specification of the kernel integration (docs/driver.md, section 9: the
compiled kernel follows it, with a timed delay history for its changing step), in plain Python
on a small car model so that it runs in a test:

- RK4 at a fixed step h; the driver's states z, delta_sw join the car's state;
- at stage 1 of step k the perceived channels (theta_near, theta_far and their rates at t_k)
  are written to the ring buffer (:func:`quakedrive.driver.law.ring_write`); every stage reads
  them at its own time minus tau (:func:`quakedrive.driver.law.ring_read`);
- detection (|a_TR| or |Y| beyond the thresholds) is checked at step ends; the driver starts at
  the first step boundary at or after detection + reaction time (quantised to h), where the
  integrated law is latched (phi0 = delta_sw, the perceived angles of that moment);
- before the start delta_sw = 0 exactly, so the run equals the open loop bit for bit;
- the driver is adapted to the car and the speed (:func:`quakedrive.driver.adapt.adapt_driver`)
  and its lead term reads the delayed angle *rates* from the ring buffer
  (:func:`quakedrive.driver.law.ring_read_rate`).

The car is the linear bicycle model of :mod:`quakedrive.driver.linear` (v, r, psi, Y) under a
transverse ground acceleration y''(t) (eq. 11b: m2 (v' + u r + y'') = Fyf + Fyr); the driver uses
the exact angles (D1) and the limits (D4)-(D5).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from quakedrive.driver import law
from quakedrive.driver.adapt import adapt_driver
from quakedrive.driver.linear import IDSW, IPSI, IR, IV, IY, IZ, _driver, closed_loop_matrices


def _setup(vehicle, driver, speed_kmh, t_end, h, y0):
    """The pieces of :func:`simulate_bicycle_driver`: driver, car rows v, r, psi, Y of the
    closed-loop matrix (delta_sw enters as an input), delay, speed, steps, ring buffer filled
    with the straight run's angles, state array, initial angles."""
    d = adapt_driver(_driver(driver), vehicle, speed_kmh)
    a0, _, tau = closed_loop_matrices(vehicle, d, speed_kmh)
    u = speed_kmh / 3.6
    if 0.0 < tau < h:
        raise ValueError("the step must not exceed the perception delay")
    n = int(math.ceil(t_end / h - 1e-9))
    buf = np.zeros((law.ring_slots(tau, h), 2 * law.NCHANNELS))
    x = np.zeros((n + 1, 6))
    x[0, IY] = y0
    th0 = law.near_far_angles(y0, 0.0, u, d.near_distance_m, d.far_time_s)
    law.ring_fill(buf, np.array(th0))
    return d, a0[:4, :], tau, u, n, buf, x, th0


def _lead(d, buf, s, ts, k, th_near, tau, h, u) -> float:
    """The lead term (D17) at stage time ts: delayed rates from the ring buffer."""
    if d.lead_time_s == 0.0:
        return 0.0
    if tau == 0.0:
        ydot = u * s[IPSI] + s[IV]
        rn, rf = law.near_far_rates(s[IY], ydot, s[IR], u, 0.0, d.near_distance_m, d.far_time_s)
    else:
        rn = law.ring_read_rate(buf, k, h, ts - tau, law.CH_NEAR)
        rf = law.ring_read_rate(buf, k, h, ts - tau, law.CH_FAR)
    return law.lead_term(rn, rf, th_near, d.k_far, d.k_near, d.k_int_1_s, d.lead_time_s)


def simulate_bicycle_driver(
    vehicle: Any,
    driver: Any,
    speed_kmh: float,
    t_end: float,
    h: float = 0.01,
    y0: float = 0.0,
    ground_acc: Callable[[float], float] | None = None,
    start_at_zero: bool = False,
    driver_on: bool = True,
) -> dict:
    """Run the linear car + the assembled driver; returns the histories and the start time.

    Parameters
    ----------
    vehicle, driver, speed_kmh
        As :func:`quakedrive.driver.linear.closed_loop_matrices`.
    t_end, h : float
        Duration and RK4 step [s]; h <= tau (or tau = 0).
    y0 : float
        Initial (and past) lateral offset [m]; the car has run straight there.
    ground_acc : callable, optional
        Transverse ground acceleration y''(t) [m/s2] (default: still ground).
    start_at_zero : bool
        The driver is active from t = 0 (no detection, no reaction time).
    driver_on : bool
        False: the open loop (the driver never starts).

    Returns
    -------
    dict
        ``t`` [s], ``x`` (N, 6) states v, r, psi, Y, z, delta_sw, ``a_tr`` [m/s2],
        ``t_detect_s`` and ``t_start_s`` (inf if never).
    """
    d, car, tau, u, n, buf, x, th0 = _setup(vehicle, driver, speed_kmh, t_end, h, y0)
    acc = ground_acc if ground_acc is not None else (lambda t: 0.0)
    a_tr = np.zeros(n + 1)
    t_detect = math.inf
    t_start = 0.0 if (start_at_zero and driver_on) else math.inf
    latch = (th0[0], th0[1], 0.0) if t_start == 0.0 else (0.0, 0.0, 0.0)
    phi_max, rate_max = d.max_steer_angle_rad, d.max_steer_rate_rad_s

    def perceived(s, ts, k):
        if tau == 0.0:
            return law.near_far_angles(s[IY], s[IPSI], u, d.near_distance_m, d.far_time_s)
        return (
            law.ring_read(buf, k, h, ts - tau, law.CH_NEAR),
            law.ring_read(buf, k, h, ts - tau, law.CH_FAR),
        )

    def rhs(s, ts, k, active):
        ds = np.zeros(6)
        ds[:4] = car @ s
        ds[IV] -= acc(ts)
        if active:
            tn, tf = perceived(s, ts, k)
            phi = law.limit_angle(
                law.two_point_command(
                    tn, tf, s[IZ], latch[0], latch[1], latch[2], d.k_far, d.k_near, d.k_int_1_s
                )
                + _lead(d, buf, s, ts, k, tn, tau, h, u),
                phi_max,
            )
            ds[IZ] = law.integrator_rate(tn, phi, phi_max, d.k_int_1_s)
            ds[IDSW] = law.neuromuscular_rate(phi, s[IDSW], d.neuromuscular_lag_s, rate_max)
        return ds

    for k in range(n + 1):
        tk = k * h
        s = x[k]
        ydot = u * s[IPSI] + s[IV]  # (6b), linear
        rn, rf = law.near_far_rates(s[IY], ydot, s[IR], u, 0.0, d.near_distance_m, d.far_time_s)
        tn, tf = law.near_far_angles(s[IY], s[IPSI], u, d.near_distance_m, d.far_time_s)
        law.ring_write(buf, k, law.CH_NEAR, tn, rn)
        law.ring_write(buf, k, law.CH_FAR, tf, rf)
        a_tr[k] = (car[IV] @ s) + u * s[IR]  # (21): v' + u r + y'' = (Fyf + Fyr)/m2
        if driver_on and not start_at_zero:
            t_detect = law.detect(
                tk, a_tr[k], s[IY], d.threshold_acc_m_s2, d.threshold_offset_m, t_detect
            )
            t_go = law.start_time(t_detect, math.inf, d.reaction_time_s)
            if t_start == math.inf and tk >= t_go - 1e-12:
                t_start = tk  # latched at this step boundary
                latch = (*perceived(s, tk, k), s[IDSW])
        if k == n:
            break
        active = tk >= t_start
        k1 = rhs(s, tk, k, active)
        k2 = rhs(s + 0.5 * h * k1, tk + 0.5 * h, k, active)
        k3 = rhs(s + 0.5 * h * k2, tk + 0.5 * h, k, active)
        k4 = rhs(s + h * k3, tk + h, k, active)
        x[k + 1] = s + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return {
        "t": np.arange(n + 1) * h,
        "x": x,
        "a_tr": a_tr,
        "t_detect_s": t_detect,
        "t_start_s": t_start,
    }
