"""The scenarios of the lane-kernel agreement test (tests/test_lane_kernel.py).

Each scenario is a ``simulate_batch`` call; ``tests/data/lane_reference.npz`` holds their
summaries as computed by the scalar kernel of main at 57db69c, BEFORE the lane kernel and the
vectorisable transcendental functions existed (written by ``python tests/lane_cases.py``).
Not an independent check of the physics (the other tests are): it shows that restructuring
the kernel into SIMD lanes changed no number beyond the stated tolerance.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from quakedrive.simulation import RoadMotion, prepare, simulate_batch
from quakedrive.synthetic import synthetic_motion

REFERENCE = Path(__file__).parent / "data" / "lane_reference.npz"


def _quake(pga: float = 400.0, duration_scale: float = 0.5) -> RoadMotion:
    return prepare(synthetic_motion("kobe-like", duration_scale=duration_scale), pga=pga)


def _lift_motion() -> RoadMotion:
    """Vertical 800 cm/s2 at 1.2 Hz and 200 cm/s2 lateral (tests/test_lift_off.py)."""
    dt, n = 0.005, 1201
    t = np.arange(n) * dt
    z = 800.0 * np.sin(2 * np.pi * 1.2 * t) * np.minimum(1.0, t)
    y = 200.0 * np.sin(2 * np.pi * 1.0 * t)
    return RoadMotion(dt, np.zeros(n), y, z)


def scenarios() -> dict:
    """name -> a function returning the DataFrame of ``simulate_batch``."""
    q = _quake()
    sc = np.array([0.1, 0.5, 1.0, 1.6, 2.4])
    return {
        "open_loop": lambda: simulate_batch(q, scales=sc, speeds_kmh=[60.0, 100.0, 120.0]),
        "roll": lambda: simulate_batch(
            q, scales=sc, speeds_kmh=[100.0], vehicle="bus", roll="dynamic"
        ),
        "driver": lambda: simulate_batch(q, scales=sc, speeds_kmh=[60.0, 100.0], driver="average"),
        "braking": lambda: simulate_batch(
            q,
            scales=sc,
            speeds_kmh=[100.0],
            driver="average",
            braking={"warning_time_s": 1.0, "decel_g": 0.5, "target_speed_kmh": 20.0},
        ),
        "low_speed": lambda: simulate_batch(q, scales=sc, speeds_kmh=[0.0, 5.0, 10.0, 20.0]),
        # the spin-out threshold lowered (a parameter, vehicle.spin_out_beta) so that the
        # synthetic motion spins the car out before it lifts a wheel
        "spin_out": lambda: simulate_batch(
            q, scales=[1.0, 2.0, 3.0], speeds_kmh=[80.0, 120.0], spin_out_beta=0.02
        ),
        "lift_off": lambda: simulate_batch(_lift_motion(), scales=[1.0, 1.3], speeds_kmh=[100.0]),
    }


def kobe_scenarios(records_dir: Path) -> dict:
    """The real JMA Kobe record (30 s of it), open loop and with a driver."""
    import quakedrive as qd

    d = records_dir / "01_kobe_1995_JMA_Kobe"
    gm = qd.read(*(d / f"RSN1106_KOBE_KJM{c}.AT2" for c in ("000", "090", "-UP")))
    m = prepare(gm, pga=800.0, transverse="NS")
    n = int(round(30.0 / m.dt)) + 1
    m = RoadMotion(m.dt, m.x[:n], m.y[:n], m.z[:n], m.azimuth_deg, m.scale, m.name)
    sc = np.array([0.25, 0.5, 1.0, 1.5])
    return {
        "kobe_open_loop": lambda: simulate_batch(m, scales=sc, speeds_kmh=[40.0, 100.0]),
        "kobe_driver": lambda: simulate_batch(m, scales=sc, speeds_kmh=[100.0], driver="average"),
    }


def table(df) -> dict:
    """The DataFrame as arrays: numeric columns float64, the others str."""
    out = {}
    for col in df.columns:
        v = df[col].to_numpy()
        if v.dtype.kind in "fiub":
            out[col] = v.astype(float)
        elif all(isinstance(x, (str, bool)) for x in v):
            out[col] = v.astype(str)
        else:  # per-case arrays (the |Y| envelope): one float array (ncase, len)
            out[col] = np.array([np.asarray(x, dtype=float) for x in v])
    return out


def main() -> None:
    """Write the reference (run only on the kernel it is meant to freeze)."""
    records = Path(sys.argv[1]) if len(sys.argv) > 1 else None
    arrays = {}
    todo = dict(scenarios())
    if records is not None:
        todo.update(kobe_scenarios(records))
    for name, fn in todo.items():
        for col, v in table(fn()).items():
            arrays[f"{name}|{col}"] = v
    np.savez_compressed(REFERENCE, **arrays)
    print(REFERENCE, len(arrays), "arrays")


if __name__ == "__main__":
    main()
