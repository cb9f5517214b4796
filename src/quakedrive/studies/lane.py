"""Lane departure against JMA intensity, per record and driver (the paper study's driver run).

:func:`lane_departure_by_intensity` groups a results table (one row per case: a
``simulate_batch`` frame, the paper study's cases, or a sweep's results) by record, driver and
JMA instrumental intensity, and gives per group the share of cases whose body left the lane
during the run (``lane_departed``, computed by the simulation from Y, psi and the vehicle's
footprint for a lane of :data:`quakedrive.criteria.LANE_WIDTH_M`) and the largest excursion
beyond the lane edge (``max_lane_excursion_m``).  In the paper study a group is one record at
one PGA level over the study's speeds (the applied JMA intensity does not depend on the
speed).  :func:`lane_departure_figure` draws it (:func:`quakedrive.plots.paper.fig_lane_departure`).
"""

from __future__ import annotations

import pandas as pd

from quakedrive.errors import InputError

#: the columns :func:`lane_departure_by_intensity` reads
LANE_COLUMNS = ("record", "driver", "jma_intensity", "lane_departed", "max_lane_excursion_m")
#: decimals of the JMA intensity that make a group (the cases of one scaled motion share it)
JMA_DECIMALS = 6


def lane_departure_by_intensity(
    cases: pd.DataFrame, speed_kmh: float | None = None, source=None
) -> pd.DataFrame:
    """Share of lane departures and largest excursion per record, driver and JMA intensity.

    Parameters
    ----------
    cases : DataFrame
        One row per case with the columns of :data:`LANE_COLUMNS` (and ``speed_kmh`` when
        ``speed_kmh`` is given; ``status``: rows whose run ``failed`` are left out).
    speed_kmh : float, optional
        Only the cases at this speed [km/h]; None: every speed.
    source : str or Path, optional
        Named in errors.

    Returns
    -------
    DataFrame
        Columns ``record``, ``driver``, ``jma_intensity`` (the group's, unrounded mean),
        ``n_cases``, ``lane_departure_probability`` (share of the group's cases with
        ``lane_departed``, in [0, 1]), ``max_lane_excursion_m`` (the largest of the group
        [m], 0 when no case left the lane); sorted by record (first appearance), driver
        (``none`` first) and intensity.

    Raises
    ------
    InputError
        A column is missing (results of a version before the driver) or holds bad values.
    """
    from quakedrive.criteria import boolean_column, check_columns, numeric_column

    check_columns(cases, LANE_COLUMNS, source)
    d = cases
    if "status" in d.columns:
        d = d[d["status"].astype(str) != "failed"]
    if speed_kmh is not None:
        check_columns(d, ["speed_kmh"], source)
        d = d[d["speed_kmh"] == float(speed_kmh)]
    d = pd.DataFrame(
        {
            "record": d["record"].astype(str).to_numpy(),
            "driver": d["driver"].astype(str).to_numpy(),
            "jma_intensity": numeric_column(d, "jma_intensity", source),
            "departed": boolean_column(d, "lane_departed", source).astype(float),
            "excursion": numeric_column(d, "max_lane_excursion_m", source),
        }
    )
    if (d["excursion"] < 0).any():
        raise InputError(source, "expected values >= 0 [m]", key="max_lane_excursion_m")
    d["level"] = d["jma_intensity"].round(JMA_DECIMALS)
    g = d.groupby(["record", "driver", "level"], sort=False)
    out = g.agg(
        jma_intensity=("jma_intensity", "mean"),
        n_cases=("departed", "size"),
        lane_departure_probability=("departed", "mean"),
        max_lane_excursion_m=("excursion", "max"),
    ).reset_index()
    order = {r: i for i, r in enumerate(pd.unique(d["record"]))}
    out["_r"] = out["record"].map(order)
    out["_d"] = out["driver"] != "none"
    out = out.sort_values(["_r", "_d", "driver", "level"], kind="stable")
    cols = ["record", "driver", "jma_intensity", "n_cases", "lane_departure_probability"]
    return out[[*cols, "max_lane_excursion_m"]].reset_index(drop=True)


def lane_departure_summary(table: pd.DataFrame) -> dict:
    """The table of :func:`lane_departure_by_intensity` as JSON data: ``{record: {driver:
    {"jma_intensity": [...], "n_cases": [...], "lane_departure_probability": [...],
    "max_lane_excursion_m": [...]}}}``."""
    out: dict = {}
    for (rec, drv), g in table.groupby(["record", "driver"], sort=False):
        out.setdefault(str(rec), {})[str(drv)] = {
            "jma_intensity": [float(x) for x in g["jma_intensity"]],
            "n_cases": [int(x) for x in g["n_cases"]],
            "lane_departure_probability": [float(x) for x in g["lane_departure_probability"]],
            "max_lane_excursion_m": [float(x) for x in g["max_lane_excursion_m"]],
        }
    return out


def lane_departure_figure(cases: pd.DataFrame, speed_kmh: float | None = None, title: str = ""):
    """The figure of :func:`lane_departure_by_intensity` from a results frame ``cases``."""
    from quakedrive.plots.paper import fig_lane_departure

    return fig_lane_departure(lane_departure_by_intensity(cases, speed_kmh), title)
