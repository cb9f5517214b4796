"""Vehicle and tyre parameters (Table I), validated; presets as plain data.

All fields are SI (m, kg, s, N, rad) except the Magic Formula coefficients, which are read with
the tyre load in ``load_unit`` (kgf by default, see ``docs/model.md``).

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
from pathlib import Path
from typing import Any

from quakedrive.errors import InputError, ParameterError

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

LOAD_TRANSFER_MODES = ("absolute", "relative")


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

    Attributes
    ----------
    a1, a2, a3, a4 : float
        Lateral coefficients (Eq. 9): a1 [1/unit], a2 [-], a3 [unit/rad], a4 [unit].
    b1, b2, b3, b4, b5 : float
        Longitudinal coefficients (Eq. 10).
    c_lat, c_long : float
        Shape factors C_y (9b) = 1.3 and C_x (10b) = 1.65 [-].
    e_lat, e_long : float
        Curvature factors E (the paper gives none: 0) [-].
    load_unit : str
        ``"kgf"`` (default) or ``"kN"``: the unit W is read in and the output is given in.
    trail_t0 : float
        Pneumatic trail at zero slip [m] (0.03).
    trail_beta0 : float
        Slip angle at which the trail falls to zero [rad] (10 deg).
    """

    a1: float = -0.0005
    a2: float = 1.2
    a3: float = 6256.0
    a4: float = 612.0
    b1: float = -0.0005
    b2: float = 1.2
    b3: float = 0.1
    b4: float = 0.8
    b5: float = 0.005
    c_lat: float = 1.3
    c_long: float = 1.65
    e_lat: float = 0.0
    e_long: float = 0.0
    load_unit: str = "kgf"
    trail_t0: float = 0.03
    trail_beta0: float = math.radians(10.0)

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
        if self.e_lat >= 1 or self.e_long >= 1:
            name = "e_lat" if self.e_lat >= 1 else "e_long"
            raise ParameterError(name, "curvature factor E must be < 1")
        if self.load_unit not in ("kgf", "kN"):
            raise ParameterError("load_unit", f"expected 'kgf' or 'kN', got {self.load_unit!r}")


@dataclass(frozen=True)
class Vehicle:
    """The six-degree-of-freedom vehicle of the paper (Table I) and the model options.

    Attributes
    ----------
    m2 : float
        Body mass [kg] (1100).
    lf, lr : float
        Distances c.g.-front axle and c.g.-rear axle [m] (1.0, 1.635).
    iz : float
        Yaw moment of inertia [kg m2] (637).
    h0 : float
        Static c.g. height [m] (0.35), Eq. (16).
    d : float
        Track: distance between left and right wheels [m] (1.505).
    k_phi : float
        Roll stiffness [N m/rad] (117.6e3), Eq. (3).
    k_st : float
        Steering elastic constant [N m/rad] (48.5e3), Eq. (17).
    m1 : float
        Mass of the four wheels [kg] (100), Eq. (7a).
    k1, k2 : float
        Spring constants of the four tyres and of the four suspensions [N/m] (784e3, 68.6e3).
    c1, c2 : float
        Damping of the four tyres and of the four suspensions [N s/m] (98, 4.9e3).
    width : float
        Overall width [m] (1.695), for lane departure only.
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
    name : str
        Label.
    """

    m2: float = 1100.0
    lf: float = 1.0
    lr: float = 1.635
    iz: float = 637.0
    h0: float = 0.35
    d: float = 1.505
    k_phi: float = 117.6e3
    k_st: float = 48.5e3
    m1: float = 100.0
    k1: float = 784.0e3
    k2: float = 68.6e3
    c1: float = 98.0
    c2: float = 4.9e3
    width: float = 1.695
    tyre: Tyre = field(default_factory=Tyre)
    load_transfer: str = "absolute"
    slip_ratio: float = 0.0
    spin_out_beta: float = math.radians(30.0)
    min_speed_fraction: float = 0.5
    name: str = "custom"

    def __post_init__(self) -> None:
        positive = {"m2", "iz", "d", "k_phi", "k_st", "m1", "k1", "k2", "width", "spin_out_beta"}
        nonneg = {"lf", "lr", "h0", "c1", "c2"}
        for f in fields(self):
            if f.name in ("tyre", "load_transfer", "name"):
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
        if isinstance(self.tyre, dict):
            object.__setattr__(self, "tyre", _tyre_from_dict(self.tyre, None))
        if not isinstance(self.tyre, Tyre):
            raise ParameterError("tyre", f"expected a Tyre, got {type(self.tyre).__name__}")
        if self.k_phi <= self.m2 * 9.80665 * self.h0:
            raise ParameterError(
                "k_phi", "roll stiffness must exceed m2 g h0 (Eq. 3 would be unstable)"
            )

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
        holds :class:`Tyre` fields; missing keys keep the compact-car defaults.

        Raises
        ------
        InputError
            Naming the file (and the key) if the file cannot be read or a key is unknown/bad.
        """
        path = Path(path)
        try:
            text = path.read_bytes().decode("utf-8")
            data = tomllib.loads(text)
        except FileNotFoundError:
            raise InputError(path, "file not found") from None
        except (UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
            raise InputError(path, f"not valid TOML: {err}") from None
        data.setdefault("name", path.stem)
        return cls.from_dict(data, source=path)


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


#: Presets as plain data. ``compact``: Table I of the paper, width of a Honda Civic.
PRESETS: dict[str, dict] = {
    "compact": {
        "name": "compact",
        "m2": 1100.0,
        "lf": 1.0,
        "lr": 1.635,
        "iz": 637.0,
        "h0": 0.35,
        "d": 1.505,
        "k_phi": 117.6e3,
        "k_st": 48.5e3,
        "m1": 100.0,
        "k1": 784.0e3,
        "k2": 68.6e3,
        "c1": 98.0,
        "c2": 4.9e3,
        "width": 1.695,
        "tyre": {
            "a1": -0.0005,
            "a2": 1.2,
            "a3": 6256.0,
            "a4": 612.0,
            "b1": -0.0005,
            "b2": 1.2,
            "b3": 0.1,
            "b4": 0.8,
            "b5": 0.005,
        },
    },
}


def get_vehicle(spec: str | Path | Vehicle | dict = "compact", **overrides) -> Vehicle:
    """A :class:`Vehicle` from a preset name, a TOML path, a dict or a Vehicle.

    Parameters
    ----------
    spec : str, Path, Vehicle or dict
        ``"compact"`` (see :data:`PRESETS`), a path to a ``.toml`` file, a plain dict, or a
        Vehicle.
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
