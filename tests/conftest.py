"""Shared fixtures: the real records under ../shared/records (skipped when absent)."""

from __future__ import annotations

import contextlib
import fcntl
import logging
import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
RECORDS = Path(os.environ.get("QUAKEDRIVE_RECORDS", ROOT.parent / "shared" / "records"))


#: a tiny three-component motion for the compile-ahead children below
_TINY_MOTION = """
import numpy as np
from quakedrive import simulation as S
from quakedrive.motion import RoadMotion
a = np.zeros(64)
a[8] = 1.0
m = RoadMotion(0.01, a, a, a)
"""
#: compiles the scalar kernel (kernel.run_batch): one case with the lane kernel switched off
_SCALAR_WARMUP = (
    _TINY_MOTION
    + """
S.USE_LANES = False
S.simulate_batch(m, scales=[1.0], speeds_kmh=[100.0], vehicle="compact")
"""
)
#: compiles the lane kernel's braking variant (lanes.block_kernel(True, True))
_LANE_BRAKING_WARMUP = (
    _TINY_MOTION
    + """
braking = {"warning_time_s": 0.1, "decel_g": 0.3}
kw = {"vehicle": "compact", "driver": "average", "braking": braking}
S.simulate_batch(m, scales=[1.0] * 8, speeds_kmh=[100.0] * 8, **kw)
"""
)


#: compiles the lane kernel's general tyre form (a curvature factor E != 0: every library
#: vehicle but the paper's compact, whose E = 0 runs the flat form, lanes.run_batch_lanes)
_LANE_CURVED_WARMUP = (
    _TINY_MOTION
    + """
S.simulate_batch(m, scales=[1.0] * 8, speeds_kmh=[100.0] * 8, vehicle="sedan")
"""
)


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels(tmp_path_factory):
    """On a cold numba cache (a fresh clone), compile both kernels (and the lane kernel's
    braking and general-tyre specialisations) before the first test, in child processes at
    once, so that no test -- nor each Dask worker of a sweep test -- compiles them again; on a
    warm cache nothing runs.

    With pytest-xdist every worker runs this fixture: a lock in the folder the workers share
    lets the first compile while the others wait, then find the cache warm (two workers
    compiling the same kernels at once would take twice as long on two cores)."""
    from quakedrive import kernel, lanes
    from quakedrive.numba_cache import CompileAhead, is_cached
    from quakedrive.studies.paper import _KERNEL_WARMUP

    shared = tmp_path_factory.getbasetemp().parent  # the same for every xdist worker
    with open(shared / "quakedrive-compile.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file is closed
        jobs = []
        if not is_cached(lanes.block_kernel(False, True)):
            jobs.append(CompileAhead(_KERNEL_WARMUP))
        if not is_cached(lanes.block_kernel(True, True)):
            jobs.append(CompileAhead(_LANE_BRAKING_WARMUP))
        if not is_cached(lanes.block_kernel(False, False)):
            jobs.append(CompileAhead(_LANE_CURVED_WARMUP))
        if not is_cached(kernel.run_batch):
            jobs.append(CompileAhead(_SCALAR_WARMUP))
        for job in jobs:
            job.wait()  # a child that failed leaves the compilation to the first test that calls
    yield


@pytest.fixture(scope="session")
def records_dir() -> Path:
    """The shared real records; the test skips when the folder is absent (a user's clone)."""
    if not RECORDS.is_dir():
        pytest.skip(f"real records not found at {RECORDS} (set QUAKEDRIVE_RECORDS)")
    return RECORDS


@contextlib.contextmanager
def local_dask_client(processes: bool = True, n_workers: int = 2):
    """A Dask client on a LocalCluster of ``n_workers`` single-thread workers (worker processes,
    or threads of this process when ``processes`` is False: faster to start, no kills)."""
    from distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=processes,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


@pytest.fixture(scope="module")
def process_client():
    """A client on 2 worker processes, shared by the tests of a module."""
    with local_dask_client(processes=True) as client:
        yield client


@pytest.fixture(scope="module")
def thread_client():
    """A client on 2 worker threads of this process, shared by the tests of a module."""
    with local_dask_client(processes=False) as client:
        yield client
