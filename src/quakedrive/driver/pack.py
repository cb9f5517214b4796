"""The driver's parameters packed for the kernel: one float64 row per case (indices ``D_*``).

The compiled kernel (:func:`quakedrive.kernel.run_case`) reads the driver from a row of
:data:`ND` floats.  The gains and the lead depend on the vehicle and the speed (the crossover
adaptation, :func:`quakedrive.driver.adapt.adapt_driver`), so every case has its own row; the
adaptation runs here, in Python, once per distinct (driver, vehicle, speed) of the process
(:func:`adapted_driver`).  The row also carries the lane and the
vehicle's footprint, which the kernel's lane-departure monitor needs in the open loop too.

Angles and rates in rad and rad/s (steering-wheel angles), times in s.  ``D_ACTIVE`` = 0: no
driver (the open loop); the kernel then skips every driver computation and the driver slots
are not read.

Adaptation below :data:`MIN_ADAPT_SPEED_KMH`: the crossover design needs a car whose steering
moves it sideways; below 5 km/h the driver keeps the gains and lead of 5 km/h (at walking pace
the same gains give a smaller loop gain, so the loop is less aggressive, never more).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np

from quakedrive.driver.adapt import adapt_driver
from quakedrive.driver.params import DriverParams
from quakedrive.errors import ParameterError

(
    D_ACTIVE,  # 1.0: a driver steers, 0.0: the open loop
    D_NEAR,  # near-point distance D_n [m] (D1)
    D_FAR_T,  # far-point time headway T_far [s] (D1)
    D_KFAR,  # k_far [-] (D3), adapted
    D_KNEAR,  # k_near [-] (D3), adapted
    D_KINT,  # k_I [1/s] (D3), adapted
    D_LEAD,  # lead T_L [s] (D17), adapted
    D_TAU,  # perception delay tau [s]
    D_TN,  # neuromuscular lag T_N [s] (D5)
    D_PHIMAX,  # steering-wheel angle limit [rad] (D4)
    D_RATEMAX,  # steering-wheel rate limit [rad/s] (D5)
    D_RATIO,  # steering ratio i_s [-] (D6)
    D_REACT,  # reaction time [s] (D9)
    D_THR_ACC,  # detection threshold on |a_TR| [m/s2] (D8)
    D_THR_Y,  # detection threshold on |Y| [m] (D8)
    D_T_WARN,  # warning time t_w [s] (D9), inf: no warning
    D_LANE_HALF,  # half the lane width [m]
    D_HALF_W,  # half the vehicle's overall width [m]
    D_FRONT,  # body extent ahead of the c.g. [m]
    D_REAR,  # body extent behind the c.g. [m]
    D_Y0,  # initial lateral offset of the c.g. from the lane centre [m] (run straight there)
) = range(21)
ND = 21

#: below this speed [km/h] the driver adapts as at this speed (module docstring)
MIN_ADAPT_SPEED_KMH = 5.0


@lru_cache(maxsize=4096)
def _adapt_cached(driver: DriverParams, vehicle: Any, speed_kmh: float) -> DriverParams:
    return adapt_driver(driver, vehicle, speed_kmh)


def adapted_driver(driver: DriverParams, vehicle: Any, speed_kmh: float) -> DriverParams:
    """``driver`` adapted to ``vehicle`` at ``speed_kmh`` (at :data:`MIN_ADAPT_SPEED_KMH` below
    it), cached by (driver, vehicle, speed): the design costs about 25 ms and a sweep has few
    distinct pairs.  Both are frozen dataclasses, so equal values share one entry."""
    return _adapt_cached(driver, vehicle, max(float(speed_kmh), MIN_ADAPT_SPEED_KMH))


def pack_driver_row(
    driver: DriverParams | None,
    vehicle: Any,
    lane_width_m: float,
    warning_time_s: float = math.inf,
    initial_offset_m: float = 0.0,
) -> np.ndarray:
    """One kernel row (:data:`ND`,) of an already adapted ``driver`` (None: the open loop).

    ``vehicle`` is a :class:`quakedrive.vehicle.Vehicle` (its footprint,
    :func:`quakedrive.vehicle.body_extents`; a vehicle wider than the lane is out of it from
    the start, no error: the open loop accepts any vehicle); ``initial_offset_m`` [m] starts
    the car off the lane centre, having run straight there (0: the paper's runs).
    """
    from quakedrive.vehicle import body_extents

    if not (math.isfinite(lane_width_m) and lane_width_m > 0):
        raise ParameterError("lane_width_m", f"must be > 0 m, got {lane_width_m}")
    if not math.isfinite(initial_offset_m):
        raise ParameterError("initial_offset_m", f"must be finite, got {initial_offset_m}")
    if math.isnan(warning_time_s) or warning_time_s < 0:
        raise ParameterError("warning_time_s", f"must be >= 0 s (inf: none), got {warning_time_s}")
    front, rear = body_extents(vehicle)
    row = np.zeros(ND)
    row[D_T_WARN] = math.inf
    row[D_LANE_HALF] = 0.5 * lane_width_m
    row[D_HALF_W] = 0.5 * vehicle.width
    row[D_FRONT] = front
    row[D_REAR] = rear
    row[D_Y0] = initial_offset_m
    if driver is None:
        return row
    if driver.adaptation != "fixed":
        raise ParameterError(
            "driver", "adapt the driver (driver.adapt.adapt_driver) before packing"
        )
    row[D_ACTIVE] = 1.0
    row[D_NEAR] = driver.near_distance_m
    row[D_FAR_T] = driver.far_time_s
    row[D_KFAR] = driver.k_far
    row[D_KNEAR] = driver.k_near
    row[D_KINT] = driver.k_int_1_s
    row[D_LEAD] = driver.lead_time_s
    row[D_TAU] = driver.perception_delay_s
    row[D_TN] = driver.neuromuscular_lag_s
    row[D_PHIMAX] = driver.max_steer_angle_rad
    row[D_RATEMAX] = driver.max_steer_rate_rad_s
    row[D_RATIO] = driver.steering_ratio
    row[D_REACT] = driver.reaction_time_s
    row[D_THR_ACC] = driver.threshold_acc_m_s2
    row[D_THR_Y] = driver.threshold_offset_m
    row[D_T_WARN] = warning_time_s
    return row


def pack_drivers(
    driver: DriverParams | None,
    vehicle: Any,
    speeds_kmh,
    lane_width_m: float,
    warning_time_s: float = math.inf,
    initial_offset_m: float = 0.0,
) -> np.ndarray:
    """The kernel's (ncase, :data:`ND`) array: ``driver`` adapted to ``vehicle`` at each case's
    initial speed (``speeds_kmh``, one per case; :func:`adapted_driver`, cached), packed by
    :func:`pack_driver_row`.  ``driver`` None: the open loop on every row."""
    speeds = np.atleast_1d(np.asarray(speeds_kmh, dtype=float))
    out = np.zeros((speeds.size, ND))
    for c, v in enumerate(speeds):
        d = None if driver is None else adapted_driver(driver, vehicle, v)
        out[c] = pack_driver_row(d, vehicle, lane_width_m, warning_time_s, initial_offset_m)
    return out
