"""The strong-motion record: :class:`GroundMotion`.

A ground motion holds up to three acceleration components sampled at one interval ``dt``, always
stored in **cm/s2** (gal), float64, with the same number of samples.  Components are keyed by name:
``"NS"``, ``"EW"``, ``"UD"``, or a named horizontal (``"H1"``, ``"H2"``) with its azimuth.

Azimuth convention: the bearing, clockwise from north [deg], of the direction in which the
component's values are positive.  NS = 0, EW = 90; PEER "180" and "270" components point south
and west, and readers flip their sign when they enter them as NS/EW.  ``UD`` is positive up.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from datetime import datetime

import numpy as np

from quakedrive.errors import InputError, ParameterError

#: Order in which components are listed.
COMPONENT_ORDER = ("NS", "EW", "UD", "H1", "H2")
#: Azimuths [deg] of the standard horizontal names.
STANDARD_AZIMUTH = {"NS": 0.0, "EW": 90.0}

G_CM_S2 = 980.665  #: standard gravity [cm/s2]


@dataclass(frozen=True)
class Station:
    """Where a record was made.

    Attributes
    ----------
    code : str
        Station code (``"SMN002"``, ``"KOBE_KJMA"``, ...).
    latitude, longitude : float or None
        [deg], where the file gives them.
    height_m : float or None
        Station height [m] (negative for a borehole sensor depth where the file says so).
    network : str or None
        ``"K-NET"``, ``"KiK-net"``, ``"JMA"``, ``"PEER"``, ...
    """

    code: str
    latitude: float | None = None
    longitude: float | None = None
    height_m: float | None = None
    network: str | None = None


@dataclass(frozen=True)
class Component:
    """One acceleration component.

    Attributes
    ----------
    name : str
        ``"NS"``, ``"EW"``, ``"UD"``, ``"H1"``, ``"H2"``.
    acc : numpy.ndarray
        Acceleration [cm/s2], float64, 1-D.
    azimuth_deg : float or None
        Bearing of the positive direction, clockwise from north [deg]; None for ``UD``.
    source : str or None
        File the component was read from.
    """

    name: str
    acc: np.ndarray
    azimuth_deg: float | None = None
    source: str | None = None


@dataclass(frozen=True)
class GroundMotion:
    """A strong-motion record of up to three components (stored in cm/s2).

    Attributes
    ----------
    dt : float
        Sampling interval [s].
    components : Mapping[str, Component]
        Components by name.
    start_time : datetime or None
        Time of the first sample (as the file gives it; naive datetimes are in the file's zone,
        JST for NIED/JMA files).
    station : Station or None
        Station metadata where the file has it.
    sources : tuple of str
        The files the record was read from.
    metadata : dict
        Anything else from the headers (event, magnitude, scale factor, ...), JSON-serialisable.
    """

    dt: float
    components: Mapping[str, Component]
    start_time: datetime | None = None
    station: Station | None = None
    sources: tuple[str, ...] = ()
    metadata: dict = field(default_factory=dict)

    units = "cm/s2"

    def __post_init__(self) -> None:
        where = self.sources[0] if self.sources else None
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise InputError(where, f"sampling interval dt must be > 0 s, got {self.dt!r}")
        if not self.components:
            raise InputError(where, "a ground motion needs at least one component")
        n = None
        for name, comp in self.components.items():
            if name != comp.name:
                raise InputError(comp.source or where, f"component key {name!r} != {comp.name!r}")
            a = comp.acc
            if a.ndim != 1 or a.size < 2:
                raise InputError(comp.source or where, f"component {name}: expected >= 2 samples")
            if not np.all(np.isfinite(a)):
                i = int(np.flatnonzero(~np.isfinite(a))[0])
                raise InputError(
                    comp.source or where, f"component {name}: non-finite value at sample {i}"
                )
            if n is None:
                n = a.size
            elif a.size != n:
                raise InputError(
                    comp.source or where,
                    f"component {name} has {a.size} samples, expected {n} like the others",
                )
        ordered = dict(
            sorted(
                self.components.items(),
                key=lambda kv: (
                    COMPONENT_ORDER.index(kv[0]) if kv[0] in COMPONENT_ORDER else 99,
                    kv[0],
                ),
            )
        )
        object.__setattr__(self, "components", ordered)

    # -- access ---------------------------------------------------------------------------
    @property
    def npts(self) -> int:
        """Number of samples."""
        return next(iter(self.components.values())).acc.size

    @property
    def duration(self) -> float:
        """Duration [s] = (npts - 1) dt."""
        return (self.npts - 1) * self.dt

    @property
    def time(self) -> np.ndarray:
        """Sample times [s] from the first sample."""
        return np.arange(self.npts) * self.dt

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.components)

    def __getitem__(self, name: str) -> np.ndarray:
        """Acceleration [cm/s2] of component ``name``."""
        try:
            return self.components[name].acc
        except KeyError:
            raise KeyError(
                f"no component {name!r} in this record (it has {', '.join(self.names)})"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self.components

    def horizontals(self) -> tuple[str, ...]:
        """Names of the horizontal components (everything but ``UD``)."""
        return tuple(n for n in self.components if n != "UD")

    # -- building -------------------------------------------------------------------------
    def with_arrays(
        self, arrays: Mapping[str, np.ndarray], dt: float | None = None
    ) -> GroundMotion:
        """A copy with the given components' arrays replaced (and optionally a new ``dt``)."""
        comps = dict(self.components)
        for name, acc in arrays.items():
            old = comps.get(name)
            comps[name] = Component(
                name,
                np.ascontiguousarray(acc, dtype=np.float64),
                old.azimuth_deg if old else STANDARD_AZIMUTH.get(name),
                old.source if old else None,
            )
        if dt is not None and set(arrays) != set(self.components):
            raise ValueError("a new dt needs new arrays for every component")
        return replace(self, components=comps, dt=self.dt if dt is None else dt)

    def map(self, func) -> GroundMotion:
        """Apply ``func(acc, dt) -> acc`` to every component."""
        return self.with_arrays({n: func(c.acc, self.dt) for n, c in self.components.items()})

    @classmethod
    def from_arrays(
        cls,
        dt: float,
        *,
        NS: np.ndarray | None = None,
        EW: np.ndarray | None = None,
        UD: np.ndarray | None = None,
        units: str = "cm/s2",
        **kwargs,
    ) -> GroundMotion:
        """Build from arrays in ``units`` (``"cm/s2"``, ``"m/s2"`` or ``"g"``)."""
        factor = unit_factor(units)
        comps = {}
        for name, a in (("NS", NS), ("EW", EW), ("UD", UD)):
            if a is not None:
                comps[name] = Component(
                    name,
                    np.ascontiguousarray(np.asarray(a, dtype=np.float64) * factor),
                    STANDARD_AZIMUTH.get(name),
                )
        return cls(dt=float(dt), components=comps, **kwargs)

    def describe(self) -> dict:
        """Metadata as a JSON-serialisable dict (no arrays)."""
        st = self.station
        return {
            "station": None
            if st is None
            else {
                "code": st.code,
                "latitude_deg": st.latitude,
                "longitude_deg": st.longitude,
                "height_m": st.height_m,
                "network": st.network,
            },
            "start_time": self.start_time.isoformat() if self.start_time else None,
            "dt_s": self.dt,
            "npts": self.npts,
            "duration_s": self.duration,
            "units": self.units,
            "components": {
                n: {"azimuth_deg": c.azimuth_deg, "source": c.source}
                for n, c in self.components.items()
            },
            "sources": list(self.sources),
        }


def unit_factor(units: str) -> float:
    """Factor that converts acceleration in ``units`` to cm/s2.

    Accepts ``"g"``, ``"m/s2"`` (``"m/s^2"``), ``"cm/s2"`` (``"gal"``, ``"cm/s^2"``).
    """
    u = units.strip().lower().replace("^", "").replace("**", "")
    table = {"g": G_CM_S2, "m/s2": 100.0, "cm/s2": 1.0, "gal": 1.0, "mm/s2": 0.1}
    if u not in table:
        raise InputError(None, f"unknown acceleration unit {units!r}: expected g, m/s2 or cm/s2")
    return table[u]


def check_acc(acc, dt: float | None = None, name: str = "acc") -> np.ndarray:
    """Validate an acceleration array [cm/s2] (and a sampling interval [s]) given as arguments.

    The one check that the array functions of ``processing``, ``intensity`` and ``spectra``
    share.

    Parameters
    ----------
    acc : array_like
        Acceleration [cm/s2]: 1-D, at least 2 samples, all finite.
    dt : float, optional
        Sampling interval [s], > 0 and finite; not checked when None.
    name : str
        Parameter name for the message.

    Returns
    -------
    numpy.ndarray
        ``acc`` as a C-contiguous float64 array (not copied when it already is one).

    Raises
    ------
    ParameterError
        A non-1-D or shorter array, a NaN or infinite sample, or a bad ``dt``.
    """
    a = np.ascontiguousarray(np.asarray(acc, dtype=np.float64))
    if a.ndim != 1 or a.size < 2:
        raise ParameterError(name, "expected a 1-D acceleration array of >= 2 samples")
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, "acceleration contains NaN or infinite values")
    if dt is not None and not (math.isfinite(dt) and dt > 0):
        raise ParameterError("dt", f"sampling interval must be > 0 s, got {dt!r}")
    return a


def merge(motions: Iterable[GroundMotion]) -> GroundMotion:
    """Group several single- or multi-component motions of one station into one record.

    Raises
    ------
    InputError
        If two give the same component, or dt differs, or the lengths differ.
    """
    motions = list(motions)
    if len(motions) == 1:
        return motions[0]
    first = motions[0]
    comps: dict[str, Component] = {}
    sources: list[str] = []
    meta: dict = {}
    for gm in motions:
        src = gm.sources[0] if gm.sources else None
        if not np.isclose(gm.dt, first.dt, rtol=1e-9, atol=0):
            raise InputError(
                src, f"sampling interval {gm.dt} s differs from {first.dt} s of {first.sources[0]}"
            )
        if gm.npts != first.npts:
            raise InputError(
                src,
                f"{gm.npts} samples differ from {first.npts} of {first.sources[0]}: "
                "components of one record must have the same length",
            )
        for name, c in gm.components.items():
            if name in comps:
                raise InputError(
                    src, f"component {name} given twice (also in {comps[name].source})"
                )
            comps[name] = c
        sources.extend(gm.sources)
        for k, v in gm.metadata.items():
            meta.setdefault(k, v)
    station = next((gm.station for gm in motions if gm.station is not None), None)
    start = next((gm.start_time for gm in motions if gm.start_time is not None), None)
    return GroundMotion(
        dt=first.dt,
        components=comps,
        start_time=start,
        station=station,
        sources=tuple(sources),
        metadata=meta,
    )
