"""quakedrive.threads.parallel_for and the lane kernel's blocks on threads: every task once,
errors raised in the caller, and the same numbers on one thread and on two."""

from __future__ import annotations

import sys
import threading
from pathlib import Path

import numba
import numpy as np
import pytest

from quakedrive.threads import parallel_for

sys.path.insert(0, str(Path(__file__).parent))


@pytest.mark.parametrize("nthreads", [1, 2, 5])
@pytest.mark.parametrize("n", [0, 1, 7, 100])
def test_every_task_runs_exactly_once(n, nthreads):
    seen = []
    lock = threading.Lock()

    def task(i):
        with lock:
            seen.append(i)

    parallel_for(n, task, nthreads)
    assert sorted(seen) == list(range(n))


def test_two_threads_run_at_once():
    """Two tasks that each wait for the other finish only if they run concurrently."""
    barrier = threading.Barrier(2, timeout=10)
    parallel_for(2, lambda i: barrier.wait(), 2)


@pytest.mark.parametrize("nthreads", [1, 2])
def test_the_first_error_is_raised_in_the_caller_and_no_new_task_starts(nthreads):
    started = []

    def task(i):
        started.append(i)
        if i == 3:
            raise ValueError("task 3 failed")

    with pytest.raises(ValueError, match="task 3 failed"):
        parallel_for(1000, task, nthreads)
    assert 3 in started and len(started) < 1000


def test_the_lane_kernel_gives_the_same_numbers_on_one_thread_and_on_two():
    """Blocks on two threads (numba.set_num_threads(2)) against one: every column bit for bit
    (27 cases: 4 blocks, the last one ragged)."""
    import quakedrive.simulation as S
    from test_lane_kernel import _mixed_motion

    m = _mixed_motion()
    before = numba.get_num_threads()
    out = []
    try:
        for n in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(n)
            out.append(
                S.simulate_batch(m, scales=np.linspace(0.1, 3.0, 9), speeds_kmh=[5.0, 60.0, 120.0])
            )
    finally:
        numba.set_num_threads(before)
    a, b = out
    assert len(a) == 27
    for col in a.columns:
        if a[col].dtype.kind == "f":
            assert np.array_equal(a[col].to_numpy(), b[col].to_numpy(), equal_nan=True), col
        else:
            assert a[col].tolist() == b[col].tolist(), col
