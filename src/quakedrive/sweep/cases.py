"""Cases, case ids and tasks of a sweep.

A *case* is one record x vehicle x road azimuth (x deck) (x driver) x PGA level x speed.  A
*task* is what one Dask worker integrates in one call of ``simulate_batch``: one record x
vehicle x azimuth (x deck) (x driver) with a block of its levels x speeds (all of them unless
the spec's ``batch_size`` is smaller).
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass, field, replace
from typing import NamedTuple

from quakedrive.sweep.drivers import DriverSpec, case_key
from quakedrive.sweep.spec import DeckSpec, RecordSpec, SweepSpec, VehicleSpec

#: Hex digits kept of the SHA-256 case id (80 bits: no collision in any feasible sweep).
CASE_ID_DIGITS = 20
TASK_ID_DIGITS = 16


def azimuth_key(record: RecordSpec, azimuth_deg: float | None) -> str:
    """The road-azimuth part of a case id: a number [deg], or the record's transverse choice."""
    if azimuth_deg is None:
        azimuth_deg = record.azimuth_deg
    if azimuth_deg is None:
        return f"transverse={record.transverse}"
    return repr(float(azimuth_deg))


def case_id(
    record: RecordSpec,
    vehicle: VehicleSpec,
    azimuth_deg: float | None,
    speed_kmh: float,
    pga_cm_s2: float | None,
    deck_key: str | None = None,
    driver_key: str | None = None,
) -> str:
    """Stable id of one case: SHA-256 of its record name, files, vehicle, azimuth, speed, PGA
    (and deck: ``DeckSpec.key``, only when not None, so that ground cases keep their ids; and
    driver: :func:`quakedrive.sweep.drivers.case_key`, only when not None, so that open-loop
    cases keep their ids).

    The files are taken relative to the spec's folder and numbers by their ``repr`` as floats,
    so the same spec gives the same ids on any machine and in any working directory.
    """
    key = _id_key(record, vehicle, azimuth_deg, deck_key, driver_key)
    key["speed_kmh"] = repr(float(speed_kmh))
    key["pga_cm_s2"] = _pga_key(pga_cm_s2)
    blob = json.dumps(key, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:CASE_ID_DIGITS]


def _id_key(record, vehicle, azimuth_deg, deck_key, driver_key=None) -> dict:
    key = {
        "record": record.name,
        "files": list(record.file_keys),
        "vehicle": vehicle.key,
        "azimuth": azimuth_key(record, azimuth_deg),
    }
    if deck_key is not None:
        key["deck"] = deck_key
    if driver_key is not None:  # "driver" sorts after "deck", before "files"
        key["driver"] = driver_key
    return key


def _pga_key(pga_cm_s2) -> str:
    return "unscaled" if pga_cm_s2 is None else repr(float(pga_cm_s2))


def case_ids(
    record, vehicle, azimuth_deg, levels, speeds, deck_key=None, driver_key=None
) -> list[str]:
    """:func:`case_id` of every ``levels x speeds`` case (level-major), the same ids, made
    from one JSON template of the block: the JSON of the key is built once with two
    placeholders and only the level and the speed are put in per case (the client enumerates
    10^6 cases in a few seconds)."""
    key = _id_key(record, vehicle, azimuth_deg, deck_key, driver_key)
    mark = "\x00" + hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()
    key["speed_kmh"], key["pga_cm_s2"] = mark + "S", mark + "P"
    blob = json.dumps(key, sort_keys=True, separators=(",", ":"))
    s_mark, p_mark = json.dumps(mark + "S"), json.dumps(mark + "P")
    i, j = blob.index(p_mark), blob.index(s_mark)  # "pga_cm_s2" sorts before "speed_kmh"
    head, mid, tail = blob[:i], blob[i + len(p_mark) : j], blob[j + len(s_mark) :]
    sha = hashlib.sha256
    sp = [json.dumps(repr(float(v))) for v in speeds]
    out = []
    for lv in levels:
        pre = head + json.dumps(_pga_key(lv)) + mid
        out += [sha((pre + v + tail).encode()).hexdigest()[:CASE_ID_DIGITS] for v in sp]
    return out


class Case(NamedTuple):
    """One case of a sweep (see :func:`case_id`); a named tuple: 10^6 of them are made by the
    client in well under a second."""

    case_id: str
    pga_cm_s2: float | None
    speed_kmh: float


@dataclass(frozen=True)
class Task:
    """One unit of work: a record x vehicle x azimuth (x deck x driver) and a block of levels x
    speeds.

    Attributes
    ----------
    task_id : str
        Hash of the task's case ids (its Parquet part is ``part-<task_id>.parquet``).
    record : RecordSpec
        Sent as paths and reader options: the worker reads the files itself.
    vehicle : VehicleSpec
    azimuth_deg : float or None
        Road azimuth [deg]; None = the record's own choice.
    band_hz : tuple of float
        Band-pass corners [Hz].
    levels : tuple
        Target PGA levels [cm/s2] of this task (``(None,)`` = unscaled).
    speeds_kmh : tuple of float
        Speeds [km/h] of this task.
    cases : tuple of Case
        ``levels x speeds`` in level-major order.
    deck : DeckSpec or None
        The structure the vehicle runs on (None: the ground).
    driver : DriverSpec or None
        The driver (None or its ``params`` None: the open loop).
    braking : BrakingScenario or None
        The early-warning braking (only with a driver).
    record_sha256 : str
        Hash of the record's file contents, set by the client for the worker's record cache
        (:mod:`quakedrive.sweep.runner`); "" = unknown (no caching).  Not part of the task's
        identity.
    """

    task_id: str
    record: RecordSpec
    vehicle: VehicleSpec
    azimuth_deg: float | None
    band_hz: tuple[float, float]
    levels: tuple[float | None, ...]
    speeds_kmh: tuple[float, ...]
    cases: tuple[Case, ...]
    deck: DeckSpec | None = None
    driver: DriverSpec | None = None
    braking: object = None
    record_sha256: str = field(default="", compare=False)

    @property
    def n_cases(self) -> int:
        return len(self.cases)

    def __reduce__(self):
        """Pickled as its definition, not its cases: the worker rebuilds the case ids
        (:func:`make_task`, a few us per case) and the client sends a few hundred bytes per
        task instead of its case list (which cost it ~5 us per case to serialise)."""
        args = (self.record, self.vehicle, self.azimuth_deg, self.band_hz, self.levels)
        more = (self.speeds_kmh, self.deck, self.record_sha256, self.driver, self.braking)
        return (_rebuild_task, (*args, *more))


def _blocks(levels: tuple, speeds: tuple, batch_size: int | None):
    """Split levels x speeds into rectangular blocks of at most ``batch_size`` cases."""
    if batch_size is None or batch_size >= len(levels) * len(speeds):
        yield levels, speeds
        return
    if batch_size >= len(speeds):
        per = batch_size // len(speeds)
        for i in range(0, len(levels), per):
            yield levels[i : i + per], speeds
    else:
        for lev in levels:
            for j in range(0, len(speeds), batch_size):
                yield (lev,), speeds[j : j + batch_size]


def make_task(
    record: RecordSpec,
    vehicle: VehicleSpec,
    azimuth_deg: float | None,
    band_hz: tuple[float, float],
    levels: tuple,
    speeds: tuple,
    deck: DeckSpec | None = None,
    driver: DriverSpec | None = None,
    braking=None,
) -> Task:
    """Build a :class:`Task` (case ids and task id included) for a block of levels x speeds."""
    dk = None if deck is None else deck.key
    ids = iter(
        case_ids(record, vehicle, azimuth_deg, levels, speeds, dk, case_key(driver, braking))
    )
    cases = tuple(Case(next(ids), p, s) for p in levels for s in speeds)
    return Task(
        task_id=cases_hash(c.case_id for c in cases),
        record=record,
        vehicle=vehicle,
        azimuth_deg=azimuth_deg,
        band_hz=band_hz,
        levels=tuple(levels),
        speeds_kmh=tuple(speeds),
        cases=cases,
        deck=deck,
        driver=driver,
        braking=braking,
    )


def _rebuild_task(
    record, vehicle, azimuth_deg, band_hz, levels, speeds, deck, record_sha256, driver, braking
):
    task = make_task(record, vehicle, azimuth_deg, band_hz, levels, speeds, deck, driver, braking)
    return replace(task, record_sha256=record_sha256) if record_sha256 else task


def enumerate_tasks(spec: SweepSpec) -> list[Task]:
    """Every task of a sweep, in record, vehicle, azimuth, deck, driver, level, speed order.

    The tasks' cases are exactly the Cartesian product records x vehicles x azimuths x
    decks x drivers x levels x speeds (:attr:`SweepSpec.n_cases` of them), each once.
    """
    levels = (None,) if spec.pga_cm_s2 is None else spec.pga_cm_s2
    azimuths = (None,) if spec.azimuths_deg is None else spec.azimuths_deg
    decks = (None,) if spec.decks is None else spec.decks
    drivers = (None,) if spec.drivers is None else spec.drivers
    axes = itertools.product(spec.records, spec.vehicles, azimuths, decks, drivers)
    tasks = []
    for rec, veh, az, dk, drv in axes:
        brk = None if drv is None or drv.is_open_loop else spec.braking
        for lv, sp in _blocks(levels, spec.speed_kmh, spec.batch_size):
            tasks.append(make_task(rec, veh, az, spec.band_hz, lv, sp, dk, drv, brk))
    return tasks


def subtasks(t: Task, ids) -> list[Task]:
    """The part of task ``t`` whose case ids are in ``ids``: ``[t]`` if all, else one task per
    case (the rare path of a task partly stored: no finished case is run twice)."""
    cases = [c for c in t.cases if c.case_id in ids]
    if len(cases) == len(t.cases):
        return [t]
    return [
        make_task(
            t.record,
            t.vehicle,
            t.azimuth_deg,
            t.band_hz,
            (c.pga_cm_s2,),
            (c.speed_kmh,),
            t.deck,
            t.driver,
            t.braking,
        )
        for c in cases
    ]


def remaining_tasks(tasks: list[Task], done: set[str]) -> list[Task]:
    """The tasks with the cases not in ``done`` (tasks whose cases are all done are dropped;
    a task partly done, possible only if parts were removed by hand, gives
    :func:`subtasks` of its missing cases)."""
    out: list[Task] = []
    for t in tasks:
        missing = {c.case_id for c in t.cases if c.case_id not in done}
        if missing:
            out += subtasks(t, missing)
    return out


def cases_hash(case_ids) -> str:
    """The id of a set of cases: SHA-256 of the sorted case ids (16 hex digits).

    A task's id, a batch's id and a part's name are all this hash of their cases, so a task
    run twice, or a batch rebuilt from a stored part, names the same file.
    """
    blob = ",".join(sorted(case_ids)).encode()
    return hashlib.sha256(blob).hexdigest()[:TASK_ID_DIGITS]


@dataclass(frozen=True)
class Batch:
    """One Dask task: a few :class:`Task` blocks (possibly of several records), one part.

    Attributes
    ----------
    batch_id : str
        :func:`cases_hash` of all its cases: the name of the part it writes
        (``part-<batch_id>.parquet``); a batch of one task has that task's id.
    tasks : tuple of Task
    """

    batch_id: str
    tasks: tuple[Task, ...]

    @property
    def n_cases(self) -> int:
        return sum(t.n_cases for t in self.tasks)

    @property
    def case_ids(self) -> list[str]:
        return [c.case_id for t in self.tasks for c in t.cases]


def make_batch(tasks) -> Batch:
    tasks = tuple(tasks)
    return Batch(cases_hash(c.case_id for t in tasks for c in t.cases), tasks)


def make_batches(tasks: list[Task], batch_size: int | None) -> list[Batch]:
    """Pack consecutive tasks into batches of at most ``batch_size`` cases.

    The tasks come in record-major order, so a batch holds few records and a worker reads
    each of them once (:mod:`quakedrive.sweep.runner` caches it).  A task larger than
    ``batch_size`` (only without ``batch_size``: :func:`_blocks` splits them) is a batch
    alone; ``batch_size`` None gives one batch per task.
    """
    if batch_size is None:
        return [Batch(t.task_id, (t,)) for t in tasks]
    out: list[Batch] = []
    cur: list[Task] = []
    n = 0
    for t in tasks:
        if cur and n + t.n_cases > batch_size:
            out.append(make_batch(cur))
            cur, n = [], 0
        cur.append(t)
        n += t.n_cases
    if cur:
        out.append(make_batch(cur))
    return out
