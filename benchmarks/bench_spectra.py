"""Benchmark: response spectra and JMA intensity, side by side with eqsig and pyrotd.

Run:  python benchmarks/bench_spectra.py [--repeat 3]

1. Response spectrum of a 120 s, 100 Hz record at 100 periods (0.02-10 s log-spaced, 5 %):
   quakedrive (numba Nigam-Jennings, sub-stepped to T/20, Hermite peaks), eqsig
   (``pseudo_response_spectra`` and ``true_response_spectra``: numpy Nigam-Jennings at the samples,
   PGA substituted below 6 dt) and pyrotd (``calc_spec_accels``: frequency domain).
   Errors are against the exact peaks of the continuous response to the input taken as linear
   between samples: the same exact recursion sub-stepped to T/2000, peaks taken on that fine grid
   (relative error of the reference ~(pi/2000)^2/2 = 1e-6).
2. JMA instrumental intensity of a 300 s, 100 Hz three-component record.

Times are the best of ``--repeat`` rounds after one warm-up (numba compilation excluded); in
each round every method runs once, in turn, so that a changing machine load hits all alike.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from scipy import signal

from quakedrive.intensity import jma_intensity
from quakedrive.spectra import default_periods, response_spectrum, sdof_peaks

G = 980.665


def synthetic_record(duration_s: float, dt: float, seed: int, pga: float = 300.0) -> np.ndarray:
    """Band-limited (0.1-20 Hz) Gaussian noise under a rise-hold-decay envelope [cm/s2]."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s / dt))
    t = np.arange(n) * dt
    sos = signal.butter(4, [0.1, 20.0], btype="bandpass", fs=1 / dt, output="sos")
    x = signal.sosfilt(sos, rng.standard_normal(n))
    env = np.clip(t / 5.0, 0, 1) ** 2 * np.exp(-np.clip(t - 25.0, 0, None) / 12.0)
    x *= env
    return x * pga / np.abs(x).max()


def interleaved_times(cases: dict, repeat: int) -> tuple[dict, dict]:
    """Best time of each case over ``repeat`` rounds, the cases taking turns in every round
    (the machine's load changes: taking turns keeps the ratios fair)."""
    results = {k: f() for k, f in cases.items()}  # warm-up (numba compilation)
    best = dict.fromkeys(cases, np.inf)
    for _ in range(repeat):
        for k, f in cases.items():
            t0 = time.perf_counter()
            f()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best, results


def rel_err(x, ref) -> tuple[float, float]:
    e = np.abs(np.asarray(x) - ref) / ref
    return float(np.max(e)), float(np.median(e))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()

    import eqsig.sdof
    import pyrotd

    pyrotd.processes = 1  # same single process for everyone
    dt = 0.01
    acc = synthetic_record(120.0, dt, seed=1)
    periods = default_periods(100, 0.02, 10.0)
    w = 2 * np.pi / periods
    zeta = 0.05

    t0 = time.perf_counter()
    ref = sdof_peaks(acc, dt, periods, zeta, points_per_period=2000, refine=False)
    t_ref = time.perf_counter() - t0
    sd_ref, sv_ref, sa_ref = ref.T
    psa_ref = w**2 * sd_ref

    def ours_1thread():
        numba.set_num_threads(1)
        try:
            return response_spectrum(acc, dt, periods, zeta)
        finally:
            numba.set_num_threads(threads)

    threads = numba.get_num_threads()
    cases = {
        "ours": lambda: response_spectrum(acc, dt, periods, zeta),
        "ours1": ours_1thread,
        "ours10": lambda: response_spectrum(acc, dt, periods, zeta, points_per_period=10),
        "eq": lambda: eqsig.sdof.pseudo_response_spectra(acc / 100, dt, periods, zeta),
        "eqt": lambda: eqsig.sdof.true_response_spectra(acc / 100, dt, periods, zeta),
        "pr": lambda: pyrotd.calc_spec_accels(dt, acc / G, 1 / periods, zeta),
    }
    times, results = interleaved_times(cases, args.repeat)
    t_ours, t_ours1, t_eq, t_eqt, t_pr = (times[k] for k in ("ours", "ours1", "eq", "eqt", "pr"))
    spec, eq, eqt, pr = (results[k] for k in ("ours", "eq", "eqt", "pr"))
    spec10, t_ours10 = results["ours10"], times["ours10"]
    psa_pr = np.asarray(pr.spec_accel) * G
    psa_eq = np.asarray(eq[2]) * 100
    sa_eqt = np.asarray(eqt[2]) * 100

    rows = [
        (
            f"quakedrive response_spectrum ({threads} threads)",
            t_ours,
            rel_err(spec.psa_cm_s2, psa_ref),
            rel_err(spec.sa_cm_s2, sa_ref),
        ),
        (
            "quakedrive response_spectrum (1 thread)",
            t_ours1,
            rel_err(spec.psa_cm_s2, psa_ref),
            rel_err(spec.sa_cm_s2, sa_ref),
        ),
        (
            "quakedrive, points_per_period=10",
            t_ours10,
            rel_err(spec10.psa_cm_s2, psa_ref),
            rel_err(spec10.sa_cm_s2, sa_ref),
        ),
        ("eqsig pseudo_response_spectra", t_eq, rel_err(psa_eq, psa_ref), None),
        ("eqsig true_response_spectra", t_eqt, None, rel_err(sa_eqt, sa_ref)),
        ("pyrotd calc_spec_accels", t_pr, rel_err(psa_pr, psa_ref), None),
    ]
    print(f"record 120 s at 100 Hz ({acc.size} samples), 100 periods 0.02-10 s, damping {zeta}")
    print(f"reference (T/2000 sub-steps): {t_ref:.2f} s\n")

    def fmt(e):
        return "-" if e is None else f"{100 * e[0]:.3g} % / {100 * e[1]:.2g} %"

    print(
        "| method | time [ms] | x quakedrive time | PSA error max / median "
        "| SA error max / median |"
    )
    print("|---|---:|---:|---:|---:|")
    for name, t, epsa, esa in rows:
        print(f"| {name} | {1e3 * t:.1f} | {t / t_ours:.1f} | {fmt(epsa)} | {fmt(esa)} |")

    short = periods < 0.06
    print(
        f"\nshort periods (T < 0.06 s, {short.sum()} periods): max PSA error "
        f"quakedrive {100 * rel_err(spec.psa_cm_s2[short], psa_ref[short])[0]:.3g} %, "
        f"eqsig {100 * rel_err(psa_eq[short], psa_ref[short])[0]:.3g} %, "
        f"pyrotd {100 * rel_err(psa_pr[short], psa_ref[short])[0]:.3g} %"
    )
    print(
        f"speed-up over eqsig pseudo_response_spectra: {t_eq / t_ours:.1f}x "
        f"({t_eq / t_ours1:.1f}x on one thread) "
        f"(goal >= 10x); quakedrive PSA max error {100 * rows[0][2][0]:.3g} % (goal <= 0.1 %)"
    )

    # JMA intensity of a 300 s three-component record
    rec = [synthetic_record(300.0, dt, seed=s) for s in (2, 3, 4)]
    rec[2] *= 0.5
    jt, jr = interleaved_times({"jma": lambda: jma_intensity(*rec, dt)}, args.repeat)
    t_jma, j = jt["jma"], jr["jma"]
    print(
        f"\nJMA intensity, 300 s x 3 components at 100 Hz: {1e3 * t_jma:.1f} ms "
        f"(I = {j.intensity:.3f}, reported {j.reported}, class {j.klass})"
    )


if __name__ == "__main__":
    main()
