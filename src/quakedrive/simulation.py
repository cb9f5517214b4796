"""Orchestration: the motion as applied (:func:`prepare`), one run (:func:`simulate`), many
cases in one compiled kernel call (:func:`simulate_batch`).

Example (the JMA Kobe record, transverse N-S at 800 cm/s2)::

    import quakedrive as qd
    gm = qd.read("RSN1106_KOBE_KJM000.AT2", "RSN1106_KOBE_KJM090.AT2", "RSN1106_KOBE_KJM-UP.AT2")
    motion = qd.prepare(gm, pga=800.0, transverse="NS")
    res = qd.simulate(motion, vehicle="compact", speed_kmh=100)
    res.summary()["max_yaw_rate_rad_s"], res.to_frame()
    df = qd.simulate_batch(motion, scales=[0.25, 0.5, 1.0], speeds_kmh=[100, 120])
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from quakedrive import indices
from quakedrive import kernel as K
from quakedrive import model as M
from quakedrive import progress as _progress
from quakedrive.criteria import LANE_WIDTH_M
from quakedrive.driver import OPEN_LOOP, get_driver
from quakedrive.driver.braking import BrakingScenario, kernel_parameters
from quakedrive.driver.pack import pack_drivers
from quakedrive.errors import ParameterError
from quakedrive.lanes import lanes_apply, run_batch_lanes
from quakedrive.lists import finite_number as _finite_number
from quakedrive.model import pack_parameters
from quakedrive.motion import RoadMotion, prepare  # noqa: F401 - public here too
from quakedrive.numba_cache import is_cached
from quakedrive.response import HISTORY_VARIABLES, Response  # noqa: F401 - public here too
from quakedrive.vehicle import G, Vehicle, get_vehicle

if TYPE_CHECKING:  # pandas is imported by simulate_batch, its one user here (0.24 s)
    import pandas as pd

#: Default largest integration step [s] (each record interval is split into
#: ceil(dt / dt_sim) RK4 sub-steps); see docs/model.md for the convergence study.
DT_SIM = 0.01
#: Interval of the running-maximum envelope of |Y| [s].
ENVELOPE_DT = 0.5
LOOP_TOL = 1e-12
LOOP_MAX_ITER = 50

_CM = 0.01  # cm/s2 -> m/s2


# =========================================================================================
# runs
# =========================================================================================
def _check_motion(motion) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    if not isinstance(motion, RoadMotion):
        raise ParameterError(
            "motion", f"expected a RoadMotion (from prepare), got {type(motion).__name__}"
        )
    dt = motion.dt
    arrays = []
    for nm in ("x", "y", "z"):
        a = np.ascontiguousarray(getattr(motion, nm), dtype=np.float64)
        if a.ndim != 1 or a.size != motion.y.size or a.size < 2:
            raise ParameterError(f"motion.{nm}", "x, y, z must be 1-D of one length >= 2")
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"motion.{nm}", "contains non-finite values")
        arrays.append(a * _CM)
    if not (math.isfinite(dt) and dt > 0):
        raise ParameterError("motion.dt", f"must be > 0 s, got {dt}")
    return dt, arrays[0], arrays[1], arrays[2]


_RUN_OPTIONS = ("dt_sim", "loop_tol", "loop_max_iter", "envelope_dt")


def _options(vehicle, opts: dict) -> tuple[Vehicle, float, float, int, float]:
    vopts = {k: v for k, v in opts.items() if k not in _RUN_OPTIONS}
    veh = get_vehicle(vehicle, **vopts)
    dt_sim = _finite_number("dt_sim", opts.get("dt_sim", DT_SIM))
    if dt_sim <= 0:
        raise ParameterError("dt_sim", f"must be > 0 s, got {dt_sim}")
    tol = _finite_number("loop_tol", opts.get("loop_tol", LOOP_TOL))
    if not 0 < tol <= 1e-3:
        raise ParameterError("loop_tol", f"must be in (0, 1e-3], got {tol}")
    maxit = opts.get("loop_max_iter", LOOP_MAX_ITER)
    if isinstance(maxit, bool) or not isinstance(maxit, (int, np.integer)) or maxit < 1:
        raise ParameterError("loop_max_iter", f"must be an integer >= 1, got {maxit!r}")
    env_dt = _finite_number("envelope_dt", opts.get("envelope_dt", ENVELOPE_DT))
    if env_dt <= 0:
        raise ParameterError("envelope_dt", f"must be > 0 s, got {env_dt}")
    return veh, dt_sim, tol, int(maxit), env_dt


#: Highest initial speed V0 accepted [km/h]: above any road vehicle's speed on a public road
#: (Japanese expressways are designed for <= 120 km/h); a guard against typos such as 1e6
#: (a run of 1e6 km/h is meaningless), not a limit of Eqs. (1)-(2), see docs/model.md.
MAX_SPEED_KMH = 400.0


def _finite_numbers(name: str, values) -> np.ndarray:
    """``values`` (a number or a sequence) as a 1-D float array, each checked finite."""
    s = np.atleast_1d(np.asarray(values, dtype=object))
    return np.array([_finite_number(name, v) for v in s], dtype=float)


def _speeds(speeds_kmh) -> np.ndarray:
    out = _finite_numbers("speed_kmh", speeds_kmh)
    if out.size == 0:
        raise ParameterError("speeds_kmh", "give at least one speed")
    if np.any(out < 0):  # 0 is standstill (docs/model.md, "Low speed")
        raise ParameterError("speed_kmh", f"must be >= 0 km/h, got {out[out < 0][0]}")
    if np.any(out > MAX_SPEED_KMH):
        raise ParameterError(
            "speed_kmh", f"must be <= {MAX_SPEED_KMH:g} km/h, got {out[out > MAX_SPEED_KMH][0]:g}"
        )
    return out


def _scales(scales) -> np.ndarray:
    out = _finite_numbers("scales", scales)
    if out.size == 0:
        raise ParameterError("scales", "give at least one scale")
    return out


#: run batches on the lane kernel (False: the scalar kernel for everything;
#: the benchmark and the agreement tests switch it)
USE_LANES = True
#: fewest cases for the lane kernel: a block of LANES = 8 costs about the same however many of
#: its lanes are active (one case alone: ~5,600 ns per case-step against the scalar kernel's
#: ~1,970; four: ~1,600), and both kernels give the same numbers bit for bit
#: (tests/test_lane_kernel.py), so fewer cases run on the scalar kernel -- when it is compiled
#: (see :func:`_on_lanes`)
MIN_LANE_CASES = 4
#: kernels known to be compiled in this process or in numba's on-disk cache
_COMPILED: set[str] = set()


def _compiled(dispatcher) -> bool:
    """Whether calling ``dispatcher`` costs no compilation (compiled here, or in the cache)."""
    name = dispatcher.__name__
    if name not in _COMPILED and (dispatcher.signatures or is_cached(dispatcher)):
        _COMPILED.add(name)
    return name in _COMPILED


def _on_lanes(ncase: int, p: np.ndarray) -> bool:
    """Whether a batch of ``ncase`` cases runs on the lane kernel (the numbers are the same
    on either kernel, bit for bit: only the cost differs).

    Every batch the lane kernel can run (:func:`quakedrive.lanes.lanes_apply`) runs there,
    but for a batch of fewer than :data:`MIN_LANE_CASES` cases when the scalar kernel is
    compiled already: it is ~2.8x faster on one case, but compiling it costs far more than it
    saves on a few cases, so a run that needs only the lane kernel compiles only that one.
    """
    if not (USE_LANES and lanes_apply(p)):
        return False
    return ncase >= MIN_LANE_CASES or not _compiled(K.run_batch)


def _run(
    motion, scales, speeds_kmh, veh, dt_sim, tol, maxit, env_dt, history, progress, drv, bp, t_warn
):
    """Run the kernel over the cases (scale_c, speed_c) with the driver ``drv`` (a
    DriverParams or None), the braking parameters ``bp``
    (:func:`quakedrive.driver.braking.kernel_parameters`) and the warning time ``t_warn`` [s]
    (inf: none); returns arrays."""
    dt, gx, gy, gz = _check_motion(motion)
    p = pack_parameters(veh, tol, maxit, slip_speed_floor=M.SLIP_SPEED_FLOOR)
    nsub = _base_substeps(veh, dt, dt_sim)
    vg_peak = _peak_ground_speed(gx, gy, dt)
    n = gy.size
    nenv = int(math.floor((n - 1) * dt / env_dt + 1e-9)) + 1
    ncase = scales.size
    summ = np.zeros((ncase, K.NSUM))
    env = np.zeros((ncase, nenv))
    ev = np.zeros((ncase, K.NEV))
    hist = np.zeros((ncase, n, K.NHIST)) if history else np.zeros((1, 1, K.NHIST))
    speeds = speeds_kmh / 3.6
    dp = pack_drivers(drv, veh, speeds_kmh, LANE_WIDTH_M, warning_time_s=t_warn)
    chunk = ncase if progress is None else max(1, min(ncase, 256))
    lanes = _on_lanes(ncase, p)
    for i0 in range(0, ncase, chunk):
        i1 = min(ncase, i0 + chunk)
        h = hist[i0:i1] if history else hist
        if lanes:  # cases in SIMD lanes (quakedrive.lanes): open loop, driver, braking
            args = (gx, gy, gz, dt, nsub, scales[i0:i1], speeds[i0:i1], vg_peak, p, env_dt,
                    history, h, summ[i0:i1], env[i0:i1], ev[i0:i1], dp[i0:i1], bp)  # fmt: skip
            run_batch_lanes(*args)  # braking or not: its own variant (lanes.block_kernel)
            if progress is not None:
                progress(i1, ncase, "simulating")
            continue
        K.run_batch(
            gx,
            gy,
            gz,
            dt,
            nsub,
            scales[i0:i1],
            speeds[i0:i1],
            vg_peak,
            p,
            env_dt,
            history,
            h,
            summ[i0:i1],
            env[i0:i1],
            ev[i0:i1],
            dp[i0:i1],
            bp,
        )
        if progress is not None:
            progress(i1, ncase, "simulating")
    return summ, env, ev, hist, nsub


#: Smallest radius of RK4's stability region over the left half-plane (at about 120 deg from
#: the positive real axis; 2.785 on the negative real axis, 2.83 on the imaginary axis).
RK4_STABILITY_RADIUS = 2.62


def _base_substeps(veh: Vehicle, dt: float, dt_sim: float) -> int:
    """Least RK4 sub-steps per record interval: ceil(dt / dt_sim), or more if the vertical
    modes of Eq. (7) (speed-independent, linear) need them for stability: h |lambda| <=
    kernel.STEP_SAFETY x :data:`RK4_STABILITY_RADIUS` for every eigenvalue lambda of the
    two-mass system.  The lateral/yaw modes are controlled per interval in the kernel
    (:func:`quakedrive.kernel.substeps`).  For the paper's car |lambda| <= 91 1/s: the
    vertical limit allows h <= 0.014 s, so the default is ceil(dt / 0.01)."""
    nsub = max(1, int(math.ceil(dt / dt_sim - 1e-9)))
    m1, m2, k1, k2, c1, c2 = veh.m1, veh.m2, veh.k1, veh.k2, veh.c1, veh.c2
    a = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-(k1 + k2) / m1, -(c1 + c2) / m1, k2 / m1, c2 / m1],
            [0.0, 0.0, 0.0, 1.0],
            [k2 / m2, c2 / m2, -k2 / m2, -c2 / m2],
        ]
    )
    lam = float(np.max(np.abs(np.linalg.eigvals(a))))
    key, what = "k1", "the vertical model (7)"
    lam_roll = _roll_mode_rate(veh)
    if lam_roll > lam:
        lam, key, what = lam_roll, "i_x", "the roll mode"
    need = dt * lam / (K.STEP_SAFETY * RK4_STABILITY_RADIUS)
    if need > K.NSUB_MAX:
        raise ParameterError(
            key,
            f"{what} has a mode at {lam:.3g} 1/s: RK4 would need more than "
            f"{K.NSUB_MAX} sub-steps per sample interval of {dt:g} s",
        )
    return max(nsub, int(math.ceil(need - 1e-9)))


def _roll_mode_rate(veh: Vehicle) -> float:
    """Largest |lambda| [1/s] of the roll mode I_x phi'' + c_phi phi' + (K_phi - m2 g h_r) phi
    = 0 (docs/model.md, "Dynamic roll"), h_r = h0 - h_rc; 0 with quasi-static roll.  The
    c.g. height moves with zeta2 (16) by millimetres, which changes the rate by far less than
    the step safety factor allows."""
    if veh.roll != "dynamic":
        return 0.0
    k_eff = veh.k_phi - veh.m2 * G * (veh.h0 - veh.h_rc)
    a = np.array([[0.0, 1.0], [-k_eff / veh.i_x, -veh.c_phi / veh.i_x]])
    return float(np.max(np.abs(np.linalg.eigvals(a))))


def _peak_ground_speed(gx: np.ndarray, gy: np.ndarray, dt: float) -> float:
    """Peak horizontal ground speed [m/s] of accelerations ``gx``, ``gy`` [m/s2] (trapezoid
    integral from rest: exact for the kernel's linear interpolation at the samples)."""
    vx = np.concatenate([[0.0], np.cumsum(0.5 * (gx[1:] + gx[:-1]) * dt)])
    vy = np.concatenate([[0.0], np.cumsum(0.5 * (gy[1:] + gy[:-1]) * dt)])
    return float(np.max(np.hypot(vx, vy)))


def _events(ev_row: np.ndarray) -> list[dict]:
    out = []
    for i, tyre in enumerate(K.TYRES):
        if ev_row[K.E_LIFT + i] >= 0:
            out.append({"type": "lift-off", "time_s": float(ev_row[K.E_LIFT + i]), "tyre": tyre})
        if ev_row[K.E_SAT + i] >= 0:
            out.append({"type": "saturation", "time_s": float(ev_row[K.E_SAT + i]), "tyre": tyre})
    if ev_row[K.E_SPIN] >= 0:
        out.append({"type": "spin-out", "time_s": float(ev_row[K.E_SPIN]), "tyre": None})
    if ev_row[K.E_LOOP] >= 0:
        out.append({"type": "loop-nonconvergence", "time_s": float(ev_row[K.E_LOOP]), "tyre": None})
    if ev_row[K.E_SLOW] >= 0:
        out.append({"type": "low-speed", "time_s": float(ev_row[K.E_SLOW]), "tyre": None})
    if ev_row[K.E_SIDE] >= 0:
        out.append({"type": "two-wheel-lift", "time_s": float(ev_row[K.E_SIDE]), "tyre": None})
    if ev_row[K.E_BRAKE] >= 0:
        t = float(ev_row[K.E_BRAKE])
        out.append({"type": "brake-demand-not-met", "time_s": t, "tyre": None})
    out.sort(key=lambda e: (e["time_s"], e["type"], e["tyre"] or ""))
    return out


#: the measures of the motion every summary row carries (scaled to the case)
_ROW_IMS = ("pga_transverse_cm_s2", "pgv_transverse_cm_s", "jma_intensity")

#: Run statuses, most severe first: a case gets the first that applies (docs/model.md).
STATUSES = ("failed", "spin-out", "lift-off", "ok")


def _status(veh, s, ev_row) -> tuple[str, list[str], list[str]]:
    """(status, message parts, validity parts) of one case from its kernel summary and events.

    Precedence failed > spin-out > lift-off > ok.  ``failed``: a non-finite state, a step the
    stability control could not make, or an evaluation whose algebraic loop did not converge
    (its derivatives are not the model's); ``spin-out``: the run stopped there; ``lift-off``: a
    tyre's load (15) reached zero (it carries no force from then on) and the run went on past
    the model's validity.
    """
    code = int(s[K.K_STATUS])
    t_end = float(s[K.K_T_END])
    nfail = int(s[K.K_N_LOOP_FAIL])
    msgs, validity = [], []
    lifts = [(float(ev_row[K.E_LIFT + i]), tyre) for i, tyre in enumerate(K.TYRES)]
    lifts = sorted((t, tyre) for t, tyre in lifts if t >= 0)
    if code == K.STATUS_DELAY:
        msgs.append(
            f"the driver's delay history was read outside its stored window at t = "
            f"{float(s[K.K_DELAY_T]):.3f} s (never guessed); values up to then"
        )
    elif code == K.STATUS_UNSTABLE:
        msgs.append(
            f"unstable step: after t = {t_end:.3f} s RK4 would need more than {K.NSUB_MAX} "
            "sub-steps per sample interval; values up to then"
        )
    elif code == K.STATUS_FAILED:
        msgs.append(f"the state became non-finite after t = {t_end:.3f} s; values up to then")
    elif code == K.STATUS_SPIN:
        msgs.append(
            f"spin-out at t = {t_end:.3f} s (|body slip| > "
            f"{math.degrees(veh.spin_out_beta):g} deg, or speed < "
            f"{100 * veh.min_speed_fraction:g} % of V0, or of the speed the braking demand "
            "leaves, and lost to the tyres); values up to then"
        )
    if nfail:
        msgs.append(
            f"{nfail} evaluations of the algebraic loop did not converge (first at t = "
            f"{float(ev_row[K.E_LOOP]):.3f} s)"
        )
    if lifts:
        which = ", ".join(f"{tyre} at t = {t:.3f} s" for t, tyre in lifts)
        msgs.append(f"lift-off: tyre {which}")
        validity.append(
            f"a tyre left the road at t = {lifts[0][0]:.3f} s: the model (no wheel-lift or roll "
            "dynamics) is past its validity from then on"
            if veh.roll != "dynamic"
            else f"a tyre left the road at t = {lifts[0][0]:.3f} s: the model (no wheel-lift "
            "dynamics: the lifted tyre carries no force) is past its validity from then on"
        )
    if ev_row[K.E_SIDE] >= 0:
        t2 = float(ev_row[K.E_SIDE])
        msgs.append(f"two-wheel lift (both tyres of one side, rollover onset) at t = {t2:.3f} s")
        validity.append(f"rollover onset (two-wheel lift) at t = {t2:.3f} s")
    if code in (K.STATUS_FAILED, K.STATUS_UNSTABLE, K.STATUS_DELAY) or nfail:
        status = "failed"
        validity.append("the run failed: its values are not a solution of the model")
    elif code == K.STATUS_SPIN:
        status = "spin-out"
    elif lifts:
        status = "lift-off"
    else:
        status = "ok"
    if ev_row[K.E_BRAKE] >= 0:
        msgs.append(
            "brake demand not met: a wheel's share exceeded its peak force (eq. 10c) in "
            f"{int(s[K.K_N_BRAKE_SHORT])} evaluations, first at t = "
            f"{float(ev_row[K.E_BRAKE]):.3f} s (held at the peak)"
        )
    if ev_row[K.E_SLOW] >= 0:
        msgs.append(
            f"slip angles regularised below {M.SLIP_SPEED_FLOOR:g} m/s from t = "
            f"{float(ev_row[K.E_SLOW]):.3f} s (docs/model.md, low speed)"
        )
    return status, msgs, validity


def _summary_row(
    motion, veh, scale, speed_kmh, s, env_row, ev_row, dt_sim, nsub, env_dt, driver_name
):
    status, msgs, validity = _status(veh, s, ev_row)
    t_end = float(s[K.K_T_END])
    nfail = int(s[K.K_N_LOOP_FAIL])
    m = {c: float(indices.scale_measure(c, getattr(motion, c), scale)) for c in _ROW_IMS}
    over = float(s[K.K_LANE_MAX_OVER])  # largest distance of a body corner beyond an edge
    return {
        "scale": float(scale),
        "speed_kmh": float(speed_kmh),
        "vehicle": veh.name,
        "pga_transverse_cm_s2": m["pga_transverse_cm_s2"],
        "pgv_transverse_cm_s": m["pgv_transverse_cm_s"],
        "jma_intensity": m["jma_intensity"],
        "max_lateral_velocity_m_s": float(s[K.K_MAX_V]),
        "max_yaw_rate_rad_s": float(s[K.K_MAX_R]),
        "max_lateral_displacement_m": float(s[K.K_MAX_Y]),
        "final_yaw_angle_rad": float(s[K.K_FINAL_PSI]),
        "max_abs_acc_transverse_m_s2": float(s[K.K_MAX_ATR]),
        "max_abs_acc_longitudinal_m_s2": float(s[K.K_MAX_ALT]),
        "min_tyre_load_n": float(s[K.K_MIN_W]),
        "max_load_transfer_ratio": float(s[K.K_MAX_LTR]),
        "max_friction_use_front": float(s[K.K_FU_FRONT]),
        "max_friction_use_rear": float(s[K.K_FU_REAR]),
        "max_body_slip_angle_rad": float(s[K.K_MAX_BODY_BETA]),
        "max_roll_angle_rad": float(s[K.K_MAX_PHI]),
        # the first time of an empty set: +inf if never (null in JSON)
        "t_two_wheel_lift_s": t2 if (t2 := float(ev_row[K.E_SIDE])) >= 0 else math.inf,
        "max_steer_angle_rad": float(s[K.K_MAX_DELTA]),
        # braking outcomes (docs/driver.md sec. 4), on every row
        "t_stop_s": float(s[K.K_T_STOP]),
        "distance_m": float(s[K.K_DIST]),
        "final_speed_kmh": 3.6 * float(s[K.K_FINAL_SPEED]),
        "brake_demand_met": bool(s[K.K_N_BRAKE_SHORT] == 0),
        "max_wheel_slip_ratio": float(s[K.K_MAX_SLIP]),
        "lateral_displacement_envelope_m": [float(v) for v in env_row],
        "envelope_dt_s": float(env_dt),
        "t_strong_motion_end_s": float(motion.t_strong_motion_end_s),
        "t_end_s": t_end,
        "dt_sim_s": motion.dt / int(s[K.K_MAX_NSUB]),
        "loop_nonconverged_evaluations": nfail,
        "max_loop_iterations": int(s[K.K_MAX_ITER]),
        "mean_loop_iterations": float(s[K.K_SUM_ITER] / max(1.0, s[K.K_N_EVAL])),
        "rhs_evaluations": int(s[K.K_N_EVAL]),
        # the driver and the lane departure of the whole run (open loop too, docs/driver.md)
        "driver": driver_name,
        "t_driver_start_s": float(s[K.K_T_START]),
        "lane_departed": over > 0.0,
        "t_lane_departure_s": float(s[K.K_LANE_T_DEPART]),
        "max_lane_excursion_m": max(0.0, over),
        "lane_returned": over > 0.0 and bool(s[K.K_LANE_LAST_OVER] <= 0.0),
        "max_steering_wheel_deg": math.degrees(float(s[K.K_MAX_SW])),
        "max_steering_wheel_rate_deg_s": math.degrees(float(s[K.K_MAX_SW_RATE])),
        "valid": not validity,
        "validity": "; ".join(validity),
        "events": json.dumps(_events(ev_row)),
        "status": status,
        "message": "; ".join(msgs),
    }


def simulate_batch(
    motion: RoadMotion,
    scales: Sequence[float] | None = None,
    speeds_kmh: Sequence[float] | float = (100.0,),
    vehicle: str | Vehicle | dict = "compact",
    pgas_cm_s2: Sequence[float] | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    braking: BrakingScenario | dict | None = None,
    driver=None,
    **opts,
) -> pd.DataFrame:
    """Run every (scale, speed) case on one motion in one compiled kernel call.

    Parameters
    ----------
    motion : RoadMotion
        From :func:`prepare`.
    scales : sequence of float, optional
        Factors on ``motion`` (default [1.0]); alternatively ``pgas_cm_s2``.
    speeds_kmh : sequence of float
        Initial speeds V0 [km/h]; the cases are every (scale, speed) pair.
    vehicle : str, Vehicle, dict or path
        See :func:`quakedrive.vehicle.get_vehicle`.
    pgas_cm_s2 : sequence of float, optional
        Target transverse PGAs [cm/s2] instead of ``scales`` (scale = pga / the motion's
        ``ground_pga_transverse_cm_s2``: on a deck motion the target is the ground's PGA).
    progress : callable, optional
        ``progress(done, total, description)`` after each chunk of cases (given, the cases
        run in chunks of 256); the CLI draws its bar with it.
    driver : None, str, Path or DriverParams
        ``None``/``"none"``: the open loop (the paper's runs, bit for bit); a preset name
        (``"average"``, ...), a driver TOML file or a :class:`quakedrive.driver.DriverParams`
        (:func:`quakedrive.driver.get_driver`), adapted to the vehicle at each case's speed
        (docs/driver.md).
    braking : BrakingScenario or dict, optional
        Braking on an early warning (docs/driver.md sec. 4): the driver brakes from
        ``warning_time_s`` + their reaction time at ``decel_g`` down to
        ``target_speed_kmh``; the warning also starts their steering (D9).  Needs ``driver``.
    **opts
        ``dt_sim`` [s] (largest RK4 step, default 0.01), ``loop_tol`` (1e-12),
        ``loop_max_iter`` (50), ``envelope_dt`` [s] (0.5), and any Vehicle field to override
        (``load_transfer="relative"``, ``slip_ratio``, ``spin_out_beta``, ...).

    Returns
    -------
    pandas.DataFrame
        One row per case with the summary columns of docs/ARCHITECTURE.md, scale-major: every
        speed of the first scale, then of the next (callers rely on this order).
    """
    s, v = _cases(motion, scales, speeds_kmh, pgas_cm_s2)
    veh, dt_sim, tol, maxit, env_dt = _options(vehicle, opts)
    drv, name = _driver(driver)
    bp, t_warn = _braking(braking, drv, veh)
    prog = _progress.callback(progress)
    summ, env, ev, _, nsub = _run(
        motion, s, v, veh, dt_sim, tol, maxit, env_dt, False, prog, drv, bp, t_warn
    )
    rows = [
        _summary_row(motion, veh, s[c], v[c], summ[c], env[c], ev[c], dt_sim, nsub, env_dt, name)
        for c in range(s.size)
    ]
    import pandas as pd  # here: `quakedrive run` (one case) never needs it

    return pd.DataFrame(rows)


def _driver(driver):
    """(DriverParams or None, the name of the ``driver`` column) of a ``driver=`` argument."""
    d = get_driver(OPEN_LOOP if driver is None else driver)
    return d, (OPEN_LOOP if d is None else d.name)


def _braking(braking, drv, veh) -> tuple[np.ndarray, float]:
    """(the kernel's braking parameters, the warning time [s], inf: none) of ``braking=``."""
    bp = kernel_parameters(braking, drv, veh.slip_ratio)  # validates, errors name the key
    if braking is None:
        return bp, math.inf
    if isinstance(braking, dict):
        braking = BrakingScenario(**braking)
    return bp, braking.warning_time_s


def _cases(motion, scales, speeds_kmh, pgas_cm_s2):
    if pgas_cm_s2 is not None:
        if scales is not None:
            raise ParameterError("pgas_cm_s2", "give scales or pgas_cm_s2, not both")
        pg = _scales(pgas_cm_s2)
        if np.any(pg <= 0):
            raise ParameterError("pgas_cm_s2", "must be > 0 cm/s2")
        base = getattr(motion, "ground_pga_transverse_cm_s2", float("nan"))
        if not (math.isfinite(base) and base > 0):
            raise ParameterError("pgas_cm_s2", "the motion has no transverse PGA to scale")
        sc = pg / base
    else:
        sc = _scales([1.0] if scales is None else scales)
    sp = _speeds(speeds_kmh)
    s_grid = np.repeat(sc, sp.size)
    v_grid = np.tile(sp, sc.size)
    return np.ascontiguousarray(s_grid), np.ascontiguousarray(v_grid)


def simulate(
    motion: RoadMotion,
    vehicle: str | Vehicle | dict = "compact",
    speed_kmh: float = 100.0,
    scale: float = 1.0,
    braking: BrakingScenario | dict | None = None,
    driver=None,
    **opts,
) -> Response:
    """One run of the vehicle model with full time histories.

    The same kernel as :func:`simulate_batch` (one case, history mode), so its summary equals
    the batch row of the same case exactly.

    Parameters
    ----------
    motion : RoadMotion
        From :func:`prepare`.
    vehicle : str, Vehicle, dict or path
        See :func:`quakedrive.vehicle.get_vehicle`.
    speed_kmh : float
        Initial speed V0 [km/h].
    scale : float
        Factor on ``motion``.
    braking, driver
        As :func:`simulate_batch` (``driver=None``: the open loop).
    **opts
        As :func:`simulate_batch`.

    Returns
    -------
    Response
    """
    s, v = _cases(motion, [scale], [speed_kmh], None)
    veh, dt_sim, tol, maxit, env_dt = _options(vehicle, opts)
    drv, name = _driver(driver)
    bp, t_warn = _braking(braking, drv, veh)
    summ, env, ev, hist, nsub = _run(
        motion, s, v, veh, dt_sim, tol, maxit, env_dt, True, None, drv, bp, t_warn
    )
    rows = int(summ[0, K.K_N_ROWS])
    summary = _summary_row(
        motion, veh, s[0], v[0], summ[0], env[0], ev[0], dt_sim, nsub, env_dt, name
    )
    return Response(
        t=np.arange(rows) * motion.dt,
        motion=motion,
        vehicle=veh,
        speed_kmh=float(v[0]),
        scale=float(s[0]),
        history=np.ascontiguousarray(hist[0, :rows]),
        _summary=summary,
    )
