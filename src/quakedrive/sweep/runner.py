"""What a worker does with one task: read the record, prepare it, run ``simulate_batch``.

:func:`run_task` is the default *case runner* of :func:`quakedrive.sweep.run_sweep`; any
function ``runner(task) -> pandas.DataFrame`` with one row per case of the task (columns of
:data:`quakedrive.sweep.store.COLUMNS`) can replace it (tests and benchmarks do).  The worker
receives only paths and reader options and reads the files itself, so no arrays travel from the
client.

A task that cannot be run (the record does not read, the model raises) is not an exception: it
becomes one row per case with ``status = "failed"`` and the reason in ``message``, and the sweep
goes on.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict

import numpy as np
import pandas as pd

from quakedrive import indices
from quakedrive.sweep.cases import Task

#: measures of the applied motion a row gets here, scaled to its case (the others come
#: from simulate_batch)
_SCALED_HERE = ("pgd_transverse_cm", "si_cm_s", "arias_m_s")
#: Shown in ``message`` when the whole task failed, before the reason.
FAILED = "failed"


def _base_rows(task: Task, station: str | None = None) -> list[dict]:
    rows = [
        {
            "case_id": c.case_id,
            "task_id": task.task_id,
            "record": task.record.name,
            "station": station if station is not None else task.record.name,
            "vehicle": task.vehicle.label,
            "azimuth_deg": np.nan if task.azimuth_deg is None else float(task.azimuth_deg),
            "speed_kmh": float(c.speed_kmh),
            "pga_target_cm_s2": np.nan if c.pga_cm_s2 is None else float(c.pga_cm_s2),
        }
        for c in task.cases
    ]
    if task.deck is not None:  # a sweep with decks: which one (ground cases have no column)
        for r in rows:
            r["deck"] = task.deck.label
    drv = "none" if task.driver is None else task.driver.label
    for r in rows:  # every row (simulate_batch's own column; "none": the open loop)
        r["driver"] = drv
    return rows


def failed_rows(task: Task, message: str, station: str | None = None) -> pd.DataFrame:
    """One row per case of ``task`` with status ``"failed"`` and ``message``."""
    rows = _base_rows(task, station)
    for r in rows:
        r.update(status=FAILED, message=" ".join(str(message).split()), events="[]")
    return pd.DataFrame(rows)


def _describe(err: BaseException) -> str:
    from quakedrive.errors import QuakedriveError

    if isinstance(err, QuakedriveError):
        return str(err)
    return f"{type(err).__name__}: {err}"


def _one_numba_thread_on_dask_workers() -> None:
    """On a Dask worker, the kernel's ``prange`` gets one thread: the parallelism is the
    workers' (one task per worker thread); more would oversubscribe the cores."""
    try:
        from distributed import get_worker

        get_worker()
    except (ImportError, ValueError):
        return
    import numba

    numba.set_num_threads(1)


class RecordCache:
    """A worker's bounded cache of read and prepared records, keyed by their content hash.

    A batch (:class:`quakedrive.sweep.cases.Batch`) holds several tasks of the same record
    (vehicles, azimuths, decks, blocks of levels x speeds) and a worker usually gets
    consecutive batches of the same records: each is read once per worker, not once per task.
    The key is the hash of the record files' bytes that the client computed
    (``Task.record_sha256``) with the reader options (and, for a prepared motion, the azimuth
    and band), so a changed file is never served from the cache.  Least recently used entries
    are dropped beyond ``max_bytes`` of arrays or ``max_entries`` entries.
    """

    def __init__(self, max_bytes: int = 256 << 20, max_entries: int = 64):
        self.max_bytes, self.max_entries = max_bytes, max_entries
        self._d: OrderedDict = OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()
        self.hits = self.misses = 0

    @staticmethod
    def nbytes(obj) -> int:
        """Bytes of the numpy arrays among ``obj``'s attributes (one level deep)."""
        n = 0
        for v in getattr(obj, "__dict__", {}).values():
            if isinstance(v, np.ndarray):
                n += v.nbytes
            elif hasattr(v, "__dict__"):
                n += sum(a.nbytes for a in vars(v).values() if isinstance(a, np.ndarray))
        return n

    def get(self, key, make):
        """The cached value of ``key``, else ``make()`` stored (not when ``key`` is None)."""
        if key is None:
            return make()
        with self._lock:
            if key in self._d:
                self._d.move_to_end(key)
                self.hits += 1
                return self._d[key][0]
        value = make()  # outside the lock: an exception is not cached
        size = self.nbytes(value)
        with self._lock:
            self.misses += 1
            if key not in self._d and size <= self.max_bytes:
                self._d[key] = (value, size)
                self._bytes += size
                while self._d and (self._bytes > self.max_bytes or len(self._d) > self.max_entries):
                    _, (_, s) = self._d.popitem(last=False)
                    self._bytes -= s
        return value

    def clear(self) -> None:
        with self._lock:
            self._d.clear()
            self._bytes = 0
            self.hits = self.misses = 0


#: The cache of this worker process (one per process; its threads share it).
CACHE = RecordCache()


def _cache_key(task: Task, *more):
    if not task.record_sha256:
        return None
    rec = task.record
    return (task.record_sha256, repr(sorted(dict(rec.reader_options).items())), *more)


def _read_cached(task: Task):
    from quakedrive.io import read

    rec = task.record
    return CACHE.get(_cache_key(task, "read"), lambda: read(*rec.files, **dict(rec.reader_options)))


def _prepare_cached(task: Task, gm):
    """The prepared (unscaled, ground) motion and its transverse PGA."""
    from quakedrive.simulation import prepare

    rec = task.record
    az = task.azimuth_deg if task.azimuth_deg is not None else rec.azimuth_deg

    def make():
        if az is None:
            return prepare(gm, pga=None, transverse=rec.transverse, band=task.band_hz)
        return prepare(gm, pga=None, azimuth=az, band=task.band_hz)

    key = _cache_key(task, "prepared", repr(az), rec.transverse, repr(tuple(task.band_hz)))
    return CACHE.get(key, make)


def driver_options(task: Task) -> dict:
    """``driver=`` and ``braking=`` of ``simulate_batch`` for ``task`` ({} for the open loop)."""
    if task.driver is None or task.driver.is_open_loop:
        return {}
    out: dict = {"driver": task.driver.params}
    if task.braking is not None:
        out["braking"] = task.braking
    return out


def run_task(task: Task) -> pd.DataFrame:
    """Run one task on a worker: read, prepare, scale and integrate its cases.

    Steps: ``quakedrive.io.read(*files, **reader_options)``; ``simulation.prepare`` with the
    task's azimuth (or the record's transverse choice) and band, unscaled; the scale factor of
    each level is ``pga_target / PGA_transverse`` of the prepared ground motion (paper's step 4:
    one factor for all three components); with a deck, the motion is then filtered by it
    (``deck.apply_deck``: linear, so scaling before or after is the same) and the intensity
    columns are the deck motion's (the ground's PGA is ``ground_pga_transverse_cm_s2``);
    ``simulate_batch`` for the levels x speeds, with ``driver=`` (the task's
    :class:`~quakedrive.driver.DriverParams`) and ``braking=`` when the task has them (the
    open loop passes neither).  The read and the prepared motion come from the worker's
    :data:`CACHE` when the task carries its record's hash.

    Returns
    -------
    pandas.DataFrame
        One row per case of the task, in the task's order.
    """
    from quakedrive.simulation import simulate_batch
    from quakedrive.vehicle import get_vehicle

    _one_numba_thread_on_dask_workers()
    rec = task.record
    try:
        gm = _read_cached(task)
    except Exception as err:  # a bad record must not stop the sweep
        return failed_rows(task, f"cannot read the record: {_describe(err)}")
    station = gm.station.code if getattr(gm, "station", None) is not None else rec.name
    try:
        motion = _prepare_cached(task, gm)
        pga0 = motion.measures()["pga_transverse_cm_s2"]  # the ground's: targets refer to it
        if not pga0 > 0:
            return failed_rows(task, "the transverse motion is zero: cannot scale it", station)
        if task.deck is not None:
            from quakedrive.deck import apply_deck

            motion = apply_deck(motion, task.deck.deck)
        ims = motion.measures()  # of the motion as applied (the deck's, with a deck)
        scales = [1.0 if p is None else p / pga0 for p in task.levels]
        res = simulate_batch(
            motion,
            scales=scales,
            speeds_kmh=list(task.speeds_kmh),
            vehicle=get_vehicle(task.vehicle.ref),
            **driver_options(task),
        )
    except Exception as err:  # numerical or model failure: rows, not a crash
        return failed_rows(task, _describe(err), station)

    rows = _base_rows(task, station)
    azimuth = float(getattr(motion, "azimuth_deg", np.nan))
    # simulate_batch returns its cases scale-major, the order of task.cases (levels x speeds);
    # each row is still checked to be its case's before it is taken
    recs = res.to_dict("records")
    for i, (row, case) in enumerate(zip(rows, task.cases, strict=True)):
        f = 1.0 if case.pga_cm_s2 is None else case.pga_cm_s2 / pga0
        rec = recs[i] if i < len(recs) else None
        if not (
            rec is not None
            and math.isclose(float(rec["scale"]), f, rel_tol=1e-9)
            and math.isclose(float(rec["speed_kmh"]), case.speed_kmh, rel_tol=1e-12)
        ):
            row.update(status=FAILED, message="simulate_batch returned no row for this case")
            continue
        out = dict(rec)
        out.pop("vehicle", None)
        out.pop("driver", None)  # the spec's label (as the vehicle's)
        row.update(out)  # pga_transverse_cm_s2, pgv_transverse_cm_s: the motion's times |f|
        row["azimuth_deg"] = azimuth
        row["scale"] = f
        for col in _SCALED_HERE:  # the measures simulate_batch does not give
            row[col] = indices.scale_measure(col, ims[col], f)
        if task.deck is not None:
            row["ground_pga_transverse_cm_s2"] = f * pga0
    return pd.DataFrame(rows)
