"""The results dataset of a sweep: Parquet parts written atomically, and read back deduplicated.

Layout of an output folder ``DIR``::

    DIR/part-<task_id>.parquet   one per finished task, one row per case
    DIR/_spec.toml               copy of the spec
    DIR/_manifest.json           spec hash, number of cases and tasks, columns, state
    DIR/_common_metadata         the Arrow schema of the parts (Parquet convention)
    DIR/_lock                    held by the one writer (:mod:`quakedrive.sweep.lock`)
    DIR/_tmp-*.parquet           a part being written (never read)

Names that start with ``_`` or ``.`` are skipped by Parquet readers (pyarrow, Spark, Dask), so
``pandas.read_parquet(DIR)`` reads exactly the finished parts.  A part is written to a
``_tmp-`` name and then renamed with :func:`os.replace`, which is atomic on POSIX file systems:
a crash at any moment leaves either the whole part or no part.

Each part carries, in its Parquet key-value metadata (key ``quakedrive``), the spec hash of the
sweep that wrote it, so that a reader can tell a folder whose parts all belong to its manifest
from one that mixes two sweeps (:func:`check_folder`).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from quakedrive.errors import InputError
from quakedrive.sweep.lock import LOCK_NAME, is_stale, read_lock

MANIFEST_NAME = "_manifest.json"
SPEC_NAME = "_spec.toml"
PART_PREFIX = "part-"
TMP_PREFIX = "_tmp-"
#: 2: parts carry their sweep's spec hash, the manifest the record files' hashes and the state
#: ``complete`` only when no case failed.  Folders of version 1 cannot be checked for mixing.
FORMAT_VERSION = 2
PART_META_KEY = b"quakedrive"
#: Manifest states written by a sweep; a reader may also see ``interrupted``
#: (:func:`sweep_state`: "running" without a live writer).
STATES = ("running", "complete", "incomplete")
#: Spare room [bytes] in a "running" manifest, so that its final state fits in place on a full
#: disk (:func:`write_manifest`).
MANIFEST_RESERVE = 1024

#: Columns of the results (one row per case), in order, with their Arrow types.
CASE_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("case_id", pa.string()),
    ("task_id", pa.string()),
    ("record", pa.string()),
    ("station", pa.string()),
    ("vehicle", pa.string()),
    ("driver", pa.string()),  # "none": the open loop (issue 11; older sweeps lack it)
    ("azimuth_deg", pa.float64()),
    ("speed_kmh", pa.float64()),
    ("pga_target_cm_s2", pa.float64()),
    ("scale", pa.float64()),
)
IM_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("pga_transverse_cm_s2", pa.float64()),
    ("pgv_transverse_cm_s", pa.float64()),
    ("pgd_transverse_cm", pa.float64()),
    ("jma_intensity", pa.float64()),
    ("si_cm_s", pa.float64()),
    ("arias_m_s", pa.float64()),
)
#: The summary columns of ``simulate_batch`` listed in docs/ARCHITECTURE.md (besides the case and
#: the intensity measures).  Any further column it returns is stored too (see
#: :func:`dataset_schema`).
SUMMARY_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("max_lateral_velocity_m_s", pa.float64()),
    ("max_yaw_rate_rad_s", pa.float64()),
    ("max_lateral_displacement_m", pa.float64()),
    ("final_yaw_angle_rad", pa.float64()),
    ("max_abs_acc_transverse_m_s2", pa.float64()),
    ("max_abs_acc_longitudinal_m_s2", pa.float64()),
    ("min_tyre_load_n", pa.float64()),
    ("max_load_transfer_ratio", pa.float64()),
    ("max_friction_use_front", pa.float64()),
    ("max_friction_use_rear", pa.float64()),
    ("lateral_displacement_envelope_m", pa.list_(pa.float64())),
    ("envelope_dt_s", pa.float64()),
    ("t_strong_motion_end_s", pa.float64()),
)
STATUS_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("events", pa.string()),
    ("status", pa.string()),
    ("message", pa.string()),
)
SCHEMA = pa.schema(
    [pa.field(n, t) for n, t in CASE_COLUMNS + IM_COLUMNS + SUMMARY_COLUMNS + STATUS_COLUMNS]
)
#: The columns every sweep stores (a sweep may store more: see :func:`dataset_schema`).
COLUMNS: tuple[str, ...] = tuple(SCHEMA.names)
STATUSES = ("ok", "lift-off", "spin-out", "failed")  #: simulation.STATUSES
SCHEMA_NAME = "_common_metadata"  #: the dataset's schema (the Parquet convention)


def dataset_schema(df: pd.DataFrame | None = None) -> pa.Schema:
    """The schema of a sweep's parts: :data:`SCHEMA` plus the runner's further columns.

    The further columns (those of ``df`` not in :data:`SCHEMA`, e.g. extra summary columns of
    ``simulate_batch``) go before ``events``, with the Arrow type of their values in ``df``
    (float64 where all are missing).  One sweep writes every part with one schema, so that the
    parts always read back as one table.
    """
    if df is None:
        return SCHEMA
    extra = [c for c in df.columns if c not in SCHEMA.names]
    fields = [f for f in SCHEMA if f.name not in ("events", "status", "message")]
    if extra:
        inferred = pa.Table.from_pandas(df[extra], preserve_index=False).schema
        for f in inferred:
            t = pa.float64() if pa.types.is_null(f.type) else f.type
            fields.append(pa.field(f.name, t))
    fields += [SCHEMA.field(n) for n in ("events", "status", "message")]
    return pa.schema(fields)


def write_schema(out: str | Path, schema: pa.Schema) -> None:
    """Store the dataset's schema as ``_common_metadata`` (atomically)."""
    final = Path(out) / SCHEMA_NAME
    tmp = Path(out) / f"{TMP_PREFIX}{SCHEMA_NAME}-{os.getpid()}"
    pq.write_metadata(schema, tmp)
    os.replace(tmp, final)


def read_schema(out: str | Path) -> pa.Schema | None:
    """The schema stored in ``out`` (None when no part has been written yet)."""
    p = Path(out) / SCHEMA_NAME
    if not p.is_file():
        return None
    try:
        return pq.read_schema(p)
    except (OSError, pa.ArrowException) as err:
        raise InputError(p, f"unreadable dataset schema ({err})") from None


def to_table(df: pd.DataFrame, schema: pa.Schema = SCHEMA) -> pa.Table:
    """The rows of one task as an Arrow table of ``schema`` (missing columns -> null)."""
    arrays = []
    n = len(df)
    for f in schema:
        if f.name not in df:
            arrays.append(pa.nulls(n, f.type))
            continue
        col = df[f.name]
        if pa.types.is_list(f.type):
            vals = [None if v is None else [float(x) for x in np.asarray(v).ravel()] for v in col]
            arrays.append(pa.array(vals, type=f.type))
        elif pa.types.is_string(f.type):
            arrays.append(pa.array(["" if v is None else str(v) for v in col], type=f.type))
        elif pa.types.is_integer(f.type):
            arrays.append(pa.array(pd.array(col, dtype="Int64"), type=f.type))
        elif pa.types.is_floating(f.type):
            arrays.append(pa.array(np.asarray(col, dtype=np.float64), type=f.type))
        else:
            arrays.append(pa.array(col.tolist(), type=f.type, from_pandas=True))
    return pa.Table.from_arrays(arrays, schema=schema)


def part_path(out: str | Path, task_id: str) -> Path:
    """Where the part of task ``task_id`` goes."""
    return Path(out) / f"{PART_PREFIX}{task_id}.parquet"


def write_part(
    out: str | Path,
    task_id: str,
    df: pd.DataFrame,
    schema: pa.Schema = SCHEMA,
    spec_sha256: str | None = None,
    guard=None,
    sweep_sha256: str | None = None,
) -> Path:
    """Write one task's rows atomically (temp name, fsync, :func:`os.replace`).

    Writing the same task twice leaves one part (the rename replaces it), so a task that ran
    twice (a worker lost after it finished) never duplicates its cases.  ``spec_sha256`` (the
    sweep's spec hash) and ``sweep_sha256`` (:func:`sweep_identity`: the spec and the bytes of
    every record file) are stored in the part's metadata.  On a write error (disk full,
    read-only) the temp file is removed and the :class:`OSError` raised.  ``guard()``, if
    given, is called after the temp file is complete and before the rename; if it raises, the
    temp file is removed and nothing is renamed (a worker checks the folder's lock there).
    """
    return write_table(out, task_id, to_table(df, schema), spec_sha256, guard, sweep_sha256)


def sweep_identity(spec_sha256: str, record_hashes: dict) -> str:
    """sha256 of the spec hash and the content hash of every record file: two sweeps of one
    spec text over different record bytes (the same case ids) have different identities."""
    doc = json.dumps({"spec": spec_sha256, "records": record_hashes}, sort_keys=True)
    return hashlib.sha256(doc.encode()).hexdigest()


def write_table(
    out: str | Path,
    part_id: str,
    table: pa.Table,
    spec_sha256: str | None = None,
    guard=None,
    sweep_sha256: str | None = None,
) -> Path:
    """:func:`write_part` of an Arrow table already in the dataset's schema."""
    out = Path(out)
    final = part_path(out, part_id)
    tmp = out / f"{TMP_PREFIX}{part_id}-{os.getpid()}-{time.monotonic_ns()}.parquet"
    if spec_sha256 is not None:
        meta = dict(table.schema.metadata or {})
        tag = {"spec_sha256": spec_sha256, "task_id": part_id}
        if sweep_sha256 is not None:
            tag["sweep_sha256"] = sweep_sha256
        meta[PART_META_KEY] = json.dumps(tag).encode()
        table = table.replace_schema_metadata(meta)
    try:
        with open(tmp, "wb") as fh:
            pq.write_table(table, fh)
            fh.flush()
            os.fsync(fh.fileno())
        if guard is not None:
            guard()
        os.replace(tmp, final)
    except BaseException:
        _unlink_quietly(tmp)
        raise
    return final


def _unlink_quietly(path: Path) -> None:
    try:
        path.unlink()
    except OSError:
        pass


def part_meta(path: str | Path) -> dict:
    """The quakedrive metadata of a part (``spec_sha256``, ``task_id``); {} if it has none."""
    try:
        meta = pq.read_schema(path).metadata or {}
    except (OSError, pa.ArrowException) as err:
        raise InputError(
            path, f"unreadable result part ({err}); delete it and resume to recompute its cases"
        ) from None
    try:
        got = json.loads(meta.get(PART_META_KEY, b"{}"))
    except ValueError:
        return {}
    return got if isinstance(got, dict) else {}


def part_files(out: str | Path) -> list[Path]:
    """The finished parts in ``out`` (sorted by name)."""
    out = Path(out)
    if not out.is_dir():
        return []
    return sorted(p for p in out.glob(f"{PART_PREFIX}*.parquet") if p.is_file())


def is_leftover(name: str) -> bool:
    """A file a sweep leaves before its manifest exists (killed while starting): the lock, its
    temp names, temp files, the spec copy.  A folder holding only these is empty for a sweep."""
    return name in (LOCK_NAME, SPEC_NAME) or name.startswith((TMP_PREFIX, f"{LOCK_NAME}."))


def remove_temp_files(out: str | Path) -> int:
    """Delete parts left half-written by a crashed client; returns how many."""
    n = 0
    for p in [*Path(out).glob(f"{TMP_PREFIX}*"), *Path(out).glob(f"{LOCK_NAME}.*")]:
        try:
            p.unlink()
            n += 1
        except FileNotFoundError:  # pragma: no cover - raced with another cleaner
            pass
    return n


def _read_part(path: Path, columns: list[str] | None, schema: pa.Schema | None) -> pa.Table:
    try:
        return pq.read_table(path, columns=columns, schema=schema)
    except (OSError, pa.ArrowException) as err:
        raise InputError(
            path,
            f"not a readable Parquet table ({type(err).__name__}: {err}); if it is a result "
            "part, delete it and resume to recompute its cases",
        ) from None


def read_part_frame(path: Path) -> pd.DataFrame:
    """One part as a DataFrame (its own schema)."""
    return _read_part(Path(path), None, None).to_pandas()


def done_case_ids(out: str | Path) -> set[str]:
    """The case ids already stored in ``out``."""
    ids: set[str] = set()
    for p in part_files(out):
        ids.update(_read_part(p, ["case_id"], SCHEMA).column("case_id").to_pylist())
    return ids


def stored_status(out: str | Path) -> pd.DataFrame:
    """``case_id``, ``task_id``, ``status`` of every stored row and ``part`` (its file name)."""
    frames = []
    for p in part_files(out):
        t = _read_part(p, ["case_id", "task_id", "status"], SCHEMA).to_pandas()
        t["part"] = p.name
        frames.append(t)
    if not frames:
        return pd.DataFrame(columns=["case_id", "task_id", "status", "part"])
    return pd.concat(frames, ignore_index=True)


#: the order of :func:`read_results` with ``sort=True``
SORT_COLUMNS = ("record", "vehicle", "driver", "azimuth_deg", "pga_target_cm_s2", "speed_kmh")


def _result_files(path: Path) -> list[Path]:
    """The result parts of a sweep folder, or the one Parquet file ``path``."""
    if not path.exists():
        raise InputError(path, "no such file or directory (expected a sweep results table)")
    if not path.is_dir():
        return [path]
    parts = part_files(path)
    if not parts and not manifest_path(path).is_file():
        found = sorted(p.name for p in path.iterdir())[:3]
        what = f"it holds {', '.join(found)}{', ...' if len(found) == 3 else ''}" if found else ""
        raise InputError(
            path,
            f"not a quakedrive sweep folder: no Parquet result parts ({PART_PREFIX}*.parquet)"
            + (f" ({what})" if what else " (the folder is empty)"),
        )
    return parts


#: columns that results of an older quakedrive lack: since the driver in the loop (issue 11)
NEWER_COLUMNS = ("driver", "lane_departed", "max_lane_excursion_m", "lane_returned")


def missing_column_message(col: str) -> str:
    """The one message of a missing column (with a hint for the columns of NEWER_COLUMNS)."""
    hint = " (results of a quakedrive before issue 11 lack it: run the sweep again)"
    return "missing column of the sweep results table" + (hint if col in NEWER_COLUMNS else "")


def read_results(
    out: str | Path,
    columns: Iterable[str] | None = None,
    *,
    require: Iterable[str] = (),
    sort: bool = True,
    nonempty: bool = False,
    partial: bool | None = None,
) -> pd.DataFrame:
    """The results of a sweep, one row per case (deduplicated by ``case_id``): THE reader.

    A folder is read as a sweep: only its result parts ``part-*.parquet`` (``_manifest.json``,
    the spec copy, a user's notes are ignored), with the dataset's schema when it has one
    (``_common_metadata``).  A file is read as one Parquet results table.

    Parameters
    ----------
    out : str or Path
        The sweep's output folder (or one Parquet file).
    columns : iterable of str, optional
        Columns to read (``case_id`` too when stored); None: all.
    require : iterable of str
        Columns that must be present.
    sort : bool
        Sort by :data:`SORT_COLUMNS`; False keeps the stored order (parts by name, rows as
        written), which the decisions' bootstrap relies on to give the same numbers.
    nonempty : bool
        A table without rows is an error.
    partial : bool or None
        None (the sweep's own bookkeeping): no manifest check.  A bool (results handed to a
        user or a decision): a folder is first checked by :func:`check_folder` -- every part
        must belong to its manifest's sweep, and the sweep must be complete unless ``partial``
        (the CLI's ``--partial``).

    Raises
    ------
    InputError
        No such path, a folder that is not a sweep, an unreadable file, a missing column
        (``key`` names it), no rows (``nonempty``).
    """
    path = Path(out)
    files = _result_files(path)
    if partial is not None and path.is_dir():
        check_folder(path, partial=partial, flag="--partial")
    schema = read_schema(path) if path.is_dir() else None
    names = schema.names if schema is not None else _stored_names(files)
    want = None if columns is None else list(dict.fromkeys(["case_id", *columns]))
    if want is not None:
        want = [c for c in want if c != "case_id" or names is None or c in names]
    for col in [*(want or []), *require]:
        if names is not None and col not in names:
            raise InputError(path, missing_column_message(col), key=col)
    df = _read_all(files, want, schema)
    if "case_id" in df.columns:
        df = df.drop_duplicates("case_id", keep="first")
    if nonempty and len(df) == 0:
        raise InputError(path, "the results table has no rows")
    if sort:
        order = [c for c in SORT_COLUMNS if c in df]
        df = df.sort_values(order, kind="stable")
    return df.reset_index(drop=True)


def _stored_names(files: list[Path]) -> list[str] | None:
    """Column names of the first file (None without files)."""
    if not files:
        return None
    try:
        return pq.read_schema(files[0]).names
    except (OSError, pa.ArrowException) as err:
        raise InputError(files[0], f"not a readable Parquet table ({type(err).__name__})") from None


def _read_all(files: list[Path], want, schema) -> pd.DataFrame:
    """All ``files`` as one table: one multi-threaded Arrow dataset scan when the schema is
    known (about 1 ms per part; a part at a time costs 2-4 ms), else part by part; an
    unreadable part is named by the part-by-part path."""
    if schema is not None and len(files) > 1:
        import pyarrow.dataset as pads

        try:
            scan = pads.dataset([str(f) for f in files], format="parquet", schema=schema)
            return scan.to_table(columns=want).to_pandas()
        except (OSError, pa.ArrowException):
            pass  # find and name the bad part below
    return _concat([_read_part(f, want, schema) for f in files], want, schema)


def _concat(tables: list[pa.Table], want, schema) -> pd.DataFrame:
    if not tables:
        sch = schema or SCHEMA
        sub = sch if want is None else pa.schema([sch.field(c) for c in want if c in sch.names])
        return sub.empty_table().to_pandas()
    if schema is not None:
        return pa.concat_tables(tables).to_pandas()
    frames = [t.to_pandas() for t in tables]
    return pd.concat(frames, ignore_index=True) if len(frames) > 1 else frames[0]


def manifest_path(out: str | Path) -> Path:
    return Path(out) / MANIFEST_NAME


def write_json_atomic(path: Path, obj: dict) -> None:
    """Write a JSON file through a temp name and :func:`os.replace`."""
    tmp = path.with_name(f"{TMP_PREFIX}{path.name}-{os.getpid()}")
    tmp.write_text(json.dumps(obj, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def read_manifest(out: str | Path) -> dict | None:
    """The folder's ``_manifest.json`` as a dict, or None if there is none."""
    p = manifest_path(out)
    if not p.is_file():
        return None
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise InputError(p, f"not a sweep manifest ({err})") from None


def write_manifest(out: str | Path, manifest: dict) -> None:
    """Write ``_manifest.json``: atomically, else (disk full) in place into its spare room.

    A manifest in state ``running`` is padded with :data:`MANIFEST_RESERVE` bytes of trailing
    blanks (valid JSON), so that the final state -- a few keys more -- can overwrite it in place
    without allocating when the disk is full and no temp file can be written.  The in-place
    path is not atomic; it is only taken when the atomic one failed.

    Raises
    ------
    OSError
        Neither way could write it (read-only folder, or no room even in place).
    """
    path = manifest_path(out)
    text = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    if manifest.get("state") == "running":
        text += " " * MANIFEST_RESERVE + "\n"
    data = text.encode("utf-8")
    try:
        tmp = path.with_name(f"{TMP_PREFIX}{path.name}-{os.getpid()}")
        try:
            tmp.write_bytes(data)
            os.replace(tmp, path)
        except BaseException:
            _unlink_quietly(tmp)
            raise
    except OSError as first:
        try:
            if not path.is_file() or path.stat().st_size < len(data):
                raise first
            with open(path, "r+b") as fh:
                fh.write(data)
                fh.truncate(len(data))
                fh.flush()
                os.fsync(fh.fileno())
        except OSError:
            raise first from None


def sweep_state(out: str | Path, manifest: dict | None = None) -> str | None:
    """The folder's state as a reader must take it; None if it holds no manifest.

    ``running`` only while a live writer holds the lock; a manifest that says ``running``
    without one (the writer was killed, or could not write its last state) is ``interrupted``.
    """
    manifest = read_manifest(out) if manifest is None else manifest
    if manifest is None:
        return None
    state = str(manifest.get("state"))
    if state == "running":
        info = read_lock(out)
        if info is None or is_stale(info):
            return "interrupted"
    return state


def foreign_parts(out: str | Path, manifest: dict) -> list[Path]:
    """The parts of ``out`` not written by the manifest's sweep (another spec's, the same spec's
    over other record bytes, or unmarked)."""
    key = "sweep_sha256" if "sweep_sha256" in manifest else "spec_sha256"
    want = manifest.get(key)
    return [p for p in part_files(out) if part_meta(p).get(key) != want]


def check_folder(out: str | Path, partial: bool = False, flag: str = "--partial") -> dict | None:
    """Check that a sweep folder may be read as the whole result of its manifest's sweep.

    A folder without a quakedrive manifest (parts put together by hand) is not checked (None
    is returned).  Otherwise every part must carry the manifest's spec hash (never waived), and
    unless ``partial`` the state must be ``complete`` (every case stored, none failed).

    Raises
    ------
    InputError
        Parts of another sweep (mixed rows), or a running / interrupted / incomplete sweep, or
        a folder of format 1 (which cannot be checked) without ``partial``; the message names
        the folder (or the first foreign part) and the ``flag`` that accepts partial results.
    """
    manifest = read_manifest(out)
    if manifest is None or "spec_sha256" not in manifest:
        return None
    version = manifest.get("format_version", 1)
    if isinstance(version, int) and version >= 2:
        foreign = foreign_parts(out, manifest)
        if foreign:
            raise InputError(
                foreign[0],
                f"does not belong to the sweep of {manifest_path(out)} (spec hash "
                f"{str(manifest['spec_sha256'])[:12]}); {len(foreign)} part(s) of another "
                "sweep are mixed into this folder: its rows cannot be trusted",
            )
    elif not partial:
        raise InputError(
            out,
            f"written by an older quakedrive (format {version}): its parts cannot be checked "
            f"to belong to one sweep; pass {flag} to read it anyway",
        )
    state = sweep_state(out, manifest)
    if state != "complete" and not partial:
        counts = ", ".join(
            f"{k} {manifest[k]}" for k in ("stored_cases", "failed_cases") if k in manifest
        )
        raise InputError(
            out,
            f"the sweep is {state} ({counts + ' of ' if counts else ''}"
            f"{manifest.get('total_cases')} cases): finish it with `quakedrive sweep --resume`"
            f" (--retry-failed for failed cases), or pass {flag} to use the stored cases only",
        )
    return manifest


def file_sha256(path: str | Path) -> str:
    """SHA-256 (hex) of a file's bytes, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def record_hashes(records) -> dict[str, str]:
    """``{file key: sha256}`` of every record file of a spec (keys relative to its folder)."""
    out: dict[str, str] = {}
    for rec in records:
        for key, path in zip(rec.file_keys, rec.files, strict=True):
            if key not in out:
                try:
                    out[key] = file_sha256(path)
                except OSError as err:
                    raise InputError(path, f"cannot read the record file: {err.strerror}") from None
    return out


def changed_records(stored: dict, current: dict) -> list[str]:
    """The file keys whose hash in ``current`` differs from (or is missing in) ``stored``."""
    return [k for k in sorted(set(stored) | set(current)) if stored.get(k) != current.get(k)]
