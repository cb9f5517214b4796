"""Independent compiled tasks shared out among threads (not part of the model).

The lane kernel's blocks are compiled ``nogil`` and write disjoint rows, so plain Python
threads run them in parallel, as many as numba's thread count (``numba.set_num_threads``,
``NUMBA_NUM_THREADS``), which every caller already sets: a sweep worker runs on one thread, the
benchmarks set one or all.  Tasks are handed out one at a time (dynamic scheduling: a block
that ends early, e.g. a spin-out, does not leave its thread idle).
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numba


def parallel_for(n: int, task: Callable[[int], None], nthreads: int | None = None) -> None:
    """Call ``task(i)`` for i = 0 ... n - 1 on ``nthreads`` threads (default
    ``numba.get_num_threads()``; this thread is one of them).

    The first exception raised by a task is raised here after every thread has stopped (the
    other threads take no new task once one has failed); one thread or one task runs in this
    thread alone, in order.
    """
    nthreads = numba.get_num_threads() if nthreads is None else int(nthreads)
    nthreads = max(1, min(nthreads, n))
    if nthreads == 1:
        for i in range(n):
            task(i)
        return
    lock = threading.Lock()
    state = {"next": 0, "error": None}

    def worker() -> None:
        while True:
            with lock:
                i = state["next"]
                if i >= n or state["error"] is not None:
                    return
                state["next"] = i + 1
            try:
                task(i)
            except BaseException as exc:  # noqa: BLE001 - re-raised in the caller below
                with lock:
                    if state["error"] is None:
                        state["error"] = exc
                return

    others = [threading.Thread(target=worker, daemon=True) for _ in range(nthreads - 1)]
    for t in others:
        t.start()
    worker()
    for t in others:
        t.join()
    if state["error"] is not None:
        raise state["error"]
