"""Plausibility of a record as read: the checks :func:`quakedrive.io.read` applies to every record.

A reader checks its own format (header keys, numbers, counts); this module checks that what came
out can be a strong-motion record at all, whatever the format, so that a corrupted file is refused
instead of read into wrong numbers (two bytes deleted in one sample of a PEER file gave a PGA of
2.6e6 cm/s2; an ``E+05`` typed into one JMA CSV value gave JMA intensity 95).  The thresholds and
their physical justification are in docs/records.md ("Plausibility checks").

1. **Sampling interval** within :data:`DT_RANGE_S` (1e-4 to 1 s: 10 kHz to 1 Hz sampling).  Not
   overridable: outside it the record cannot be processed (band-pass, JMA filter, vehicle model).
   A reader may give the line of its DT or rate (``metadata["dt_line"]``) for the message.
2. **Header sample count**: where a reader stored the count its format states
   (``metadata["header_npts_<comp>"]``), each component has exactly that many samples (or was
   trimmed from it: ``trimmed_from_npts_<comp>``).
3. **Station coordinates**: latitude in [-90, 90], longitude in [-180, 180] [deg]; readers map
   their formats' own "unknown" sentinels to None before this.
4. **Hard ceiling**: no sample above :data:`MAX_ACC_CM_S2` (10 g).
5. **Spike detector**: no burst of at most 3 adjacent samples standing more than
   :data:`SPIKE_RATIO` times above every other sample within :data:`SPIKE_WINDOW_S` on each side
   (and above :data:`SPIKE_FLOOR` of the record's peak).

Checks 4 and 5 can be overridden (``allow_implausible=True`` of :func:`quakedrive.io.read`, CLI
``--allow-implausible``) for a record that really is like that.  Failures are
:class:`~quakedrive.errors.InputError` naming the file and, where the reader recorded the layout of
its data (``metadata["sample_lines_<comp>"]``, see :func:`sample_lines`), the line of the sample.
"""

from __future__ import annotations

import math

import numpy as np

from quakedrive.errors import InputError
from quakedrive.records import G_CM_S2, GroundMotion

#: Accepted sampling interval [s] (10 kHz to 1 Hz).
DT_RANGE_S = (1e-4, 1.0)
#: Largest plausible ground acceleration [cm/s2]: 10 g, 2.4 times the largest recorded
#: (4,022 cm/s2, three-component peak at KiK-net IWTH25, 2008 Iwate-Miyagi Nairiku; Aoi et al.
#: 2008, Science 322:727).
MAX_ACC_CM_S2 = 10.0 * G_CM_S2
#: A burst is a spike when it exceeds every other sample within the window by this factor.
SPIKE_RATIO = 4.0
#: Half-width of the window a sample is compared with [s].
SPIKE_WINDOW_S = 1.0
#: Samples this close to the tested one (each side) belong to its burst (a burst is <= 3 wide).
SPIKE_BURST_HALF_WIDTH = 1
#: Fewest samples a burst is compared with (a hand-made 4-sample table has no context).
SPIKE_MIN_CONTEXT = 10
#: Bursts below this fraction of the record's peak are not tested (digitiser noise, 1 count).
SPIKE_FLOOR = 0.05

__all__ = [
    "DT_RANGE_S",
    "MAX_ACC_CM_S2",
    "SPIKE_RATIO",
    "SPIKE_WINDOW_S",
    "check_record",
    "find_spikes",
    "line_of_sample",
    "sample_lines",
]


def sample_lines(first_line: int, per_line: int = 1, segments=None) -> dict:
    """The layout of a component's samples in its file, for messages (JSON-serialisable).

    Parameters
    ----------
    first_line : int
        1-based line of sample 0.
    per_line : int
        Samples per line (5 in PEER files, 8 in K-NET files, 1 in tables).
    segments : list of (sample, line), optional
        Where comments or blank lines break the run: each entry gives the first sample of a run
        and its line (the first entry is ``(0, first_line)``).
    """
    segs = [[0, int(first_line)]] if segments is None else [[int(s), int(n)] for s, n in segments]
    return {"per_line": int(per_line), "segments": segs}


def line_of_sample(layout: dict | None, index: int) -> int | None:
    """1-based line holding sample ``index`` under ``layout`` (:func:`sample_lines`), or None."""
    if not layout:
        return None
    per = int(layout.get("per_line", 1))
    start, line = 0, None
    for s, n in layout.get("segments", []):
        if s > index:
            break
        start, line = s, n
    if line is None:
        return None
    return line + (index - start) // per


#: Most runs kept in a layout (a table with comments between most rows gets no line numbers).
MAX_SEGMENTS = 64


def layout_from_counts(first_line: int, counts: np.ndarray) -> dict | None:
    """The :func:`sample_lines` layout of consecutive data lines holding ``counts`` samples each
    (every line but the last the same count), else None."""
    c = np.asarray(counts)
    if c.size == 0 or np.any(c[:-1] != c[0]) or c[0] < 1:
        return None
    return sample_lines(first_line, int(c[0]))


def layout_from_lines(line_no: np.ndarray) -> dict | None:
    """The layout of one sample per line at the 1-based lines ``line_no`` (comments between)."""
    line_no = np.asarray(line_no)
    if line_no.size == 0:
        return None
    starts = np.concatenate([[0], np.flatnonzero(np.diff(line_no) != 1) + 1])
    if starts.size > MAX_SEGMENTS:
        return None
    return sample_lines(int(line_no[0]), 1, [(int(s), int(line_no[s])) for s in starts])


def window_max(x: np.ndarray, size: int) -> np.ndarray:
    """``m[k] = max(x[k : k + size])`` for ``k = 0 .. x.size - size`` (a running maximum).

    van Herk / Gil-Werman: in blocks of ``size`` samples, the maxima from each block's start
    (``g``) and to each block's end (``h``); a window spans at most two blocks, so
    ``m[k] = max(h[k], g[k + size - 1])``: O(n) with NumPy alone (``scipy.ndimage``'s
    ``maximum_filter1d`` computes the same and costs 0.18 s to import).
    """
    n = x.size
    nb = -(-n // size)
    padded = np.full(nb * size, -np.inf)
    padded[:n] = x
    blocks = padded.reshape(nb, size)
    g = np.maximum.accumulate(blocks, axis=1).ravel()
    h = np.maximum.accumulate(blocks[:, ::-1], axis=1)[:, ::-1].ravel()
    k = np.arange(n - size + 1)
    return np.maximum(h[k], g[k + size - 1])


def find_spikes(acc: np.ndarray, dt: float) -> np.ndarray:
    """Indices of the samples that are spikes (see the module docstring, check 5).

    A sample ``i`` is a spike when, with ``d`` the samples minus their median,
    ``|d_i| > SPIKE_RATIO * max(|d_j| : 1 < |i - j| <= W)`` with ``W = SPIKE_WINDOW_S / dt``
    samples (at least :data:`SPIKE_MIN_CONTEXT` of them), and ``|d_i| > SPIKE_FLOOR * P``, where
    ``P`` is the largest ``|d|`` away from every candidate burst (so the floor is not set by the
    spike itself).
    """
    a = np.asarray(acc, dtype=np.float64)
    n = a.size
    x = np.abs(a - np.median(a))
    w = max(SPIKE_BURST_HALF_WIDTH + 1, int(round(SPIKE_WINDOW_S / dt)))
    e = SPIKE_BURST_HALF_WIDTH
    size = w - e  # samples i-w .. i-e-1 on the left, i+e+1 .. i+w on the right
    pad = np.concatenate([np.zeros(w), x, np.zeros(w)])
    m = window_max(pad, size)  # m[k] = max(pad[k : k + size]), k = 0 .. n + w + e
    left = m[0:n]
    right = m[w + e + 1 : w + e + 1 + n]
    around = np.maximum(left, right)
    i = np.arange(n)
    context = np.clip(i - e, 0, size) + np.clip(n - 1 - i - e, 0, size)
    cand = np.flatnonzero((x > SPIKE_RATIO * around) & (context >= SPIKE_MIN_CONTEXT))
    if cand.size == 0:
        return cand
    away = np.ones(n, dtype=bool)
    for k in range(-e, e + 1):
        idx = cand + k
        away[idx[(idx >= 0) & (idx < n)]] = False
    peak = float(x[away].max()) if away.any() else 0.0
    return cand[x[cand] > SPIKE_FLOOR * peak]


def check_record(gm: GroundMotion, *, allow_implausible: bool = False) -> GroundMotion:
    """Raise :class:`InputError` if ``gm`` is not a plausible strong-motion record.

    Parameters
    ----------
    gm : GroundMotion
        The record as a reader returned it (cm/s2).
    allow_implausible : bool, default False
        Skip the ceiling and the spike detector (checks 4 and 5).

    Returns
    -------
    GroundMotion
        ``gm`` itself.
    """
    src = gm.sources[0] if gm.sources else None
    lo, hi = DT_RANGE_S
    if not lo <= gm.dt <= hi:
        raise InputError(
            src,
            f"sampling interval {gm.dt:g} s is outside the plausible {lo:g} to {hi:g} s "
            f"({1 / hi:g} Hz to {1 / lo:g} Hz): corrupt DT or sampling rate?",
            line=gm.metadata.get("dt_line"),
            key="dt",
        )
    _check_counts(gm)
    _check_station(gm, src)
    if allow_implausible:
        return gm
    for name, comp in gm.components.items():
        where = comp.source or src
        layout = gm.metadata.get(f"sample_lines_{name}")
        x = np.abs(comp.acc)
        i = int(np.argmax(x))
        if x[i] > MAX_ACC_CM_S2:
            raise InputError(
                where,
                f"component {name} sample {i} is {comp.acc[i]:.6g} cm/s2, above the "
                f"{MAX_ACC_CM_S2:g} cm/s2 (10 g) ceiling of a ground motion: corrupt value or "
                "wrong units? (allow_implausible / --allow-implausible reads it anyway)",
                line=line_of_sample(layout, i),
            )
        spikes = find_spikes(comp.acc, gm.dt)
        if spikes.size:
            k = int(spikes[0])
            raise InputError(
                where,
                f"component {name} sample {k} ({comp.acc[k]:.6g} cm/s2) is a spike: over "
                f"{SPIKE_RATIO:g} x every other sample within {SPIKE_WINDOW_S:g} s: corrupt "
                "value? (allow_implausible / --allow-implausible reads it anyway)",
                line=line_of_sample(layout, k),
            )
    return gm


def _check_counts(gm: GroundMotion) -> None:
    for name, comp in gm.components.items():
        stated = gm.metadata.get(f"header_npts_{name}")
        if stated is None:
            continue
        had = gm.metadata.get(f"trimmed_from_npts_{name}", comp.acc.size)
        if int(stated) != had:
            raise InputError(
                comp.source,
                f"component {name} has {had} samples but its header states {stated}",
            )


def _check_station(gm: GroundMotion, src: str | None) -> None:
    st = gm.station
    if st is None:
        return
    for key, value, bound in (("latitude", st.latitude, 90.0), ("longitude", st.longitude, 180.0)):
        if value is None:
            continue
        if not (math.isfinite(value) and abs(value) <= bound):
            raise InputError(
                src,
                f"station {key} {value!r} deg is impossible: expected -{bound:g} to {bound:g}",
                key=key,
            )
