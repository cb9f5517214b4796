"""Benchmark: the cost of the steering driver in the kernel per case (issue 11).

The same batch (one record, N cases: scales x speeds) is run by
:func:`quakedrive.simulation.simulate_batch` in the open loop (``driver=None``) and with a
driver (``average``, adapted per speed), the two taking turns in every round (:mod:`_bench`:
interleaved, min and median of ``--repeat``), on ONE numba thread, CPU time of this process
(``time.process_time``).  The ratio is formed from the medians of these side-by-side runs.
The timed driver runs cost the delay history, detection and law at every RK4 stage; the
adaptation of the gains to the car (Python, about 25 ms per (driver, vehicle, speed)) is cached
after the untimed warm-up, as in a sweep over many records.  It is timed apart and the ratio of a
first, uncached call (64 cases, 4 speeds) is printed too.  Goal: <= 1.5x.

Also printed: both variants' RK4 evaluations per case (the driver does not change the step at
dt_sim = 0.01 s and tau >= 0.1 s, so equal counts mean the ratio is the cost per evaluation).

Usage::

    python benchmarks/bench_driver.py [--cases 64] [--repeat 7] [--driver average]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np

from quakedrive.driver import get_driver
from quakedrive.driver.adapt import adapt_driver
from quakedrive.simulation import prepare, simulate_batch
from quakedrive.synthetic import synthetic_motion
from quakedrive.vehicle import get_vehicle

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import interleaved, machine, table, timing_note  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=64, help="cases per batch (scales x 4 speeds)")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--driver", default="average")
    ap.add_argument("--record", default="kobe-like", help="a synthetic record (30 s at 0.01 s)")
    args = ap.parse_args(argv)
    numba.set_num_threads(1)
    motion = prepare(synthetic_motion(args.record))
    speeds = [40.0, 70.0, 100.0, 130.0]
    scales = np.linspace(0.1, 1.0, max(1, args.cases // len(speeds)))
    n = scales.size * len(speeds)

    def batch(driver):
        return lambda: simulate_batch(motion, scales=scales, speeds_kmh=speeds, driver=driver)

    cases = {"open loop": batch(None), f"driver {args.driver}": batch(args.driver)}
    timings, results = interleaved(cases, args.repeat, clock=time.process_time)
    print(machine())
    print(
        f"record {args.record} ({motion.y.size} samples at {motion.dt} s), {n} cases "
        f"({scales.size} scales x {len(speeds)} speeds), 1 numba thread\n"
    )
    base = timings["open loop"]
    rows = []
    for k, t in timings.items():
        evals = results[k]["rhs_evaluations"].mean()
        rows.append(
            [
                k,
                f"{1e3 * t.min / n:.2f} / {1e3 * t.median / n:.2f}",
                f"{evals:.0f}",
                f"{t.median / base.median:.2f}x",
            ]
        )
    print(table(["variant", "ms per case (min / median)", "evaluations per case", "ratio"], rows))
    print(timing_note(args.repeat, "CPU"))
    drv = timings[f"driver {args.driver}"]
    print(f"\ndriver / open loop per case: {drv.median / base.median:.2f}x (goal <= 1.5x)")
    d, veh = get_driver(args.driver), get_vehicle("compact")
    t0 = time.process_time()
    for v in speeds:
        adapt_driver(d, veh, v)
    t_adapt = time.process_time() - t0
    first = (drv.median + t_adapt) / base.median
    print(
        f"adaptation (uncached): {1e3 * t_adapt / len(speeds):.1f} ms per speed; a first call "
        f"of these {n} cases with it: {first:.2f}x"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
