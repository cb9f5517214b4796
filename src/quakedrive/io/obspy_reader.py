"""Any format ObsPy reads (miniSEED, SAC, GSE2, ...), via ``obspy.read`` (optional extra).

Only used when asked for (``format="obspy"``): ObsPy's formats carry counts or unknown units,
so ``units`` is required and means the units of ``data * stats.calib``.  Channel codes ending
in ``N``/``E``/``Z`` become NS/EW/UD; ``1``/``2`` become the named horizontals H1/H2 (azimuth
unknown).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from quakedrive.errors import InputError
from quakedrive.io import _util
from quakedrive.records import STANDARD_AZIMUTH, Component, GroundMotion, Station

NAME = "obspy"
DESCRIPTION = "anything obspy.read reads (needs units=; optional: pip install obspy)"
OPTIONS = frozenset({"units", "obspy_format"})
_CHANNEL = {"N": "NS", "E": "EW", "Z": "UD", "1": "H1", "2": "H2"}


def available() -> bool:
    """True if ObsPy is importable."""
    return importlib.util.find_spec("obspy") is not None


def is_format(path: str | Path, head: bytes) -> bool:
    """Never detected automatically: ``format="obspy"`` must be asked for."""
    return False


def read_obspy(
    path: str | Path, *, units: str | None = None, obspy_format: str | None = None
) -> GroundMotion:
    """Read ``path`` with :func:`obspy.read` into a GroundMotion.

    Parameters
    ----------
    path : str or Path
        Any file ObsPy reads.
    units : {"g", "m/s2", "cm/s2", "gal"}
        Units of ``trace.data * trace.stats.calib``.  Required.
    obspy_format : str, optional
        ObsPy's format name (``"MSEED"``, ``"SAC"``, ...); default: ObsPy detects it.

    Returns
    -------
    GroundMotion
        One component per trace, in [cm/s2]; ``start_time`` in UTC (naive).
    """
    src = str(path)
    if not available():
        raise InputError(
            src, "format 'obspy' needs ObsPy, which is not installed (pip install obspy)"
        )
    factor = _util.units_factor(src, units, "format obspy")
    import obspy

    try:
        st = obspy.read(src, format=obspy_format) if obspy_format else obspy.read(src)
    except FileNotFoundError:
        raise InputError(src, "no such file") from None
    except Exception as err:  # ObsPy raises TypeError/ValueError/... for unknown content
        raise InputError(src, f"ObsPy cannot read it: {' '.join(str(err).split())[:120]}") from None
    if len(st) == 0:
        raise InputError(src, "ObsPy found no trace in the file")
    comps: dict[str, Component] = {}
    rates = {float(tr.stats.sampling_rate) for tr in st}
    if len(rates) > 1:
        raise InputError(src, f"traces have different sampling rates {sorted(rates)} Hz")
    for tr in st:
        ch = (tr.stats.channel or "")[-1:].upper()
        name = _CHANNEL.get(ch)
        if name is None:
            raise InputError(src, f"channel {tr.stats.channel!r}: cannot tell its direction")
        if name in comps:
            raise InputError(src, f"two traces for component {name} (gaps? merge them first)")
        acc = np.asarray(tr.data, dtype=np.float64) * float(tr.stats.calib) * factor
        comps[name] = Component(name, np.ascontiguousarray(acc), STANDARD_AZIMUTH.get(name), src)
    tr0 = st[0]
    starts = [float(tr.stats.starttime.timestamp) for tr in st]
    if max(starts) - min(starts) > 0.5 / rates.pop():
        raise InputError(src, "traces start at different times")
    return GroundMotion(
        dt=float(tr0.stats.delta),
        components=comps,
        start_time=tr0.stats.starttime.datetime,
        station=Station(code=tr0.stats.station or "?", network=tr0.stats.network or None),
        sources=(src,),
        metadata={"format": NAME, "time_zone": "UTC", "units_in_file": units},
    )
