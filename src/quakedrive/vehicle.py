"""Vehicle and tyre parameters, validated; presets read from one data file each.

All fields are SI (m, kg, s, N, rad) except the Magic Formula coefficients, which are read with
the tyre load in ``load_unit`` (kgf by default, see ``docs/model.md``).

The presets live in ``quakedrive/data/vehicles/<name>.toml`` (one file per preset, every value
with its unit and source, ``docs/vehicles.md``); the defaults of :class:`Vehicle` and
:class:`Tyre` are read from ``compact.toml`` (Table I of the paper), the single place those
values are written.

Example
-------
>>> from quakedrive.vehicle import get_vehicle
>>> car = get_vehicle("compact")
>>> car.m2, car.tyre.a3
(1100.0, 6256.0)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

from quakedrive.errors import InputError, ParameterError
from quakedrive.tomlfile import parse_toml

LOAD_TRANSFER_MODES = ("absolute", "relative")
ROLL_MODES = ("quasi-static", "dynamic")
G = 9.80665  #: standard gravity [m/s2]
#: Tyre loads up to this factor times the heaviest static tyre load (Eq. 12) must give a positive
#: friction coefficient and slip stiffness: the lateral load transfer of Eq. (13)-(14) can take
#: a tyre to twice its static load when the opposite one lifts off.
LOAD_MARGIN = 2.0
#: Tables of a vehicle file that describe it but are not model parameters.
INFO_TABLES = ("meta", "tyre_fit")
VEHICLE_CLASSES = ("car", "van", "suv", "bus", "truck", "custom")


def _data_dir():
    return resources.files("quakedrive") / "data" / "vehicles"


def _parse_toml(text: str, source) -> dict:
    return parse_toml(text, source)


def _read_preset_files() -> tuple[dict[str, dict], dict[str, dict]]:
    """(parameters, info) of every ``data/vehicles/*.toml``, keyed by the file's stem."""
    params, info = {}, {}
    for entry in sorted(_data_dir().iterdir(), key=lambda e: e.name):
        if not entry.name.endswith(".toml"):
            continue
        name = entry.name[: -len(".toml")]
        data = _parse_toml(entry.read_text(encoding="utf-8"), f"quakedrive/data/vehicles/{name}")
        info[name] = {k: data.pop(k) for k in INFO_TABLES if k in data}
        data.setdefault("name", name)
        params[name] = data
    return params, info


#: Presets as plain data, read from ``quakedrive/data/vehicles/*.toml`` (name -> fields).
PRESETS, _PRESET_INFO = _read_preset_files()
_CV = PRESETS["compact"]
_CT = _CV["tyre"]


def _check_number(name: str, value: Any, *, positive=False, nonneg=False, nonzero=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise ParameterError(name, f"expected a number, got {value!r}") from None
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(name, f"must be finite, got {value!r}")
    if positive and value <= 0:
        raise ParameterError(name, f"must be > 0, got {value!r}")
    if nonneg and value < 0:
        raise ParameterError(name, f"must be >= 0, got {value!r}")
    if nonzero and value == 0:
        raise ParameterError(name, "must not be 0")
    return value


@dataclass(frozen=True)
class Tyre:
    """Magic Formula tyre, Eqs. (8)-(10), with the pneumatic trail of Eq. (17).

    The defaults are the compact car's tyre, read from ``data/vehicles/compact.toml``
    (Table I; its trail law is quakedrive's reading of the paper, docs/model.md).

    Attributes
    ----------
    a1, a2, a3, a4 : float
        Lateral coefficients (Eq. 9): a1 [1/unit], a2 [-], a3 [unit/rad], a4 [unit].
    b1, b2, b3, b4, b5 : float
        Longitudinal coefficients (Eq. 10).
    c_lat, c_long : float
        Shape factors C_y (9b) and C_x (10b) [-]; 0 < C_y <= 2 (beyond 2 the lateral force
        reverses at large slip angles, and the kernel's sine covers |C arctan phi| <= pi).
    e_lat, e_long : float
        Curvature factors E (the paper gives none: 0) [-].
    load_unit : str
        ``"kgf"`` (default) or ``"kN"``: the unit W is read in and the output is given in.
    trail_t0 : float
        Pneumatic trail at zero slip [m].
    trail_beta0 : float
        Slip angle at which the trail falls to zero [rad].
    """

    a1: float = _CT["a1"]
    a2: float = _CT["a2"]
    a3: float = _CT["a3"]
    a4: float = _CT["a4"]
    b1: float = _CT["b1"]
    b2: float = _CT["b2"]
    b3: float = _CT["b3"]
    b4: float = _CT["b4"]
    b5: float = _CT["b5"]
    c_lat: float = _CT["c_lat"]
    c_long: float = _CT["c_long"]
    e_lat: float = _CT["e_lat"]
    e_long: float = _CT["e_long"]
    load_unit: str = _CT["load_unit"]
    trail_t0: float = _CT["trail_t0"]
    trail_beta0: float = _CT["trail_beta0"]

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "load_unit":
                continue
            v = _check_number(
                f.name,
                getattr(self, f.name),
                positive=f.name in ("a4", "c_lat", "c_long", "trail_beta0"),
                nonneg=f.name == "trail_t0",
            )
            object.__setattr__(self, f.name, v)
        if self.a2 <= 0:
            raise ParameterError("a2", f"must be > 0 (friction at zero load), got {self.a2!r}")
        if self.a3 <= 0:
            raise ParameterError("a3", f"must be > 0 (cornering stiffness), got {self.a3!r}")
        if self.c_lat > 2.0:  # sin(C arctan phi) < 0 at large phi: the force would reverse
            raise ParameterError(
                "c_lat",
                f"shape factor C must be <= 2 (beyond, the lateral force of Eq. (8a) changes "
                f"sign at large slip angles), got {self.c_lat!r}",
            )
        if self.e_lat >= 1 or self.e_long >= 1:
            name = "e_lat" if self.e_lat >= 1 else "e_long"
            raise ParameterError(name, "curvature factor E must be < 1")
        if self.load_unit not in ("kgf", "kN"):
            raise ParameterError("load_unit", f"expected 'kgf' or 'kN', got {self.load_unit!r}")


@dataclass(frozen=True)
class Vehicle:
    """The six-degree-of-freedom vehicle of the paper and the model options.

    The vehicle defaults are the compact car of Table I, read from
    ``data/vehicles/compact.toml``; the model options (``load_transfer`` to
    ``min_speed_fraction``) have their defaults here.

    Attributes
    ----------
    m2 : float
        Body mass [kg].
    lf, lr : float
        Distances c.g.-front axle and c.g.-rear axle [m].
    iz : float
        Yaw moment of inertia [kg m2].
    h0 : float
        Static c.g. height [m], Eq. (16).
    d : float
        Track: distance between left and right wheels [m].
    k_phi : float
        Roll stiffness [N m/rad], Eq. (3).
    k_st : float
        Steering elastic constant [N m/rad], Eq. (17).
    m1 : float
        Mass of the four wheels [kg], Eq. (7a).
    k1, k2 : float
        Spring constants of the four tyres and of the four suspensions [N/m].
    c1, c2 : float
        Damping of the four tyres and of the four suspensions [N s/m].
    width : float
        Overall width [m], for lane departure only; must exceed the track ``d``.
    length : float
        Overall length [m], for the footprint only (not used by the model's equations).
    vehicle_class : str
        One of ``car``, ``van``, ``suv``, ``bus``, ``truck``, ``custom`` (a label).
    tyre : Tyre
        The tyre (all four are the same).
    load_transfer : str
        ``"absolute"`` (Eq. 13 with the absolute accelerations of Eq. 21, default) or
        ``"relative"`` (Eq. 13 as printed: v' + r u, u' - r v).
    slip_ratio : float
        Longitudinal slip ratio of every tyre [-] (0: free rolling, the paper's runs).
    spin_out_beta : float
        Body slip angle |arctan(v/|u|)| beyond which the case is a spin-out [rad] (30 deg).
    min_speed_fraction : float
        Speed V below this fraction of the initial speed is a spin-out [-] (0.5).
    roll : str
        ``"quasi-static"`` (Eq. 3, the paper; default) or ``"dynamic"``: a roll degree of
        freedom of the sprung mass (docs/model.md, "Dynamic roll"), which needs ``i_x`` and
        ``c_phi``.
    i_x : float
        Roll moment of inertia of the sprung mass about the roll axis [kg m2] (dynamic roll;
        0: not given).
    c_phi : float
        Roll damping [N m s/rad] (dynamic roll).
    h_rc : float
        Roll-centre height above the ground [m] (dynamic roll; 0: the roll axis on the road,
        the reading of Eq. 3); the c.g. is h_r = h - h_rc above the roll axis.
    name : str
        Label.
    """

    m2: float = _CV["m2"]
    lf: float = _CV["lf"]
    lr: float = _CV["lr"]
    iz: float = _CV["iz"]
    h0: float = _CV["h0"]
    d: float = _CV["d"]
    k_phi: float = _CV["k_phi"]
    k_st: float = _CV["k_st"]
    m1: float = _CV["m1"]
    k1: float = _CV["k1"]
    k2: float = _CV["k2"]
    c1: float = _CV["c1"]
    c2: float = _CV["c2"]
    width: float = _CV["width"]
    length: float = _CV["length"]
    vehicle_class: str = _CV["vehicle_class"]
    tyre: Tyre = field(default_factory=Tyre)
    load_transfer: str = "absolute"
    slip_ratio: float = 0.0
    spin_out_beta: float = math.radians(30.0)
    min_speed_fraction: float = 0.5
    roll: str = "quasi-static"
    i_x: float = 0.0
    c_phi: float = 0.0
    h_rc: float = 0.0
    name: str = "custom"

    def __post_init__(self) -> None:
        positive = {"m2", "iz", "d", "k_phi", "k_st", "m1", "k1", "k2", "width", "length"}
        positive |= {"spin_out_beta"}
        nonneg = {"lf", "lr", "h0", "c1", "c2", "i_x", "c_phi", "h_rc"}
        for f in fields(self):
            if f.name in ("tyre", "load_transfer", "name", "vehicle_class", "roll"):
                continue
            v = _check_number(
                f.name,
                getattr(self, f.name),
                positive=f.name in positive,
                nonneg=f.name in nonneg,
            )
            object.__setattr__(self, f.name, v)
        if self.lf + self.lr <= 0:
            raise ParameterError("lf", "wheelbase lf + lr must be > 0")
        if not 0.0 <= self.min_speed_fraction < 1.0:
            raise ParameterError(
                "min_speed_fraction", f"must be in [0, 1), got {self.min_speed_fraction!r}"
            )
        if not -1.0 < self.slip_ratio < 1.0:
            raise ParameterError("slip_ratio", f"must be in (-1, 1), got {self.slip_ratio!r}")
        if self.spin_out_beta >= math.pi / 2:
            raise ParameterError("spin_out_beta", "must be < pi/2 rad")
        if self.load_transfer not in LOAD_TRANSFER_MODES:
            raise ParameterError(
                "load_transfer",
                f"expected one of {', '.join(LOAD_TRANSFER_MODES)}, got {self.load_transfer!r}",
            )
        _check_roll(self)
        if isinstance(self.tyre, dict):
            object.__setattr__(self, "tyre", _tyre_from_dict(self.tyre, None))
        if not isinstance(self.tyre, Tyre):
            raise ParameterError("tyre", f"expected a Tyre, got {type(self.tyre).__name__}")
        if self.vehicle_class not in VEHICLE_CLASSES:
            raise ParameterError(
                "vehicle_class",
                f"expected one of {', '.join(VEHICLE_CLASSES)}, got {self.vehicle_class!r}",
            )
        check_physical(self)

    # -- conversion -------------------------------------------------------------------
    def to_dict(self) -> dict:
        """Plain dict (TOML/JSON-ready), with the tyre as a nested dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict, source: str | Path | None = None) -> Vehicle:
        """Build from a plain dict (nested ``tyre`` dict); unknown keys raise an error.

        With ``source`` (a file), errors are :class:`InputError` naming the file and key.
        """
        data = dict(data)
        names = {f.name for f in fields(cls)}
        for k in data:
            if k not in names:
                msg = f"unknown vehicle parameter {k!r} (known: {', '.join(sorted(names))})"
                if source is not None:
                    raise InputError(source, msg, key=k)
                raise ParameterError(k, msg)
        if "tyre" in data:
            if not isinstance(data["tyre"], (dict, Tyre)):
                raise _err(source, "tyre", "expected a table of tyre parameters")
            if isinstance(data["tyre"], dict):
                data["tyre"] = _tyre_from_dict(data["tyre"], source)
        try:
            return cls(**data)
        except ParameterError as err:
            if source is not None:
                raise InputError(source, err.message, key=err.name) from None
            raise

    @classmethod
    def from_toml(cls, path: str | Path) -> Vehicle:
        """Read a vehicle from TOML: top-level keys are :class:`Vehicle` fields, ``[tyre]``
        holds :class:`Tyre` fields; missing keys keep the compact-car defaults (Table I);
        the tables ``[meta]`` and ``[tyre_fit]`` describe the vehicle and are not parameters.
        The vehicle must make physical sense over its own load range
        (:func:`check_physical`).

        Raises
        ------
        InputError
            Naming the file (and the key) if the file cannot be read or a key is unknown/bad.
        """
        path = Path(path)
        try:
            text = path.read_bytes().decode("utf-8")
        except FileNotFoundError:
            raise InputError(path, "file not found") from None
        except IsADirectoryError:
            raise InputError(path, "is a directory, expected a vehicle TOML file") from None
        except UnicodeDecodeError as err:
            raise InputError(path, f"not valid TOML: {err}") from None
        data = _parse_toml(text, path)
        for k in INFO_TABLES:
            data.pop(k, None)
        data.setdefault("name", path.stem)
        return cls.from_dict(data, source=path)


def _check_roll(v: Vehicle) -> None:
    """The roll option and, with dynamic roll, its parameters."""
    if v.roll not in ROLL_MODES:
        raise ParameterError("roll", f"expected one of {', '.join(ROLL_MODES)}, got {v.roll!r}")
    if v.roll != "dynamic":
        return
    for key in ("i_x", "c_phi"):
        if getattr(v, key) <= 0:
            raise ParameterError(key, f'roll = "dynamic" needs {key} > 0 (docs/model.md)')
    if v.h_rc >= v.h0:
        raise ParameterError("h_rc", f"roll-centre height must be below the c.g. h0 = {v.h0} m")
    if v.load_transfer != "absolute":
        raise ParameterError(
            "load_transfer", 'roll = "dynamic" is forced by the absolute a_TR: use "absolute"'
        )


def _err(source, key, msg):
    if source is not None:
        return InputError(source, msg, key=key)
    return ParameterError(key, msg)


def _tyre_from_dict(data: dict, source) -> Tyre:
    names = {f.name for f in fields(Tyre)}
    for k in data:
        if k not in names:
            raise _err(
                source,
                f"tyre.{k}",
                f"unknown tyre parameter {k!r} (known: {', '.join(sorted(names))})",
            )
    try:
        return Tyre(**data)
    except ParameterError as err:
        if source is not None:
            raise InputError(source, err.message, key=f"tyre.{err.name}") from None
        raise


def static_tyre_loads(vehicle: Vehicle) -> tuple[float, float]:
    """Static load of one front and one rear tyre [N], Eqs. (12a), (12b)."""
    wb = vehicle.lf + vehicle.lr
    w0f = 0.5 * vehicle.m2 * G * vehicle.lr / wb + vehicle.m1 * G / 4.0
    w0r = 0.5 * vehicle.m2 * G * vehicle.lf / wb + vehicle.m1 * G / 4.0
    return w0f, w0r


def body_extents(vehicle: Vehicle) -> tuple[float, float]:
    """Body extent ahead of and behind the c.g. [m] (front, rear), for lane departure.

    **Estimated**: the presets give the overall length but not the overhangs, so the body is
    taken symmetric about the wheelbase: overhang o = max(0, (length - (lf + lr)) / 2) at each
    end, front = lf + o, rear = lr + o (front + rear = length when the body is longer than the
    wheelbase).  The one place this relation lives (docs/driver.md, "Outcomes").
    """
    o = max(0.0, 0.5 * (vehicle.length - (vehicle.lf + vehicle.lr)))
    return vehicle.lf + o, vehicle.lr + o


def check_physical(vehicle: Vehicle) -> None:
    """Check that a vehicle makes physical sense over its own load range.

    - the c.g. lies inside the wheelbase (lf > 0, lr > 0);
    - the overall width exceeds the track;
    - roll stability of Eq. (3): K_phi > m2 g h0;
    - the Magic Formula friction coefficients a1 W + a2 (Eq. 9c) and b1 W + b2 (Eq. 10c) and
      the longitudinal stiffness factor b3 W + b4 (Eq. 10a) are positive at every load W from 0
      to :data:`LOAD_MARGIN` times the heaviest static tyre load (Eq. 12); they are linear in
      W, so both ends decide.  Compact-car tyres under a 15 t body fail here.

    Raises
    ------
    ParameterError
        Naming the key (``lf``, ``width``, ``k_phi``, ``tyre.a1``, ...) and the value found.
    """
    for key in ("lf", "lr"):
        if getattr(vehicle, key) <= 0:
            raise ParameterError(key, "the c.g. must lie inside the wheelbase (lf > 0, lr > 0)")
    if vehicle.width <= vehicle.d:
        raise ParameterError(
            "width", f"overall width {vehicle.width} m must exceed the track d = {vehicle.d} m"
        )
    if vehicle.k_phi <= vehicle.m2 * G * vehicle.h0:
        raise ParameterError(
            "k_phi",
            f"roll stiffness {vehicle.k_phi:g} N m/rad must exceed m2 g h0 = "
            f"{vehicle.m2 * G * vehicle.h0:g} N m/rad (Eq. 3 would be unstable)",
        )
    t = vehicle.tyre
    unit = 1000.0 if t.load_unit == "kN" else G
    w_max = LOAD_MARGIN * max(static_tyre_loads(vehicle)) / unit
    where = (
        f"at W = {w_max:.6g} {t.load_unit} ({LOAD_MARGIN:g} x the heaviest static tyre load "
        f"of this vehicle, Eq. 12)"
    )
    checks = (
        ("tyre.a1", t.a1 * w_max + t.a2, "lateral friction coefficient a1 W + a2 (Eq. 9c)"),
        ("tyre.b1", t.b1 * w_max + t.b2, "longitudinal friction coefficient b1 W + b2 (Eq. 10c)"),
        ("tyre.b4", t.b4, "longitudinal stiffness factor b3 W + b4 (Eq. 10a) at W = 0"),
        ("tyre.b3", t.b3 * w_max + t.b4, "longitudinal stiffness factor b3 W + b4 (Eq. 10a)"),
    )
    for key, value, what in checks:
        if not value > 0:
            at = "" if key == "tyre.b4" else f" {where}"
            raise ParameterError(
                key, f"the {what} is {value:.4g}{at}: must be > 0 (these tyres cannot carry it)"
            )


def preset_names() -> list[str]:
    """Names of the presets (``quakedrive/data/vehicles/*.toml``)."""
    return list(PRESETS)


def preset_info(name: str) -> dict:
    """What a vehicle file says about itself: ``description``, ``sources`` (list),
    ``tyre_fit`` (the fit of its tyre coefficients, if any) and ``file``.

    ``name`` is a preset name or the path of a vehicle TOML file (its ``[meta]`` and
    ``[tyre_fit]`` tables; empty when it has none)."""
    if name in PRESETS:
        info, where = _PRESET_INFO[name], f"quakedrive/data/vehicles/{name}.toml"
    elif str(name).lower().endswith(".toml") and Path(name).is_file():
        data = _parse_toml(Path(name).read_text(encoding="utf-8"), name)
        info, where = {k: data.get(k, {}) for k in INFO_TABLES}, str(name)
    else:
        raise ParameterError(
            "vehicle", f"unknown preset {name!r}: expected one of {', '.join(PRESETS)}"
        )
    meta = info.get("meta", {}) if isinstance(info.get("meta"), dict) else {}
    fit = info.get("tyre_fit", {}) if isinstance(info.get("tyre_fit"), dict) else {}
    return {
        "name": name,
        "description": str(meta.get("description", "")),
        "sources": [str(x) for x in _as_list(meta.get("sources", []))],
        "tyre_fit": dict(fit),
        "file": where,
    }


def _as_list(v) -> list:
    return list(v) if isinstance(v, (list, tuple)) else [v]


def get_vehicle(spec: str | Path | Vehicle | dict = "compact", **overrides) -> Vehicle:
    """A :class:`Vehicle` from a preset name, a TOML path, a dict or a Vehicle.

    Parameters
    ----------
    spec : str, Path, Vehicle or dict
        A preset name (see :data:`PRESETS`: ``compact``, ``sedan``, ...), a path to a ``.toml``
        file, a plain dict, or a Vehicle.
    **overrides
        Vehicle fields to replace (e.g. ``load_transfer="relative"``).
    """
    if isinstance(spec, Vehicle):
        veh = spec
    elif isinstance(spec, dict):
        veh = Vehicle.from_dict(spec)
    elif isinstance(spec, (str, Path)):
        s = str(spec)
        if s in PRESETS:
            veh = Vehicle.from_dict(PRESETS[s])
        elif s.lower().endswith(".toml") or Path(s).is_file():
            veh = Vehicle.from_toml(s)
        else:
            raise ParameterError(
                "vehicle",
                f"unknown preset {s!r}: expected one of {', '.join(PRESETS)} or a .toml file",
            )
    else:
        raise ParameterError("vehicle", f"expected a name, path, dict or Vehicle, got {spec!r}")
    if overrides:
        names = {f.name for f in fields(Vehicle)}
        for k in overrides:
            if k not in names:
                raise ParameterError(k, "unknown vehicle option")
        veh = replace(veh, **overrides)
    return veh
