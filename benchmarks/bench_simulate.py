"""Benchmark: the compiled batch simulator against the solve_ivp baseline, in one process.

Baseline: :func:`quakedrive.reference.simulate_reference` (scipy ``solve_ivp`` RK45,
rtol 1e-6, pure-Python right-hand side with the same algebraic loops), one case.
Contender: :func:`quakedrive.simulation.simulate_batch` with 1, 256 and 2,000 cases
(scale, speed) on the same record, on ONE core (``numba.set_num_threads(1)``), then on all;
open-loop summaries run on the lane kernel (:mod:`quakedrive.lanes`), and the 256- and
2,000-case batches run once more on the scalar kernel (``simulation.USE_LANES = False``) in
the same rounds, with the largest relative difference of the two kernels' summaries.  The
paper's compact car has a tyre without curvature factor (E = 0), which the lane kernel runs in
its flat-tyre form (no arctangent of B beta); the 256-case batch runs once more with the
library's sedan (a fitted E != 0: the general form) in the same rounds.

The baseline and the one-core rows take turns in every round (:mod:`_bench`: interleaved,
min and median of ``--repeat``), timed as CPU time of this process (``time.process_time``) so
that other work on a shared machine counts less; the ratios are formed from the medians of
these side-by-side runs.  The all-threads row is wall time, interleaved with the same batch on
one thread (wall time too), and reported as a parallel speed-up (never above the thread count).

Also printed: ns per case-step (one RK4 sub-step = 4 evaluations of the derivatives) and the
peak memory of a 10,000-case batch of a 60 s record
in summary mode (tracemalloc for Python/numpy allocations, ru_maxrss for the process).

Goals: >= 500x per case on one core; < 1 GB for the 10,000-case batch.

Usage::

    python benchmarks/bench_simulate.py            # the real Kobe record if present
    python benchmarks/bench_simulate.py --quick    # 30 s of it, 16 / 256 cases, 1000-case memory
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numba
import numpy as np

import quakedrive as qd
import quakedrive.simulation as S
from quakedrive.simulation import RoadMotion, prepare, simulate_batch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _bench import interleaved, machine, speedup, table, timing_note  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RECORDS = Path(os.environ.get("QUAKEDRIVE_RECORDS", ROOT.parent / "shared" / "records"))


def load_motion(pga: float = 800.0) -> tuple[RoadMotion, str]:
    kobe = RECORDS / "01_kobe_1995_JMA_Kobe"
    if kobe.is_dir():
        gm = qd.read(*(kobe / f"RSN1106_KOBE_KJM{c}.AT2" for c in ("000", "090", "-UP")))
        return prepare(gm, pga=pga, transverse="NS"), "JMA Kobe 1995 NS-transverse"
    # fallback: seeded band-limited noise, 150 s at 0.02 s
    from scipy.signal import butter, sosfiltfilt

    rng = np.random.default_rng(0)
    n, dt = 7500, 0.02
    sos = butter(4, [0.2, 10.0], btype="bandpass", fs=1 / dt, output="sos")
    t = np.arange(n) * dt
    env = (t / 8.0) ** 2 * np.exp(2 * (1 - t / 8.0))
    arr = [sosfiltfilt(sos, rng.standard_normal(n)) * env for _ in range(3)]
    y = arr[1] * pga / np.max(np.abs(arr[1]))
    f = pga / np.max(np.abs(arr[1]))
    return RoadMotion(dt, arr[0] * f, y, arr[2] * f), "synthetic band-limited noise"


def truncate(m: RoadMotion, seconds: float) -> RoadMotion:
    n = min(m.npts, int(round(seconds / m.dt)) + 1)
    return RoadMotion(m.dt, m.x[:n], m.y[:n], m.z[:n], m.azimuth_deg, m.scale, m.name)


def batch(m: RoadMotion, ncase: int, lanes: bool = True, vehicle: str = "compact"):
    """A batch of ``ncase`` cases (scales 0.1-1, 100 km/h) of ``vehicle`` on ``m``, on the lane
    kernel (``lanes``, the default of simulate_batch for open-loop summaries) or the scalar
    one."""
    S.USE_LANES = lanes
    try:
        return simulate_batch(
            m, scales=np.linspace(0.1, 1.0, ncase), speeds_kmh=[100.0], vehicle=vehicle
        )
    finally:
        S.USE_LANES = True


def agreement(a, b) -> float:
    """Largest relative difference between two batches' float summary columns."""
    worst = 0.0
    for col in a.columns:
        x = a[col].to_numpy()
        if x.dtype.kind != "f" or col in ("mean_loop_iterations",):
            continue
        y = b[col].to_numpy()
        ok = np.isfinite(x) & (x != 0)
        if ok.any():
            worst = max(worst, float(np.max(np.abs(x[ok] - y[ok]) / np.abs(x[ok]))))
    return worst


def step_info(df) -> dict:
    """RK4 sub-steps per case and mean loop iterations per evaluation of a batch's rows."""
    return {
        "steps": int(df.rhs_evaluations.iloc[-1]) / 4.0,
        "iters": float(df.mean_loop_iterations.mean()),
    }


def on_threads(n: int, fn):
    """``fn`` run with numba on ``n`` threads (then back to 1)."""

    def run():
        numba.set_num_threads(n)
        try:
            return fn()
        finally:
            numba.set_num_threads(1)

    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="shorter record, fewer cases")
    ap.add_argument("--no-baseline", action="store_true", help="skip solve_ivp (slow)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    motion, label = load_motion()
    if args.quick:
        motion = truncate(motion, 30.0)
    counts = (1, 16, 256) if args.quick else (1, 256, 2000)
    big_counts = (256,) if args.quick else (256, 2000)
    mem_cases = 1000 if args.quick else 10_000
    nthreads = numba.config.NUMBA_NUM_THREADS
    print(machine())
    print(f"record: {label}, {motion.npts} samples at {motion.dt} s ({motion.duration:.1f} s)")
    print(f"numba threads available: {nthreads}")

    # warm-up (compilation / cache load) outside the timings
    simulate_batch(truncate(motion, 2.0), scales=[1.0, 0.5])
    batch(truncate(motion, 2.0), 2, lanes=False)
    batch(truncate(motion, 2.0), 8, vehicle="sedan")  # the lane kernel's general tyre form

    numba.set_num_threads(1)
    cases: dict = {}
    if not args.no_baseline:
        try:
            from quakedrive.reference import simulate_reference
        except ImportError:
            print("baseline quakedrive.reference.simulate_reference: ABSENT")
        else:
            cases["baseline"] = lambda: simulate_reference(motion, speed_kmh=100.0)
    for nc in counts:
        cases[nc] = lambda nc=nc: batch(motion, nc)
    for nc in big_counts:  # the scalar kernel side by side with the lane kernel
        cases[f"{nc} scalar"] = lambda nc=nc: batch(motion, nc, lanes=False)
    sedan = f"{big_counts[0]} sedan"  # the general tyre form (E != 0) side by side
    cases[sedan] = lambda: batch(motion, big_counts[0], vehicle="sedan")
    cpu, res = interleaved(cases, args.repeat, warmup=False, clock=time.process_time)
    base = cpu.get("baseline")
    if base is not None:
        nfev = res["baseline"][1].get("nfev")
        print(f"baseline solve_ivp RK45 rtol 1e-6: {base} s (min / median), nfev {nfev}")
    info = step_info(res[counts[-1]])
    par = None
    if nthreads > 1:
        big = counts[-1]
        fn = lambda: batch(motion, big)  # noqa: E731
        par = interleaved({1: on_threads(1, fn), nthreads: on_threads(nthreads, fn)},
                          args.repeat, warmup=False)[0]  # fmt: skip

    steps, iters = info["steps"], info["iters"]
    # (an earlier "estimated limit" column counted libm calls per case-step; the kernel calls
    # none since quakedrive.vecmath, so that estimate no longer bounded anything and went)

    rows = []
    if base is not None:
        rows.append(("- (baseline)", 1, str(base), f"{base.median * 1e3:.0f}", "1",
                     f"{base.median / steps * 1e9:.0f}"))  # fmt: skip
    for key in list(counts) + [f"{nc} scalar" for nc in big_counts] + [sedan]:
        t = cpu[key]
        nc = key if isinstance(key, int) else int(key.split()[0])
        # fewer than MIN_LANE_CASES cases run on the scalar kernel (compiled by the warm-up)
        kern = "scalar" if isinstance(key, str) or nc < S.MIN_LANE_CASES else "lanes"
        kern = "lanes, sedan E != 0" if key == sedan else kern
        per = t.median / nc
        ratio = f"{base.median / per:.0f}x" if base is not None else "n/a"
        rows.append(("1", f"{nc} ({kern})", str(t), f"{per * 1e3:.3f}", ratio,
                     f"{per / steps * 1e9:.0f}"))  # fmt: skip
    if par is not None:
        t = par[nthreads]
        per = t.median / counts[-1]
        rows.append((f"{nthreads} (wall)", counts[-1], str(t), f"{per * 1e3:.3f}", "-",
                     f"{per / steps * 1e9 * nthreads:.0f} per core"))  # fmt: skip
    print()
    heads = ("threads", "cases", "time [s] min / median", "per case [ms] (median)")
    heads += ("speed-up vs solve_ivp per case (medians)", "ns per case-step")
    print(table(heads, rows))
    print(timing_note(args.repeat, "CPU (baseline, 1-thread rows)", "a 2 s warm-up batch"))
    if par is not None:
        print(
            f"1 -> {nthreads} threads on {counts[-1]} cases (wall, side by side): "
            f"{speedup(par[1], par[nthreads], nthreads)}"
        )
    print(f"mean loop iterations per evaluation: {iters:.2f}; RK4 sub-steps per case: {steps:.0f}")
    for nc in big_counts:
        lane_t, scal_t = cpu[nc].median, cpu[f"{nc} scalar"].median
        agree = agreement(res[f"{nc} scalar"], res[nc])
        print(f"{nc} cases: lane kernel {scal_t / lane_t:.2f}x faster than the scalar kernel "
              f"(CPU medians, side by side); largest relative difference of the summaries "
              f"{agree:.1e}")  # fmt: skip
    nc = big_counts[0]
    steps_sedan = step_info(res[sedan])["steps"]
    ns_sedan = cpu[sedan].median / nc / steps_sedan * 1e9
    ns_compact = cpu[nc].median / nc / steps * 1e9
    print(f"{nc} cases: the sedan (general tyre form, E != 0) {ns_sedan:.0f} ns per case-step, "
          f"the compact (flat form, E = 0) {ns_compact:.0f}, side by side")  # fmt: skip

    # memory of a big summary-mode batch on a 60 s record
    m60 = truncate(motion, 60.0)
    numba.set_num_threads(nthreads)
    tracemalloc.start()
    t0 = time.perf_counter()
    df = simulate_batch(m60, scales=np.linspace(0.05, 1.0, mem_cases), speeds_kmh=[100.0])
    el = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB -> MB (Linux)
    print()
    print("| summary-mode batch | cases | time [s] | traced peak [MB] | process max RSS [MB] |")
    print("|---|---|---|---|---|")
    print(
        f"| 60 s record, {nthreads} threads | {len(df)} | {el:.1f} | {peak / 2**20:.1f} |"
        f" {rss:.0f} |"
    )


if __name__ == "__main__":
    main()
