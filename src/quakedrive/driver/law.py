"""The driver's steering law as small scalar ``@njit`` functions (the kernel will inline them).

Two-point visual control (Salvucci & Gray 2004) on a straight road whose lane centre is Y = 0,
with a true perception delay, a neuromuscular lag, steering-angle and -rate limits, and a
detection + reaction-time start.  Steering-wheel angles throughout; the road-wheel steer is
the steering-wheel angle over the steering ratio and *adds* to the compliance steer of
eq. (17) (:func:`steer_residual`).  docs/driver.md gives the equations and their sources.

The law in rate form (Salvucci & Gray 2004)::

    dphi/dt = k_far dtheta_far/dt + k_near dtheta_near/dt + k_I theta_near

is integrated once, from the moment t0 the driver starts (phi = phi0 then)::

    phi = phi0 + k_far (theta_far - theta_far0) + k_near (theta_near - theta_near0) + k_I z,
    dz/dt = theta_near,

with every theta the *perceived* angle theta(t - tau) (:func:`ring_read`).  The arm follows phi
through a first-order lag with the rate limit (:func:`neuromuscular_rate`); phi is limited to
the angle limit (:func:`limit_angle`), and z stops integrating while phi is held at the limit
(anti-windup, :func:`integrator_rate`).

Ring buffer (the delay history).  ``buf`` is a float64 array (n_slots, 2 n_channels) allocated
once per case by the caller (:func:`ring_slots` gives n_slots): sample k (time k h) of channel
c is ``buf[k % n_slots, 2 c]`` (value) and ``buf[k % n_slots, 2 c + 1]`` (its time derivative).
:func:`ring_read` interpolates between two samples by the cubic Hermite polynomial (error
O(h^4), consistent with RK4); before t = 0 the history is constant, the value at t = 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: channels of the perceived quantities in the ring buffer
CH_NEAR = 0
CH_FAR = 1
NCHANNELS = 2


# -- geometry: what the driver sees ------------------------------------------------------
@njit(cache=True)
def far_distance(u: float, far_time_s: float, near_distance_m: float) -> float:
    """Far-point distance max(|u| T_far, D_near) [m] (never nearer than the near point)."""
    return max(abs(u) * far_time_s, near_distance_m)


@njit(cache=True)
def point_angle(y: float, psi: float, distance_m: float) -> float:
    """Visual angle of a lane-centre point ``distance_m`` ahead, from the heading [rad].

    theta = arctan(-Y / D) - psi: the point (D, 0) on the lane centre (Y = 0) seen from the
    driver at (0, Y) heading psi (road axes, Y and psi positive to the left, ISO 8855).
    Positive theta: the point is to the left, the driver steers left.  The driver's eye is
    taken at the centre of gravity.
    """
    return math.atan(-y / distance_m) - psi


@njit(cache=True)
def point_angle_rate(
    y: float, y_dot: float, r: float, distance_m: float, distance_dot: float
) -> float:
    """d theta/dt of :func:`point_angle` [rad/s]: (Y D' - Y' D)/(D^2 + Y^2) - r."""
    return (y * distance_dot - y_dot * distance_m) / (distance_m * distance_m + y * y) - r


@njit(cache=True)
def near_far_angles(y: float, psi: float, u: float, near_distance_m: float, far_time_s: float):
    """(theta_near, theta_far) [rad] of the two points (Salvucci & Gray 2004)."""
    df = far_distance(u, far_time_s, near_distance_m)
    return point_angle(y, psi, near_distance_m), point_angle(y, psi, df)


@njit(cache=True, forceinline=True)
def near_far_rates(y, y_dot, r, u, u_dot, near_distance_m, far_time_s):
    """(dtheta_near/dt, dtheta_far/dt) [rad/s]; the far distance moves with u (u_dot)."""
    df = far_distance(u, far_time_s, near_distance_m)
    dfd = 0.0
    if abs(u) * far_time_s > near_distance_m:
        dfd = far_time_s * u_dot if u >= 0.0 else -far_time_s * u_dot
    return (
        point_angle_rate(y, y_dot, r, near_distance_m, 0.0),
        point_angle_rate(y, y_dot, r, df, dfd),
    )


@njit(cache=True, forceinline=True)
def near_far_state(y, psi, u, y_dot, r, u_dot, near_distance_m, far_time_s):
    """(theta_near, dtheta_near/dt, theta_far, dtheta_far/dt) [rad, rad/s] of a state:
    :func:`near_far_angles` and :func:`near_far_rates` together, in the order of a delay
    sample (``kernel._delay_read`` returns the same four)."""
    thn, thf = near_far_angles(y, psi, u, near_distance_m, far_time_s)
    rn, rf = near_far_rates(y, y_dot, r, u, u_dot, near_distance_m, far_time_s)
    return thn, rn, thf, rf


# -- the delay: ring buffer --------------------------------------------------------------
def ring_slots(delay_s: float, h: float) -> int:
    """Slots the ring buffer needs for a delay ``delay_s`` at step ``h`` [s]: ceil(tau/h) + 2.

    The read at the last RK4 stage (t + h - tau) needs samples back to t - tau, i.e.
    ceil(tau/h) + 1 samples behind the newest; one more slot is kept free for the write.
    """
    if not (h > 0 and math.isfinite(h)):
        raise ValueError("step must be > 0")
    if delay_s < 0:
        raise ValueError("delay must be >= 0")
    return int(math.ceil(delay_s / h - 1e-9)) + 2


@njit(cache=True)
def ring_fill(buf: np.ndarray, values: np.ndarray) -> None:
    """Every slot = the constant history ``values`` (per channel), derivative 0."""
    for k in range(buf.shape[0]):
        for c in range(values.shape[0]):
            buf[k, 2 * c] = values[c]
            buf[k, 2 * c + 1] = 0.0


@njit(cache=True)
def ring_write(buf: np.ndarray, k: int, channel: int, value: float, rate: float) -> None:
    """Store sample k (time k h) of ``channel``: value and its time derivative."""
    s = k % buf.shape[0]
    buf[s, 2 * channel] = value
    buf[s, 2 * channel + 1] = rate


@njit(cache=True)
def hermite(y0: float, d0: float, y1: float, d1: float, h: float, x: float) -> float:
    """Cubic Hermite interpolant on [0, h] at x (values y, derivatives d at both ends)."""
    s = x / h
    s2 = s * s
    s3 = s2 * s
    return (
        (2.0 * s3 - 3.0 * s2 + 1.0) * y0
        + (s3 - 2.0 * s2 + s) * h * d0
        + (-2.0 * s3 + 3.0 * s2) * y1
        + (s3 - s2) * h * d1
    )


@njit(cache=True)
def _ring_locate(n: int, k_newest: int, h: float, t_query: float):
    """Where ``t_query`` lies in the ring: (case, slot a, slot b, offset from sample a [s]);
    case 0 the constant history (t <= 0), 1 the newest sample, 2 between slots a and b,
    3 outside the stored window."""
    if t_query <= 0.0:
        return 0, 0, 0, 0.0
    x = t_query / h
    j = int(math.floor(x))
    if j == k_newest and x - j < 1e-9:
        return 1, j % n, j % n, 0.0
    if j + 1 > k_newest or j < k_newest - n + 1:
        return 3, 0, 0, 0.0
    return 2, j % n, (j + 1) % n, t_query - j * h


@njit(cache=True)
def ring_read(buf: np.ndarray, k_newest: int, h: float, t_query: float, channel: int) -> float:
    """Value of ``channel`` at ``t_query`` [s] from the samples up to ``k_newest``.

    t_query <= 0: the constant history (sample 0).  Otherwise the cubic Hermite interpolant
    between samples j = floor(t_query/h) and j + 1.  Returns NaN when t_query lies outside
    the stored window (newer than sample k_newest, or overwritten): a delay shorter than
    the step, or a buffer too small, is then never silent.
    """
    case, a, b, dx = _ring_locate(buf.shape[0], k_newest, h, t_query)
    c = 2 * channel
    if case == 0:
        return buf[0, c]
    if case == 1:
        return buf[a, c]
    if case == 3:
        return math.nan
    return hermite(buf[a, c], buf[a, c + 1], buf[b, c], buf[b, c + 1], h, dx)


@njit(cache=True)
def hermite_rate(y0: float, d0: float, y1: float, d1: float, h: float, x: float) -> float:
    """Time derivative of :func:`hermite` at x (error O(h^3))."""
    s = x / h
    s2 = s * s
    return (
        (6.0 * s2 - 6.0 * s) * y0 / h
        + (3.0 * s2 - 4.0 * s + 1.0) * d0
        + (-6.0 * s2 + 6.0 * s) * y1 / h
        + (3.0 * s2 - 2.0 * s) * d1
    )


@njit(cache=True)
def ring_read_rate(buf: np.ndarray, k_newest: int, h: float, t_query: float, channel: int):
    """Time derivative of ``channel`` at ``t_query`` [1/s], as :func:`ring_read` (the stored
    rate at a sample, the derivative of the Hermite interpolant between samples; 0 in the
    constant history before t = 0; NaN outside the stored window)."""
    case, a, b, dx = _ring_locate(buf.shape[0], k_newest, h, t_query)
    c = 2 * channel
    if case == 0:
        return 0.0
    if case == 1:
        return buf[a, c + 1]
    if case == 3:
        return math.nan
    return hermite_rate(buf[a, c], buf[a, c + 1], buf[b, c], buf[b, c + 1], h, dx)


# -- the law -------------------------------------------------------------------------------
@njit(cache=True)
def lead_term(rate_near, rate_far, th_near, k_far, k_near, k_int, lead_s) -> float:
    """The driver's lead T_L (k_far theta_far' + k_near theta_near' + k_I theta_near) [rad]:
    T_L times the rate of the integrated law (McRuer's (1 + T_L s), docs/driver.md D14-D17),
    on the perceived (delayed) angles and rates."""
    return lead_s * (k_far * rate_far + k_near * rate_near + k_int * th_near)


@njit(cache=True)
def two_point_command(th_near, th_far, z, th_near0, th_far0, phi0, k_far, k_near, k_int) -> float:
    """Steering-wheel command phi [rad], the integrated two-point law (module docstring)."""
    return phi0 + k_far * (th_far - th_far0) + k_near * (th_near - th_near0) + k_int * z


@njit(cache=True)
def limit_angle(phi: float, max_angle: float) -> float:
    """phi clipped to [-max_angle, max_angle] [rad]."""
    return min(max(phi, -max_angle), max_angle)


@njit(cache=True)
def integrator_rate(th_near: float, phi: float, max_angle: float, k_int: float) -> float:
    """dz/dt = theta_near, but 0 while phi is at the limit and theta_near pushes further."""
    push = k_int * th_near
    if (phi >= max_angle and push > 0.0) or (phi <= -max_angle and push < 0.0):
        return 0.0
    return th_near


@njit(cache=True)
def neuromuscular_rate(phi: float, delta_sw: float, lag_s: float, max_rate: float) -> float:
    """d delta_sw/dt = (phi - delta_sw)/T_N, limited to +-max_rate [rad/s]."""
    rate = (phi - delta_sw) / lag_s
    return min(max(rate, -max_rate), max_rate)


@njit(cache=True)
def road_wheel_steer(delta_sw: float, steering_ratio: float) -> float:
    """Road-wheel steer the driver applies, delta_sw / i_s [rad]."""
    return delta_sw / steering_ratio


@njit(cache=True)
def steer_residual(
    delta: float, delta_driver: float, sat11: float, sat12: float, k_st: float
) -> float:
    """Residual of the front steer with the driver: delta_d + (SAT11 + SAT12)/Kst - delta.

    Eq. (17) with the steering wheel held at delta_d i_s by the driver: the wheels turn by the
    driver's road-wheel steer plus the compliance twist of the column.  delta_d = 0 (open loop
    or before the reaction) gives eq. (17) exactly (0.0 + x == x).
    """
    return delta_driver + (sat11 + sat12) / k_st - delta


@njit(cache=True)
def detect(
    t: float, a_tr: float, y: float, thr_acc: float, thr_offset: float, t_detect: float
) -> float:
    """Detection time [s]: ``t`` when |a_TR| >= thr_acc or |Y| >= thr_offset first happens.

    Pass the current ``t_detect`` (inf until detection); returns it unchanged once set.
    """
    if t_detect < math.inf:
        return t_detect
    if abs(a_tr) >= thr_acc or abs(y) >= thr_offset:
        return t
    return math.inf


@njit(cache=True)
def start_time(t_detect: float, t_warning: float, reaction_s: float) -> float:
    """First response [s]: reaction time after the earlier of detection and warning."""
    return min(t_detect, t_warning) + reaction_s
