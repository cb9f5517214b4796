"""Benchmark of ``quakedrive sweep``: cases per second with 1 and 2 Dask workers, and the
overhead per task against the kernel's time.

Baselines, measured in this one process before the sweeps:

* kernel   -- ``simulate_batch`` alone on each task's prepared motion (numba on 1 thread, as on a
  worker);
* run_task -- the whole task in-process, serially: read the record, prepare it, intensity
  measures, ``simulate_batch`` (what one worker does per task).

Then the same sweep on a LocalCluster of 1 and of 2 worker processes (one thread each; workers
warmed up first so that imports and numba's cache load are not counted). Per task, the sweep's
cost is ``wall x workers / tasks``; the overhead is that minus run_task (scheduling, pickling,
the result's transfer, writing its Parquet part); it is also given against the workers' own
compute time of the tasks (Dask's task stream), which does not depend on the in-process
baseline. Goal: >= 1.7x cases/s from 1 to 2 workers.

Run:  python benchmarks/bench_sweep.py [--records 8] [--samples 3000] [--levels 4] [--speeds 2]
"""

from __future__ import annotations

import argparse
import logging
import os
import tempfile
import time
from pathlib import Path

import numpy as np

DT = 0.01


def make_spec(folder: Path, records: int, samples: int, levels: int, speeds: int) -> Path:
    data = folder / "data"
    data.mkdir()
    t = np.arange(samples) * DT
    env = np.sin(np.pi * t / t[-1]) ** 2
    for i in range(records):
        acc = 100.0 * env[:, None] * np.random.default_rng(i).standard_normal((samples, 3))
        np.savetxt(data / f"r{i:03d}.txt", acc, fmt="%.5f")
    pga = [100.0 * (k + 1) for k in range(levels)]
    spd = [80.0 + 20.0 * k for k in range(speeds)]
    spec = folder / "spec.toml"
    spec.write_text(
        'records = "data/*.txt"\n'
        'reader_options = { format = "text", columns = ["NS", "EW", "UD"], units = "cm/s2", '
        f"dt = {DT} }}\n"
        f'pga_cm_s2 = {pga}\nspeed_kmh = {spd}\nvehicles = ["compact"]\n'
    )
    return spec


def _warm(n: int = 200) -> int:
    """Run on each worker: import the model and load numba's cache with a tiny batch."""
    import numba

    from quakedrive.records import GroundMotion
    from quakedrive.simulation import prepare, simulate_batch

    numba.set_num_threads(1)
    a = np.sin(np.arange(n) * 0.1) * 50.0
    gm = GroundMotion.from_arrays(DT, NS=a, EW=a, UD=a * 0.1)
    simulate_batch(prepare(gm), scales=[1.0], speeds_kmh=[100.0])
    return 0


def baselines(spec) -> tuple[float, float]:
    """Serial in-process seconds per task: (kernel only, whole run_task)."""
    import numba

    from quakedrive.io import read
    from quakedrive.simulation import prepare, simulate_batch
    from quakedrive.sweep import enumerate_tasks, run_task

    numba.set_num_threads(1)
    _warm()
    tasks = enumerate_tasks(spec)
    t_kernel = 0.0
    for task in tasks:
        rec = task.record
        motion = prepare(read(*rec.files, **dict(rec.reader_options)), transverse=rec.transverse)
        scales = [p / np.abs(motion.y).max() for p in task.levels]
        t0 = time.perf_counter()
        simulate_batch(motion, scales=scales, speeds_kmh=list(task.speeds_kmh))
        t_kernel += time.perf_counter() - t0
    t0 = time.perf_counter()
    for task in tasks:
        df = run_task(task)
        assert (df.status != "failed").all(), df.message.iloc[0]
    t_task = time.perf_counter() - t0
    return t_kernel / len(tasks), t_task / len(tasks)


def sweep_time(spec, workers: int, out: Path) -> tuple[float, float]:
    """Wall time [s] of the sweep, and the workers' total compute time [s] of its tasks."""
    from distributed import Client, LocalCluster, get_task_stream

    from quakedrive.sweep import run_sweep

    with (
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        client.run(_warm)
        with get_task_stream(client) as ts:
            t0 = time.perf_counter()
            res = run_sweep(spec, out, client=client)
            wall = time.perf_counter() - t0
        compute = sum(
            ss["stop"] - ss["start"]
            for rec in ts.data
            for ss in rec["startstops"]
            if ss["action"] == "compute"
        )
    assert res.run_cases == res.total_cases and res.summary["failed"] == 0
    return wall, compute


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--records", type=int, default=16)
    ap.add_argument("--samples", type=int, default=6000, help="samples per record (dt 0.01 s)")
    ap.add_argument("--levels", type=int, default=4)
    ap.add_argument("--speeds", type=int, default=2)
    args = ap.parse_args()

    from quakedrive.sweep import load_spec

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        spec = load_spec(make_spec(tmp, args.records, args.samples, args.levels, args.speeds))
        n_tasks = len(spec.records)
        n_cases = spec.n_cases
        print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
        print(
            f"sweep: {n_tasks} tasks x {n_cases // n_tasks} cases = {n_cases} cases, "
            f"records of {args.samples} samples ({(args.samples - 1) * DT:.0f} s at dt {DT} s)"
        )
        k, r = baselines(spec)
        walls = {n: sweep_time(spec, n, tmp / f"out{n}") for n in (1, 2)}

    print()
    print(f"{'baseline (in-process, 1 thread)':34s} {'s/task':>9s} {'cases/s':>9s}")
    print(f"{'kernel (simulate_batch)':34s} {k:9.4f} {n_cases / n_tasks / k:9.1f}")
    print(f"{'run_task (read+prepare+IMs+kernel)':34s} {r:9.4f} {n_cases / n_tasks / r:9.1f}")
    print()
    hdr = (
        f"{'workers':>7s} {'wall [s]':>9s} {'cases/s':>9s} {'speed-up':>9s} {'s/task':>9s} "
        f"{'compute/task':>13s} {'overhead/task':>14s} {'vs run_task':>12s} "
        f"{'overhead/kernel':>16s}"
    )
    print(hdr)
    w1 = walls[1][0]
    for n, (w, compute) in walls.items():
        per_task = w * n / n_tasks
        c = compute / n_tasks
        print(
            f"{n:7d} {w:9.3f} {n_cases / w:9.1f} {w1 / w:9.2f} {per_task:9.4f} {c:13.4f} "
            f"{per_task - c:14.4f} {per_task - r:12.4f} {(per_task - c) / k:16.3f}"
        )
    print("(s/task = wall x workers / tasks; overhead/task = s/task - the workers' compute/task)")
    print(f"\nspeed-up 1 -> 2 workers: {w1 / walls[2][0]:.2f} (goal >= 1.7)")
    print(f"load average at the end: {os.getloadavg()[0]:.2f} (other processes share the cores)")


if __name__ == "__main__":
    main()
