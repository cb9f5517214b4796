"""Failure criteria: from the summary of one run to "did this case fail?".

Each criterion reads the summary columns of a sweep results table (one row per case, see
``docs/ARCHITECTURE.md``) and returns one boolean per case.  The criteria and their sources are
described in ``docs/decisions.md``.

Names (as parsed by :func:`parse_criterion`)

=========================  =======================================================  ===========
name                       fails when                                               default
=========================  =======================================================  ===========
``lane-departure[=M]``     max abs Y (relative lateral displacement, Eq. (6b)) in   M = (3.5 -
                           the evaluation window > lateral margin M [m]             width) / 2
``lane-exit[=E]``          any corner of the body beyond a lane edge during the      --
                           whole run (``lane_departed``, the driver kernel's
                           footprint from Y and psi); with E: the largest
                           excursion beyond the edge ``max_lane_excursion_m`` > E [m]
``lift-off``               min tyre load W_total (Eq. (15)) <= 0 N, or status
                           ``lift-off`` (a tyre unloaded between samples)
``load-transfer[=LTR]``    max abs (W_left - W_right)/(W_left + W_right) >= LTR     LTR = 1.0
``sideslip``               an axle's friction is fully used: max abs Fy / D >= 1
                           (Eqs. (8)-(9c))
``lateral-velocity=V``     max abs v (Eq. (11b)) >= V [m/s]
``yaw-rate=R``             max abs r (Eq. (2)) >= R [rad/s]
``abs-acc=A``              max abs a_TR (Eq. (21)) >= A [m/s2]
=========================  =======================================================  ===========

Every value must be finite and > 0; ``load-transfer`` at most 1 (|LTR| <= 1 while both wheel
loads are >= 0, Eq. (15)); the ``lane-departure`` margin below half the lane width (the margin of
a vehicle of width w is (lane width - w) / 2).  :func:`check_threshold` enforces this for
:func:`parse_criterion` and for a :class:`Criterion` built directly.

``lane-departure`` is the open loop's criterion of the paper's model (the centre of gravity's
offset, the car parallel to its lane, in a window that ends one reaction time after the
strong motion: a driver would take over then).  ``lane-exit`` reads what the simulation
computed on the whole run from the body's corners (yaw included) for a lane of
:data:`LANE_WIDTH_M`, with or without a driver in the loop (docs/driver.md); results written
before those columns existed are refused with a message that says so.

A case whose run ended in a spin-out (``status == "spin-out"``) fails every criterion: the vehicle
has lost control and its maxima are only those up to the end of the run.  So does a case in which
a tyre left the road (``status == "lift-off"``, or ``valid`` false): a wheel lift is the onset of
rollover (load-transfer ratio 1), and past it the model (no wheel-lift or roll dynamics) says
nothing reliable, so its later maxima cannot clear the case (docs/decisions.md).  Cases whose run
failed (``status == "failed"``) have no usable values: :func:`usable_cases` removes them (and says
how many), :func:`evaluate` refuses them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from quakedrive.errors import InputError, ParameterError, QuakedriveError

if TYPE_CHECKING:  # pandas is imported where a table is built (0.24 s; `quakedrive run` needs none)
    import pandas as pd

#: Lane width of Japanese expressways [m] (Road Structure Ordinance, class 1: 3.5 m).
LANE_WIDTH_M = 3.5
#: Default driver perception-reaction time [s] added to the end of strong motion (Green 2000).
REACTION_TIME_S = 1.5
#: Default sampling interval of ``lateral_displacement_envelope_m`` [s] (docs/ARCHITECTURE.md).
ENVELOPE_DT_S = 0.5
#: criterion name -> (summary column, unit, needs a value, default threshold)
CRITERIA: dict[str, tuple[str, str, bool, float | None]] = {
    "lane-departure": ("max_lateral_displacement_m", "m", False, None),
    "lane-exit": ("lane_departed", "m", False, None),
    "lift-off": ("min_tyre_load_n", "N", False, 0.0),
    "load-transfer": ("max_load_transfer_ratio", "-", False, 1.0),
    "sideslip": ("max_friction_use_front", "-", False, 1.0),
    "lateral-velocity": ("max_lateral_velocity_m_s", "m/s", True, None),
    "yaw-rate": ("max_yaw_rate_rad_s", "rad/s", True, None),
    "abs-acc": ("max_abs_acc_transverse_m_s2", "m/s2", True, None),
}

#: criterion name -> the continuous response (positive) whose dispersion measures an index
RESPONSE_COLUMN: dict[str, str] = {
    "lane-departure": "max_lateral_displacement_m",
    "lane-exit": "max_lane_excursion_m",
    "lift-off": "max_load_transfer_ratio",
    "load-transfer": "max_load_transfer_ratio",
    "sideslip": "max_friction_use_front/rear",
    "lateral-velocity": "max_lateral_velocity_m_s",
    "yaw-rate": "max_yaw_rate_rad_s",
    "abs-acc": "max_abs_acc_transverse_m_s2",
}

WINDOWS = ("reaction", "record")
#: Statuses (docs/model.md) whose case fails every criterion: lost control or past validity.
FAIL_STATUSES = ("spin-out", "lift-off")


@dataclass(frozen=True)
class Criterion:
    """One failure criterion.

    Parameters
    ----------
    name : str
        One of :data:`CRITERIA`.
    threshold : float or None
        The limit in the criterion's unit; ``None`` for ``lane-departure`` means the margin
        ``(lane_width_m - vehicle width) / 2`` of each row's vehicle; for ``lane-exit``, any
        excursion (the ``lane_departed`` column).
    window : {"reaction", "record"}
        Lane departure only: ``"reaction"`` evaluates max abs Y up to the end of strong motion
        plus ``reaction_time_s`` (read from the envelope); ``"record"`` over the whole run.
    reaction_time_s : float
        Driver perception-reaction time [s] (default 1.5 s, Green 2000).
    lane_width_m : float
        Lane width [m] (default 3.5 m).
    """

    name: str
    threshold: float | None = None
    window: str = "reaction"
    reaction_time_s: float = REACTION_TIME_S
    lane_width_m: float = LANE_WIDTH_M

    def __post_init__(self) -> None:
        check_threshold(self.name, self.threshold, self.lane_width_m)

    @property
    def label(self) -> str:
        """The criterion as the user spells it, e.g. ``"yaw-rate=0.1"``."""
        if self.threshold is None or (
            not CRITERIA[self.name][2] and self.threshold == CRITERIA[self.name][3]
        ):
            return self.name
        return f"{self.name}={self.threshold:g}"

    @property
    def unit(self) -> str:
        return CRITERIA[self.name][1]

    @property
    def response_column(self) -> str:
        """The continuous response used for the index efficiency (dispersion)."""
        if self.name == "lane-departure" and self.window == "reaction":
            return "lateral_displacement_envelope_m"
        return RESPONSE_COLUMN[self.name]

    def as_dict(self) -> dict:
        out = {
            "name": self.name,
            "label": self.label,
            "threshold": self.threshold,
            "unit": self.unit,
            "response_column": self.response_column,
        }
        if self.name == "lane-departure":
            out.update(
                window=self.window,
                reaction_time_s=self.reaction_time_s,
                lane_width_m=self.lane_width_m,
            )
        if self.name == "lane-exit":
            out.update(window="run", lane_width_m=LANE_WIDTH_M, column=self.columns[0])
        return out

    @property
    def columns(self) -> tuple[str, ...]:
        """``lane-exit``: the column it decides on (``lane_departed`` without a value)."""
        if self.name == "lane-exit" and self.threshold is not None:
            return ("max_lane_excursion_m",)
        return (CRITERIA[self.name][0],)


def check_threshold(name: str, threshold: float | None, lane_width_m: float = LANE_WIDTH_M) -> None:
    """Check a criterion's limit against the range its response can take.

    * every limit: finite and > 0 (``lift-off`` compares with 0 N itself);
    * ``load-transfer``: in (0, 1], since |LTR| = |W_l - W_r| / (W_l + W_r) <= 1 while both
      wheel loads are >= 0 (Eq. (15)), so a limit above 1 could never be reached;
    * ``lane-departure``: margin M < ``lane_width_m`` / 2, since the margin of a vehicle of
      width w centred in its lane is (lane width - w) / 2.

    Raises
    ------
    ParameterError
        Named ``criterion``, the message naming the criterion.
    """
    if name not in CRITERIA:
        raise ParameterError(
            "criterion", f"unknown criterion {name!r}; expected one of {', '.join(CRITERIA)}"
        )
    unit = CRITERIA[name][1]
    if threshold is None:
        if name not in ("lane-departure", "lane-exit"):
            raise ParameterError("criterion", f"{name!r} needs a value: {name}=X [{unit}]")
        return
    if name == "lift-off":
        if threshold != 0.0:
            raise ParameterError("criterion", f"lift-off: the limit is 0 N, got {threshold}")
        return
    try:
        value = float(threshold)
    except (TypeError, ValueError):
        raise ParameterError("criterion", f"{name}: value {threshold!r} is not a number") from None
    if not math.isfinite(value) or value <= 0:
        raise ParameterError("criterion", f"{name}: value must be > 0 [{unit}], got {threshold}")
    if name == "load-transfer" and value > 1.0:
        raise ParameterError(
            "criterion",
            f"load-transfer: value must be in (0, 1] (|LTR| <= 1 by Eq. (15)), got {threshold}",
        )
    if name == "lane-departure" and math.isfinite(lane_width_m) and value >= lane_width_m / 2:
        raise ParameterError(
            "criterion",
            f"lane-departure: margin must be below half the lane width ({lane_width_m:g} m / 2 "
            f"= {lane_width_m / 2:g} m; margin = (lane - vehicle width) / 2), got {threshold} m",
        )


def parse_criterion(
    text: str,
    *,
    window: str = "reaction",
    reaction_time_s: float = REACTION_TIME_S,
    lane_width_m: float = LANE_WIDTH_M,
) -> Criterion:
    """Parse ``NAME[=VALUE]`` into a :class:`Criterion`.

    Parameters
    ----------
    text : str
        e.g. ``"lane-departure"``, ``"lane-departure=0.5"``, ``"yaw-rate=0.1"``.
    window, reaction_time_s, lane_width_m
        See :class:`Criterion`.

    Returns
    -------
    Criterion

    Raises
    ------
    ParameterError
        Unknown name, missing/unparseable/non-positive value, or bad window options.
    """
    if not isinstance(text, str) or not text.strip():
        raise ParameterError("criterion", "empty; expected NAME[=VALUE], e.g. yaw-rate=0.1")
    name, sep, value = text.strip().partition("=")
    name = name.strip().lower()
    if name not in CRITERIA:
        raise ParameterError(
            "criterion", f"unknown criterion {name!r}; expected one of {', '.join(CRITERIA)}"
        )
    _, unit, needs_value, default = CRITERIA[name]
    threshold: float | None = default
    if sep:
        if name in ("lift-off", "sideslip"):
            raise ParameterError("criterion", f"{name!r} takes no value (got {value!r})")
        try:
            threshold = float(value)
        except ValueError:
            raise ParameterError(
                "criterion", f"{name}: value {value!r} is not a number [{unit}]"
            ) from None
    elif needs_value:
        raise ParameterError("criterion", f"{name!r} needs a value: {name}=X [{unit}]")
    if window not in WINDOWS:
        raise ParameterError("window", f"expected one of {', '.join(WINDOWS)}, got {window!r}")
    if not math.isfinite(reaction_time_s) or reaction_time_s < 0:
        raise ParameterError("reaction_time_s", f"must be >= 0 [s], got {reaction_time_s}")
    if not math.isfinite(lane_width_m) or lane_width_m <= 0:
        raise ParameterError("lane_width_m", f"must be > 0 [m], got {lane_width_m}")
    check_threshold(name, threshold, lane_width_m)
    if name == "lane-exit" and lane_width_m != LANE_WIDTH_M:
        raise ParameterError(
            "lane_width_m",
            f"lane-exit reads the lane departure the simulation computed for a "
            f"{LANE_WIDTH_M:g} m lane; got {lane_width_m:g} m (use lane-departure for another)",
        )
    return Criterion(name, threshold, window, float(reaction_time_s), float(lane_width_m))


def lateral_margin(vehicle_width_m: float, lane_width_m: float = LANE_WIDTH_M) -> float:
    """Free lateral space on each side of a vehicle centred in its lane [m].

    ``(lane_width_m - vehicle_width_m) / 2``; 3.5 m and 1.695 m give 0.9025 m.
    """
    margin = (lane_width_m - vehicle_width_m) / 2.0
    if not margin > 0:
        raise ParameterError(
            "lane_width_m",
            f"the vehicle ({vehicle_width_m} m) does not fit in the lane ({lane_width_m} m)",
        )
    return margin


def vehicle_width(name: str) -> float:
    """Overall width [m] of a vehicle preset or TOML file: its ``width`` (the data file's value)."""
    from quakedrive.vehicle import get_vehicle

    try:
        return float(get_vehicle(name).width)
    except QuakedriveError:
        raise ParameterError(
            "criterion",
            f"lane-departure: width of vehicle {name!r} unknown; give the margin: lane-departure=M",
        ) from None


# ---------------------------------------------------------------------------------- tables


def required_columns(criterion: Criterion) -> list[str]:
    """Summary columns :func:`evaluate` needs for ``criterion``."""
    if criterion.name == "sideslip":
        cols = ["max_friction_use_front", "max_friction_use_rear"]
    elif criterion.name == "lane-exit":
        cols = [*dict.fromkeys([*criterion.columns, "max_lane_excursion_m"])]
    else:
        cols = [CRITERIA[criterion.name][0]]
    if criterion.name == "lane-departure":
        if criterion.threshold is None:
            cols.append("vehicle")
        if criterion.window == "reaction":
            cols += ["lateral_displacement_envelope_m", "t_strong_motion_end_s"]
    return cols


def check_columns(df: pd.DataFrame, columns: Iterable[str], source: str | Path | None) -> None:
    """Raise :class:`InputError` naming ``source`` and the first missing column."""
    from quakedrive.sweep.store import missing_column_message

    for col in columns:
        if col not in df.columns:
            raise InputError(source, missing_column_message(col), key=col)


def read_results(
    path: str | Path, columns: Sequence[str] = (), partial: bool = False
) -> pd.DataFrame:
    """Kept for callers of the old name: :func:`quakedrive.sweep.store.read_results` (the one
    reader) with ``columns`` required, the stored row order, at least one row, and the folder
    checked against its manifest (foreign parts refused; an unfinished sweep unless
    ``partial``)."""
    from quakedrive.sweep.store import read_results as read

    return read(path, require=columns, sort=False, nonempty=True, partial=partial)


def usable_cases(df: pd.DataFrame) -> tuple[pd.DataFrame, int]:
    """Drop cases whose run failed (``status == "failed"``); return them and how many went."""
    if "status" not in df.columns:
        return df, 0
    bad = df["status"].astype(str) == "failed"
    return df.loc[~bad].reset_index(drop=True), int(bad.sum())


def numeric_column(df: pd.DataFrame, col: str, source) -> np.ndarray:
    """A column as finite floats; a non-numeric or non-finite value names the column."""
    try:
        values = df[col].to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise InputError(source, "column is not numeric", key=col) from None
    bad = ~np.isfinite(values)
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(source, f"non-finite value in row {row} ({int(bad.sum())} rows)", key=col)
    return values


def boolean_column(df: pd.DataFrame, col: str, source) -> np.ndarray:
    """A yes/no column (bool, or 0/1) as a bool array; anything else names the column."""
    values = df[col].to_numpy()
    ok = np.array([isinstance(v, (bool, np.bool_)) or v in (0, 1) for v in values], dtype=bool)
    if not ok.all():
        row = int(np.flatnonzero(~ok)[0])
        msg = f"expected true/false, got {values[row]!r} in row {row} ({int((~ok).sum())} rows)"
        raise InputError(source, msg, key=col)
    return values.astype(bool)


def windowed_displacement(
    envelopes: Sequence, t_end_s: np.ndarray, envelope_dt_s: np.ndarray | float
) -> np.ndarray:
    """Max abs Y [m] up to ``t_end_s``, read from running-max envelopes.

    ``envelope[k]`` is max abs Y over [0, k dt].  The value taken is the last sample at or
    before ``t_end_s`` (``k = floor(t_end / dt)``), so a departure after the window never
    counts; a run shorter than the window gives its last sample (the whole run).

    Parameters
    ----------
    envelopes : sequence of array-like
        One running-max envelope per case [m].
    t_end_s : ndarray
        End of the evaluation window per case [s].
    envelope_dt_s : float or ndarray
        Envelope sampling interval [s].
    """
    t_end_s = np.asarray(t_end_s, dtype=float)
    dt = np.broadcast_to(np.asarray(envelope_dt_s, dtype=float), t_end_s.shape)
    out = np.empty(t_end_s.shape)
    for i, env in enumerate(envelopes):
        env = np.asarray(env, dtype=float)
        if env.ndim != 1 or env.size == 0 or not np.isfinite(env).all():
            raise ValueError(f"row {i}: envelope is empty or not finite")
        k = int(np.floor(t_end_s[i] / dt[i] + 1e-9))
        out[i] = env[min(max(k, 0), env.size - 1)]
    return out


def response_values(
    df: pd.DataFrame,
    criterion: Criterion,
    *,
    source: str | Path | None = None,
    envelope_dt_s: float = ENVELOPE_DT_S,
) -> np.ndarray:
    """The criterion's response per case, in its unit (what :func:`evaluate` compares).

    lane-departure: windowed max abs Y [m]; lane-exit: the largest excursion beyond the lane
    edge [m] (0 if the body stayed inside); sideslip: max of front and rear friction use;
    the others: their column.
    """
    check_columns(df, required_columns(criterion), source)
    if criterion.name == "sideslip":
        return np.maximum(
            numeric_column(df, "max_friction_use_front", source),
            numeric_column(df, "max_friction_use_rear", source),
        )
    if criterion.name == "lane-exit":
        return numeric_column(df, "max_lane_excursion_m", source)
    if criterion.name == "lane-departure" and criterion.window == "reaction":
        t_end = numeric_column(df, "t_strong_motion_end_s", source) + criterion.reaction_time_s
        dt = (
            numeric_column(df, "envelope_dt_s", source)
            if "envelope_dt_s" in df.columns
            else envelope_dt_s
        )
        if np.any(np.asarray(dt) <= 0):
            raise InputError(source, "envelope interval must be > 0 [s]", key="envelope_dt_s")
        try:
            return windowed_displacement(df["lateral_displacement_envelope_m"], t_end, dt)
        except (TypeError, ValueError) as err:
            raise InputError(source, str(err), key="lateral_displacement_envelope_m") from None
    return numeric_column(df, CRITERIA[criterion.name][0], source)


def thresholds(df: pd.DataFrame, criterion: Criterion, source=None) -> np.ndarray:
    """The limit per case: the criterion's threshold, or each vehicle's lateral margin [m]."""
    if criterion.threshold is not None:
        return np.full(len(df), float(criterion.threshold))
    if criterion.name == "lane-exit":  # any excursion beyond the edge
        return np.zeros(len(df))
    widths = {v: vehicle_width(str(v)) for v in df["vehicle"].unique()}
    return np.array(
        [lateral_margin(widths[v], criterion.lane_width_m) for v in df["vehicle"]], dtype=float
    )


def evaluate(
    df: pd.DataFrame,
    criterion: Criterion | str,
    *,
    source: str | Path | None = None,
    envelope_dt_s: float = ENVELOPE_DT_S,
) -> pd.Series:
    """Which cases fail ``criterion``.

    Parameters
    ----------
    df : DataFrame
        Sweep results (summary columns of docs/ARCHITECTURE.md), one row per case.
    criterion : Criterion or str
        A criterion or its name (parsed by :func:`parse_criterion`).
    source : str or Path, optional
        Where ``df`` came from (named in errors).
    envelope_dt_s : float
        Envelope interval [s] when the table has no ``envelope_dt_s`` column.

    Returns
    -------
    Series of bool
        True where the case fails, indexed like ``df``, named after the criterion.

    Raises
    ------
    InputError
        A needed column is missing or has non-finite values, or a run failed.
    """
    if isinstance(criterion, str):
        criterion = parse_criterion(criterion)
    if "status" in df.columns and (df["status"].astype(str) == "failed").any():
        n = int((df["status"].astype(str) == "failed").sum())
        raise InputError(
            source, f"{n} case(s) with status 'failed' (drop them first)", key="status"
        )
    value = response_values(df, criterion, source=source, envelope_dt_s=envelope_dt_s)
    limit = thresholds(df, criterion, source)
    if criterion.name == "lane-exit" and criterion.threshold is None:
        failed = boolean_column(df, "lane_departed", source)
    elif criterion.name == "lift-off":
        failed = value <= limit
    elif criterion.name in ("lane-departure", "lane-exit"):
        failed = value > limit
    else:
        failed = value >= limit
    if "status" in df.columns:
        failed = failed | df["status"].astype(str).isin(FAIL_STATUSES).to_numpy()
    if "valid" in df.columns:  # e.g. a spin-out after a lift-off
        failed = failed | ~df["valid"].astype(bool).to_numpy()
    import pandas as pd

    return pd.Series(failed, index=df.index, name=criterion.label)
