"""The driver axis of a sweep: ``drivers = [...]`` and the ``[braking]`` table of a spec.

Each entry of ``drivers`` is ``"none"`` (the open loop, the default), a preset name
(:data:`quakedrive.driver.PRESET_NAMES`), a driver TOML file (relative to the spec's folder),
or a population table ``{ population = N, seed = S }`` (optionally ``base``, a preset, and
``file``, a population TOML as :func:`quakedrive.driver.load_population_spec` reads it) that
expands to the N drivers of :func:`quakedrive.driver.sample_population`.  ``[braking]`` gives
an early-warning scenario (:class:`quakedrive.driver.braking.BrakingScenario`: keys
``warning_time_s``, ``decel_g``, ``target_speed_kmh``) for every driver of the sweep.

The open loop has no key (``DriverSpec.key`` None): its cases keep the ids of a sweep without
drivers.  A driver's key is its label and the SHA-256 of its parameter values, so a case id
changes when a driver's values do, and a spec's hash changes with them (a resumed sweep never
mixes two versions of a driver).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from quakedrive.errors import QuakedriveError

#: keys of a population entry of ``drivers``
POPULATION_KEYS = ("population", "seed", "base", "file")
#: keys of the ``[braking]`` table (the fields of BrakingScenario)
BRAKING_KEYS = ("warning_time_s", "decel_g", "target_speed_kmh")
OPEN_LOOP = "none"


@dataclass(frozen=True)
class DriverSpec:
    """A driver of a sweep.

    Attributes
    ----------
    label : str
        The ``driver`` column of the results: ``"none"``, the preset name, the file as written
        in the spec, or the drawn driver's name ``population-<seed>-<i>``.
    params : quakedrive.driver.DriverParams or None
        What the worker passes to ``simulate_batch(driver=...)``; None for the open loop.
    key : str or None
        The driver's part of the case ids (None for the open loop: the ids of no driver).
    """

    label: str
    params: Any
    key: str | None

    @property
    def is_open_loop(self) -> bool:
        return self.params is None


def params_digest(params) -> str:
    """SHA-256 (hex) of a driver's parameter values (its ``description`` left out)."""
    d = {k: v for k, v in params.to_dict().items() if k != "description"}
    d = {k: repr(v) if isinstance(v, float) else v for k, v in d.items()}
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


def driver_key(label: str, params) -> str | None:
    """The case-id key of a driver: ``"<label>:<first 16 hex digits of params_digest>"``."""
    if params is None:
        return None
    return f"{label}:{params_digest(params)[:16]}"


def open_loop() -> DriverSpec:
    return DriverSpec(OPEN_LOOP, None, None)


def _one(v: str, key: str, base: Path, errors: list) -> DriverSpec | None:
    """A name or a file."""
    from quakedrive.driver import PRESET_NAMES, get_driver

    if v == OPEN_LOOP:
        return open_loop()
    if v.lower().endswith(".toml"):
        p = Path(v) if os.path.isabs(v) else base / v
        if not p.is_file():
            errors.append((key, f"driver file {v!r} not found"))
            return None
        ref: Any = p
    elif v in PRESET_NAMES:
        ref = v
    else:
        msg = f"unknown driver {v!r}: expected {OPEN_LOOP}, {', '.join(PRESET_NAMES)}, a .toml "
        errors.append((key, msg + "file or { population = N, seed = S }"))
        return None
    try:
        params = get_driver(ref)
    except QuakedriveError as err:
        errors.append((key, str(err)))
        return None
    return DriverSpec(v, params, driver_key(v, params))


def _population(v: dict, key: str, base: Path, errors: list) -> list[DriverSpec]:
    """``{ population = N, seed = S, base = "...", file = "..." }`` -> N drawn drivers."""
    from quakedrive.driver import PRESET_NAMES, load_population_spec, sample_population

    bad = [k for k in v if k not in POPULATION_KEYS]
    if bad:
        errors.append((f"{key}.{bad[0]}", f"unknown key; expected {', '.join(POPULATION_KEYS)}"))
        return []
    n, seed = v.get("population"), v.get("seed")
    for name, x in (("population", n), ("seed", seed)):
        low = 1 if name == "population" else 0
        if isinstance(x, bool) or not isinstance(x, int) or x < low:
            got = "it is missing" if x is None else f"got {x!r}"
            errors.append((f"{key}.{name}", f"expected an integer >= {low}, {got}"))
            return []
    try:
        pop = load_population_spec(_population_file(v, key, base))
    except QuakedriveError as err:
        errors.append((f"{key}.file", str(err)))
        return []
    if "base" in v:
        if v["base"] not in PRESET_NAMES:
            msg = f"expected a preset ({', '.join(PRESET_NAMES)}), got {v['base']!r}"
            errors.append((f"{key}.base", msg))
            return []
        pop = {**pop, "base": v["base"]}
    try:
        drawn = sample_population(n, seed, pop)
    except QuakedriveError as err:
        errors.append((key, str(err)))
        return []
    return [DriverSpec(d.name, d, driver_key(d.name, d)) for d in drawn]


def _population_file(v: dict, key: str, base: Path) -> Path | None:
    f = v.get("file")
    if f is None:
        return None
    if not isinstance(f, str):
        from quakedrive.errors import ParameterError

        raise ParameterError(f"{key}.file", f"expected a path, got {f!r}")
    return Path(f) if os.path.isabs(f) else base / f


def parse_drivers(value: Any, base: Path, errors: list) -> tuple[DriverSpec, ...] | None:
    """``drivers = [...]`` of a spec (see the module); problems appended to ``errors`` as
    ``(key, message)``, the key ``drivers[i]`` (1-based) of the entry."""
    if isinstance(value, (str, dict)):
        value = [value]
    if not isinstance(value, list) or not value:
        msg = "expected a non-empty list of driver names, .toml files or population tables"
        errors.append(("drivers", f"{msg}, got {value!r}"))
        return None
    out: list[DriverSpec] = []
    for i, v in enumerate(value):
        key = f"drivers[{i + 1}]"
        if isinstance(v, str):
            d = _one(v, key, base, errors)
            out += [d] if d is not None else []
        elif isinstance(v, dict):
            out += _population(v, key, base, errors)
        else:
            errors.append((key, f"expected a name, a .toml file or a population table, got {v!r}"))
    labels = [d.label for d in out]
    dup = sorted({x for x in labels if labels.count(x) > 1})
    if dup:
        errors.append(("drivers", f"drivers must be distinct; repeated: {', '.join(dup)}"))
    return tuple(out)


def parse_braking(value: Any, drivers, errors: list):
    """The ``[braking]`` table -> a BrakingScenario (None after an error); braking needs a
    driver (the reaction time is the driver's), so ``"none"`` among the drivers is an error."""
    from quakedrive.driver.braking import BrakingScenario

    if not isinstance(value, dict):
        errors.append(("braking", f"expected a table [braking], got {value!r}"))
        return None
    bad = [k for k in value if k not in BRAKING_KEYS]
    for k in bad:
        errors.append((f"braking.{k}", f"unknown key; expected one of {', '.join(BRAKING_KEYS)}"))
    if drivers is None or any(d.is_open_loop for d in drivers):
        msg = "braking needs a driver (it brakes after its reaction time): drivers holds 'none'"
        errors.append(("braking", msg + (" (the default)" if drivers is None else "")))
    try:  # the known keys are checked even next to an unknown one
        scenario = BrakingScenario(**{k: v for k, v in value.items() if k in BRAKING_KEYS})
    except QuakedriveError as err:
        errors.append((f"braking.{getattr(err, 'name', '')}", getattr(err, "message", str(err))))
        return None
    return None if bad else scenario


def braking_key(braking) -> str | None:
    """The braking scenario's part of the case ids (None without braking)."""
    if braking is None:
        return None
    return ",".join(f"{f.name}={getattr(braking, f.name)!r}" for f in fields(braking))


def case_key(driver: DriverSpec | None, braking) -> str | None:
    """What the case id gets for a driver and a braking scenario (None: the open loop)."""
    if driver is None or driver.key is None:
        return None
    b = braking_key(braking)
    return driver.key if b is None else f"{driver.key};braking:{b}"


def drivers_and_braking(data: dict, base: Path, errors: list):
    """A spec's ``drivers`` and ``[braking]`` (each None when not given)."""
    drivers = parse_drivers(data["drivers"], base, errors) if "drivers" in data else None
    braking = parse_braking(data["braking"], drivers, errors) if "braking" in data else None
    return drivers, braking
