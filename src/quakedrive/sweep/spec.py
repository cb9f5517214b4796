"""The sweep specification (a TOML file): reading and validation.

A spec names the records, the target PGA levels, the speeds, the vehicles and (optionally) the
road azimuths, viaduct decks and drivers of a sweep.  :func:`load_spec` checks *every* key
before anything runs and raises a single :class:`~quakedrive.errors.InputError` that lists
each problem with its key, so that a user fixes a spec in one go.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from quakedrive.errors import InputError, ParameterError, QuakedriveError
from quakedrive.lists import column_list, number_list
from quakedrive.sweep.drivers import drivers_and_braking
from quakedrive.tomlfile import read_toml

#: Keys a spec may have (anything else is reported as unknown: typos must not pass silently).
SPEC_KEYS = (
    "records",
    "pga_cm_s2",
    "speed_kmh",
    "vehicles",
    "azimuths",
    "band_hz",
    "batch_size",
    "reader_options",
    "transverse",
    "decks",
    "drivers",
    "braking",
)
#: Reader options a spec may give for globbed record files (see :func:`quakedrive.io.read`).
READER_KEYS = ("format", "columns", "units", "dt")
#: Road-azimuth choices by transverse component, as in ``simulation.prepare``.
TRANSVERSE_CHOICES = ("NS", "EW")
_GLOB_CHARS = set("*?[")


@dataclass(frozen=True)
class RecordSpec:
    """One record of a sweep, as the workers will load it.

    Attributes
    ----------
    name : str
        Record name (the manifest's, or the files' common stem for globbed records).
    files : tuple of str
        Absolute paths of the record's files (sent to the workers, which read them).
    file_keys : tuple of str
        The same paths relative to the spec's folder (POSIX), used in the case ids so that a spec
        moved with its data gives the same ids.
    reader_options : dict
        Keyword arguments of :func:`quakedrive.io.read`.
    transverse : str
        ``"NS"`` or ``"EW"``: which horizontal component is transverse by default.
    azimuth_deg : float or None
        Road azimuth [deg] given by the manifest (overrides ``transverse``).
    """

    name: str
    files: tuple[str, ...]
    file_keys: tuple[str, ...]
    reader_options: Mapping[str, Any] = field(default_factory=dict)
    transverse: str = "NS"
    azimuth_deg: float | None = None


@dataclass(frozen=True)
class VehicleSpec:
    """A vehicle of a sweep: a preset name or a vehicle TOML file.

    Attributes
    ----------
    label : str
        As written in the spec (the ``vehicle`` column of the results).
    ref : str
        What :func:`quakedrive.vehicle.get_vehicle` is given on the worker (name or absolute path).
    key : str
        Stable key for case ids (the name, or the path relative to the spec's folder).
    digest : str
        SHA-256 of the vehicle file's bytes ('' for a preset), part of the spec hash.
    """

    label: str
    ref: str
    key: str
    digest: str = ""


@dataclass(frozen=True)
class DeckSpec:
    """A structure of a sweep (``decks = [...]``): the vehicle runs on its deck motion.

    Attributes
    ----------
    label : str
        As written in the spec (the ``deck`` column of the results).
    deck : quakedrive.deck.Deck
    key : str or None
        ``Deck.key()`` for case ids: the exact modes (None for a rigid deck, whose cases are
        those of the ground).
    """

    label: str
    deck: Any
    key: str | None


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep specification.

    Attributes
    ----------
    source : str
        The spec file.
    text : str
        Its text (copied into the output folder).
    records : tuple of RecordSpec
    pga_cm_s2 : tuple of float or None
        Target PGA levels [cm/s2] of the transverse component; None = records run unscaled.
    speed_kmh : tuple of float
        Vehicle speeds [km/h].
    vehicles : tuple of VehicleSpec
    azimuths_deg : tuple of float or None
        Road azimuths [deg]; None = each record's own transverse choice.
    band_hz : tuple of float
        Band-pass corners [Hz] (``simulation.prepare``'s ``band``).
    batch_size : int or None
        Most cases per task; None = one task per record x vehicle x azimuth (x deck).
    decks : tuple of DeckSpec or None
        Structures whose deck motion drives the vehicle (a case axis); None = the ground only.
    drivers : tuple of DriverSpec or None
        The drivers (a case axis, :mod:`quakedrive.sweep.drivers`); None = the open loop only.
    braking : BrakingScenario or None
        The early-warning braking of every driver (``[braking]``); None = no braking.
    """

    source: str
    text: str
    records: tuple[RecordSpec, ...]
    pga_cm_s2: tuple[float, ...] | None
    speed_kmh: tuple[float, ...]
    vehicles: tuple[VehicleSpec, ...]
    azimuths_deg: tuple[float, ...] | None = None
    band_hz: tuple[float, float] = (0.2, 10.0)
    batch_size: int | None = None
    decks: tuple[DeckSpec, ...] | None = None
    drivers: tuple[Any, ...] | None = None
    braking: Any = None

    @property
    def n_cases(self) -> int:
        """Number of cases = records x vehicles x azimuths x decks x drivers x levels x speeds."""
        n_az = 1 if self.azimuths_deg is None else len(self.azimuths_deg)
        n_pga = 1 if self.pga_cm_s2 is None else len(self.pga_cm_s2)
        n_deck = 1 if self.decks is None else len(self.decks)
        n_drv = 1 if self.drivers is None else len(self.drivers)
        n = len(self.records) * len(self.vehicles) * n_az * n_pga * len(self.speed_kmh)
        return n * n_deck * n_drv

    def canonical(self) -> dict:
        """The spec's content as plain data (no comments, no absolute paths); ``decks``,
        ``drivers`` and ``braking`` only when given, so that a spec without them keeps its
        hash.  A driver is its case-id key (label and the hash of its values)."""
        out = {
            "records": [
                {
                    "name": r.name,
                    "files": list(r.file_keys),
                    "reader_options": _plain(r.reader_options),
                    "transverse": r.transverse,
                    "azimuth_deg": r.azimuth_deg,
                }
                for r in self.records
            ],
            "pga_cm_s2": None if self.pga_cm_s2 is None else list(self.pga_cm_s2),
            "speed_kmh": list(self.speed_kmh),
            "vehicles": [{"key": v.key, "sha256": v.digest} for v in self.vehicles],
            "azimuths_deg": None if self.azimuths_deg is None else list(self.azimuths_deg),
            "band_hz": list(self.band_hz),
            "batch_size": self.batch_size,
        }
        if self.decks is not None:
            out["decks"] = [d.key for d in self.decks]
        if self.drivers is not None:
            out["drivers"] = [d.key for d in self.drivers]
        if self.braking is not None:
            from quakedrive.sweep.drivers import braking_key

            out["braking"] = braking_key(self.braking)
        return out

    @property
    def spec_hash(self) -> str:
        """SHA-256 (hex) of :meth:`canonical`: equal for specs that define the same sweep."""
        blob = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()


def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in sorted(obj.items())}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(path.resolve(), base.resolve())).as_posix()


# -- validation helpers -------------------------------------------------------------------------
def _number_list(
    data: dict, key: str, errors: list, *, positive: bool = True, allow_zero: bool = False
) -> tuple[float, ...] | None:
    """A TOML list of distinct finite numbers (:func:`quakedrive.lists.number_list`); a bad
    one is appended to ``errors`` and gives None."""
    value = data[key]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, list) or not value:
        errors.append((key, f"expected a non-empty list of numbers, got {value!r}"))
        return None
    try:
        return number_list(value, key, positive=positive, allow_zero=allow_zero, distinct=True)
    except ParameterError as err:
        errors.append((key, err.message))
        return None


def _reader_options(value: Any, key: str, errors: list) -> dict:
    if not isinstance(value, dict):
        errors.append((key, f"expected a table of reader options, got {value!r}"))
        return {}
    opts = {}
    for k, v in value.items():
        if k not in READER_KEYS:
            errors.append((f"{key}.{k}", f"unknown reader option; expected one of {READER_KEYS}"))
            continue
        if k == "columns":
            try:
                v = column_list(v, f"{key}.{k}")
            except ParameterError:
                errors.append((f"{key}.{k}", f"expected a list of column names, got {v!r}"))
                continue
        elif k == "dt":
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                errors.append((f"{key}.{k}", f"expected a sampling interval > 0 [s], got {v!r}"))
                continue
            v = float(v)
        elif not isinstance(v, str):
            errors.append((f"{key}.{k}", f"expected a string, got {v!r}"))
            continue
        opts[k] = v
    return opts


def _glob_files(pattern: str, base: Path, errors: list) -> list[Path]:
    full = pattern if os.path.isabs(pattern) else str(base / pattern)
    matches = sorted(Path(p) for p in glob.glob(full) if Path(p).is_file())
    if not matches:
        errors.append(("records", f"{pattern!r} matches no file"))
    return matches


#: Component-file extensions of one station (K-NET; KiK-net borehole 1 and surface 2).
COMPONENT_FAMILIES = (("NS", "EW", "UD"), ("NS1", "EW1", "UD1"), ("NS2", "EW2", "UD2"))


def _with_siblings(files: list[Path]) -> list[Path]:
    """Add the other components of K-NET/KiK-net files: ``X.NS`` brings ``X.EW``, ``X.UD``."""
    out = list(files)
    for p in files:
        ext = p.suffix[1:]
        fam = next((f for f in COMPONENT_FAMILIES if ext.upper() in f), None)
        if fam is None:
            continue
        for other in fam:
            o = other if ext.isupper() else other.lower()
            sib = p.with_suffix("." + o)
            if sib != p and sib.is_file() and sib not in out:
                out.append(sib)
    return out


def _group_by_stem(
    files: list[Path], base: Path, reader_options: dict, transverse: str
) -> list[RecordSpec]:
    """One record per (folder, stem): ``SMN002.NS``, ``SMN002.EW``, ``SMN002.UD`` -> SMN002."""
    groups: dict[Path, list[Path]] = {}
    for p in files:
        groups.setdefault(p.resolve().parent / p.stem, [])
        if p.resolve() not in groups[p.resolve().parent / p.stem]:
            groups[p.resolve().parent / p.stem].append(p.resolve())
    return [
        RecordSpec(
            name=stem.name,
            files=tuple(str(f) for f in sorted(fs)),
            file_keys=tuple(_rel(f, base) for f in sorted(fs)),
            reader_options=dict(reader_options),
            transverse=transverse,
        )
        for stem, fs in sorted(groups.items())
    ]


def _records_from_manifest(path: Path, base: Path, errors: list) -> list[RecordSpec]:
    from quakedrive.manifest import load_manifest

    try:
        entries = load_manifest(path)
    except QuakedriveError as err:
        errors.append(("records", str(err)))
        return []
    return _entry_specs(entries, path, base, errors)


def _records_from_catalog(value: dict, source: Path, errors: list) -> list[RecordSpec]:
    """A catalog selection ``{catalog, where, transverse}`` (quakedrive.catalog.select)."""
    from quakedrive.catalog.select import parse_selection

    try:
        entries = parse_selection(value, source.parent, source)
    except QuakedriveError as err:
        errors.append(("records", str(err)))
        return []
    return _entry_specs(entries, source, source.parent, errors)


def _entry_specs(entries: list, path: Path, base: Path, errors: list) -> list[RecordSpec]:
    """Records-manifest entries as sweep records (files relative to the spec's folder)."""
    out = []
    for e in entries:
        files = [Path(f) if os.path.isabs(f) else (path.parent / f) for f in e.files]
        missing = [str(f) for f in files if not f.is_file()]
        if missing:
            errors.append(("records", f"{path}: record {e.name!r}: no file {missing[0]}"))
            continue
        az = getattr(e, "azimuth", None)
        out.append(
            RecordSpec(
                name=e.name,
                files=tuple(str(f.resolve()) for f in files),
                file_keys=tuple(_rel(f, base) for f in files),
                reader_options=dict(getattr(e, "reader_options", None) or {}),
                transverse=getattr(e, "transverse", None) or "NS",
                azimuth_deg=None if az is None else float(az),
            )
        )
    return out


def _vehicles(value: Any, base: Path, errors: list) -> tuple[VehicleSpec, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        errors.append(("vehicles", f"expected a list of preset names or TOML paths, got {value!r}"))
        return ()
    if len(set(value)) != len(value):
        errors.append(("vehicles", f"vehicles must be distinct, got {value!r}"))
        return ()
    try:
        from quakedrive.vehicle import get_vehicle
    except ImportError:  # pragma: no cover - the vehicle module is part of the package
        get_vehicle = None
    out = []
    for v in value:
        if v.lower().endswith(".toml"):
            p = Path(v) if os.path.isabs(v) else base / v
            if not p.is_file():
                errors.append(("vehicles", f"vehicle file {v!r} not found"))
                continue
            ref, key, digest = str(p.resolve()), _rel(p, base), _sha256_file(p)
        else:
            ref, key, digest = v, v, ""
        if get_vehicle is not None:
            try:
                get_vehicle(ref)
            except QuakedriveError as err:
                errors.append(("vehicles", str(err)))
                continue
        out.append(VehicleSpec(label=v, ref=ref, key=key, digest=digest))
    return tuple(out)


def _decks(value: Any, base: Path, errors: list) -> tuple[DeckSpec, ...] | None:
    """``decks = ["transverse=1.5Hz:5%", "pier.toml", "rigid"]`` (files relative to the spec)."""
    from quakedrive.deck import load_deck_file, parse_deck

    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        errors.append(("decks", f"expected a list of deck texts or structure files, got {value!r}"))
        return None
    out = []
    for i, v in enumerate(value):
        try:
            if v.strip().lower().endswith(".toml"):
                p = Path(v) if os.path.isabs(v) else base / v
                deck = load_deck_file(p)
            else:
                deck = parse_deck(v, f"decks[{i + 1}]")
        except QuakedriveError as err:
            errors.append((f"decks[{i + 1}]", str(err)))
            continue
        out.append(DeckSpec(label=v, deck=deck, key=deck.key()))
    keys = [d.key for d in out]
    if len(set(keys)) != len(keys):
        errors.append(("decks", f"decks must be distinct structures, got {value!r}"))
    return tuple(out)


def _sha256_file(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def parse_spec(data: dict, source: str | Path, text: str = "") -> SweepSpec:
    """Validate a spec already parsed from TOML; relative paths are taken from its folder.

    Parameters
    ----------
    data : dict
        The TOML tables.
    source : str or Path
        The spec file (its folder is the base of relative paths; named in errors).
    text : str
        The spec's text, kept to be copied into the output folder.

    Returns
    -------
    SweepSpec

    Raises
    ------
    InputError
        One error naming ``source`` and listing every bad key.
    """
    source = Path(source)
    base = source.parent
    errors: list[tuple[str, str]] = []

    for k in data:
        if k not in SPEC_KEYS:
            errors.append((k, f"unknown key; expected one of {', '.join(SPEC_KEYS)}"))

    transverse = data.get("transverse", "NS")
    if transverse not in TRANSVERSE_CHOICES:
        errors.append(("transverse", f"expected 'NS' or 'EW', got {transverse!r}"))
        transverse = "NS"
    reader_options = _reader_options(data.get("reader_options", {}), "reader_options", errors)

    records = _records(data, source, base, reader_options, transverse, errors)

    pga = None
    if "pga_cm_s2" in data:
        pga = _number_list(data, "pga_cm_s2", errors)
    if "speed_kmh" not in data:
        errors.append(("speed_kmh", "missing: a list of speeds [km/h]"))
        speeds = None
    else:
        speeds = _number_list(data, "speed_kmh", errors, allow_zero=True)  # 0: standstill
    if "vehicles" not in data:
        errors.append(("vehicles", "missing: a list of preset names or vehicle TOML paths"))
        vehicles: tuple[VehicleSpec, ...] = ()
    else:
        vehicles = _vehicles(data["vehicles"], base, errors)

    azimuths = None
    if "azimuths" in data:
        azimuths = _number_list(data, "azimuths", errors, allow_zero=True)
        if azimuths is not None and any(not 0 <= a < 360 for a in azimuths):
            errors.append(("azimuths", f"road azimuths must be in [0, 360) deg, got {azimuths}"))
            azimuths = None

    band = _band(data, errors)
    batch_size = _batch_size(data, errors)
    decks = _decks(data["decks"], base, errors) if "decks" in data else None
    drivers, braking = drivers_and_braking(data, base, errors)

    if errors:
        if len(errors) == 1:
            raise InputError(source, errors[0][1], key=errors[0][0])
        listed = "; ".join(f"[{k}] {m}" for k, m in errors)
        raise InputError(source, f"{len(errors)} errors: {listed}")
    return SweepSpec(
        source=str(source),
        text=text,
        records=tuple(records),
        pga_cm_s2=pga,
        speed_kmh=speeds or (),
        vehicles=vehicles,
        azimuths_deg=azimuths,
        band_hz=band,
        batch_size=batch_size,
        decks=decks,
        drivers=drivers,
        braking=braking,
    )


def _records(
    data: dict, source: Path, base: Path, reader_options, transverse, errors
) -> list[RecordSpec]:
    """The spec's ``records``: manifests, files, globs and catalog selections (relative to the
    spec ``source``), grouped into records."""
    records: list[RecordSpec] = []
    if "records" not in data:
        errors.append(("records", "missing: a manifest path, a list of them, or a glob of files"))
    else:
        value = data["records"]
        items = [value] if isinstance(value, (str, dict)) else value
        if (
            not isinstance(items, list)
            or not items
            or not all(isinstance(i, (str, dict)) for i in items)
        ):
            errors.append(("records", f"expected a path, a glob or a list of them, got {value!r}"))
            items = []
        files: list[Path] = []
        for item in items:
            if isinstance(item, dict):  # a catalog selection
                records += _records_from_catalog(item, source, errors)
                continue
            if _GLOB_CHARS & set(item):
                files += _glob_files(item, base, errors)
                continue
            p = Path(item) if os.path.isabs(item) else base / item
            if not p.is_file():
                errors.append(("records", f"{item!r} not found"))
            elif p.suffix.lower() == ".toml":
                records += _records_from_manifest(p, base, errors)
            else:
                files.append(p)
        records += _group_by_stem(_with_siblings(files), base, reader_options, transverse)
        names = [r.name for r in records]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            errors.append(("records", f"record names must be unique; repeated: {', '.join(dup)}"))
    return records


def _band(data: dict, errors) -> tuple[float, float]:
    """``band_hz`` (default the paper's 0.2-10 Hz)."""
    band = (0.2, 10.0)
    if "band_hz" in data:
        b = data["band_hz"]
        ok = (
            isinstance(b, list)
            and len(b) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in b)
            and 0 < b[0] < b[1]
        )
        if not ok:
            errors.append(("band_hz", f"expected [low, high] with 0 < low < high [Hz], got {b!r}"))
        else:
            band = (float(b[0]), float(b[1]))
    return band


def _batch_size(data: dict, errors) -> int | None:
    """``batch_size`` (None: one task per record x vehicle x azimuth)."""
    batch_size = None
    if "batch_size" in data:
        bs = data["batch_size"]
        if isinstance(bs, bool) or not isinstance(bs, int) or bs < 1:
            errors.append(("batch_size", f"expected an integer >= 1, got {bs!r}"))
        else:
            batch_size = bs
    return batch_size


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec TOML file.

    Parameters
    ----------
    path : str or Path
        The spec file.

    Returns
    -------
    SweepSpec

    Raises
    ------
    InputError
        When the file is missing or not TOML, or (one error listing them all) when keys are
        wrong.
    """
    path = Path(path)
    data, text = read_toml(path, "spec")
    return parse_spec(data, path, text)
