"""Figures of the paper study that are not single-vehicle figures: Figs. 10, 11 and 13-17.

Figs. 4, 9 and 12 are :mod:`quakedrive.plots.vehicle`'s.  Every function returns a
:class:`matplotlib.figure.Figure` built without pyplot (rendered by Agg on ``savefig``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from quakedrive.plots.layout import figure as _figure
from quakedrive.plots.layout import title as _title

#: Axis labels (with units) of the case columns.
LABELS = {
    "pga_transverse_cm_s2": "PGA (transverse) [cm/s$^2$]",
    "pgv_transverse_cm_s": "PGV (transverse) [cm/s]",
    "jma_intensity": "JMA instrumental intensity [-]",
    "si_cm_s": "SI value (transverse) [cm/s]",
    "max_lateral_velocity_m_s": "Max. relative lateral velocity [m/s]",
    "max_yaw_rate_rad_s": "Max. yaw rate [rad/s]",
    "max_abs_acc_transverse_m_s2": "Max. absolute transverse acceleration [m/s$^2$]",
}

#: Figs. 13-17 as plain data: (x, y) column pairs; ``all_speeds``: one panel per speed.
INDEX_FIGURES: dict[str, dict] = {
    "fig13_lateral_velocity_pga": {
        "pairs": [("pga_transverse_cm_s2", "max_lateral_velocity_m_s")],
        "all_speeds": True,
        "caption": "Fig. 13: maximum relative lateral velocity against transverse PGA, "
        "(a), (b): one panel per speed",
    },
    "fig14_yaw_rate_pga": {
        "pairs": [("pga_transverse_cm_s2", "max_yaw_rate_rad_s")],
        "all_speeds": True,
        "caption": "Fig. 14: maximum yaw rate against transverse PGA, one panel per speed",
    },
    "fig15_pgv": {
        "pairs": [
            ("pgv_transverse_cm_s", "max_lateral_velocity_m_s"),
            ("pgv_transverse_cm_s", "max_yaw_rate_rad_s"),
        ],
        "all_speeds": False,
        "caption": "Fig. 15: (a) maximum relative lateral velocity and (b) maximum yaw rate "
        "against transverse PGV, {speed:g} km/h",
    },
    "fig16_jma": {
        "pairs": [
            ("jma_intensity", "max_lateral_velocity_m_s"),
            ("jma_intensity", "max_yaw_rate_rad_s"),
        ],
        "all_speeds": False,
        "caption": "Fig. 16: (a) maximum relative lateral velocity and (b) maximum yaw rate "
        "against JMA instrumental intensity, {speed:g} km/h",
    },
    "fig17_abs_acc": {
        "pairs": [
            ("pga_transverse_cm_s2", "max_abs_acc_transverse_m_s2"),
            ("jma_intensity", "max_abs_acc_transverse_m_s2"),
        ],
        "all_speeds": False,
        "caption": "Fig. 17: maximum absolute transverse acceleration (eq. 21b) against "
        "(a) transverse PGA and (b) JMA instrumental intensity, {speed:g} km/h",
    },
}

_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")


def fig10_inputs(histories: Sequence[pd.DataFrame]) -> Figure:
    """Fig. 10: transverse input accelerations, one panel per record.

    Parameters
    ----------
    histories : sequence of DataFrame
        Each with columns ``record``, ``time_s`` [s], ``acc_transverse_cm_s2`` [cm/s2].
    """
    n = len(histories)
    fig, axes = _figure(n, 1, (7.0, 1.5 * n + 0.8), left=0.85, top=0.3, hspace=0.55)
    for k, (ax, h) in enumerate(zip(axes[:, 0], histories, strict=True)):
        a = h["acc_transverse_cm_s2"].to_numpy()
        ax.plot(h["time_s"], a, color="k", lw=0.5)
        ax.set_ylabel("[cm/s$^2$]")
        _title(
            ax,
            f"({chr(97 + k)}) {h['record'].iloc[0]}  (max {np.max(np.abs(a)):.0f} cm/s$^2$)",
            fontsize=9,
            loc="left",
        )
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("Time [s]")
    return fig


def fig11_spectra(spectra: pd.DataFrame) -> Figure:
    """Fig. 11: 5 % absolute acceleration response spectra against frequency (log axis).

    Parameters
    ----------
    spectra : DataFrame
        Columns ``record``, ``frequency_hz`` [Hz], ``sa_cm_s2`` [cm/s2].
    """
    fig, axes = _figure(1, 1, (6.4, 4.2), top=0.3)
    ax = axes[0, 0]
    for k, (name, g) in enumerate(spectra.groupby("record", sort=False)):
        g = g.sort_values("frequency_hz")
        ax.plot(g["frequency_hz"], g["sa_cm_s2"], lw=1.3, label=name, ls="-" if k < 5 else "--")
    ax.set_xscale("log")
    ax.set_xlabel("Frequency [Hz]")
    ax.set_ylabel("Absolute acceleration response (h = 5 %) [cm/s$^2$]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def fig_vs_index(cases: pd.DataFrame, spec: Mapping, speeds: Sequence[float]) -> Figure:
    """Figs. 13-17: maximum responses against an intensity measure, one series per record.

    Parameters
    ----------
    cases : DataFrame
        One row per case with ``record``, ``speed_kmh`` and the columns named in ``spec``.
    spec : mapping
        An entry of :data:`INDEX_FIGURES`.
    speeds : sequence of float
        [km/h]; with ``spec["all_speeds"]`` one panel per speed, else the rows of ``speeds[0]``.
    """
    if spec["all_speeds"]:
        panels = [(spec["pairs"][0][0], spec["pairs"][0][1], float(s)) for s in speeds]
    else:
        panels = [(x, y, float(speeds[0])) for x, y in spec["pairs"]]
    n = len(panels)
    fig, axes = _figure(1, n, (4.4 * n, 4.0), left=0.85, wspace=0.95)
    for k, (ax, (x, y, sp)) in enumerate(zip(axes[0], panels, strict=True)):
        d = cases[cases["speed_kmh"] == sp]
        for j, (name, g) in enumerate(d.groupby("record", sort=False)):
            g = g.sort_values(x)
            ax.plot(g[x], g[y], marker=_MARKERS[j % len(_MARKERS)], ms=4, lw=0.8, label=name)
        ax.set_xlabel(LABELS.get(x, x))
        ax.set_ylabel(LABELS.get(y, y))
        _title(ax, f"({chr(97 + k)}) {sp:g} km/h", fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
        ax.set_ylim(bottom=0)
    axes[0, 0].legend(fontsize=7)
    return fig


def fig_lane_departure(table: pd.DataFrame, title: str = "") -> Figure:
    """Lane departure against JMA intensity: (a) the share of cases whose body left the lane,
    (b) the largest excursion beyond the lane edge; one colour per record, one line style per
    driver (the open loop ``none`` dashed).

    Parameters
    ----------
    table : DataFrame
        :func:`quakedrive.studies.lane.lane_departure_by_intensity`: ``record``, ``driver``,
        ``jma_intensity``, ``lane_departure_probability`` [-], ``max_lane_excursion_m`` [m].
    title : str
        Above the panels (e.g. the driver and the speeds).
    """
    fig, axes = _figure(1, 2, (9.6, 4.4), left=0.85, wspace=0.95, top=0.6 if title else 0.35)
    records = list(pd.unique(table["record"]))
    colours = {r: f"C{i % 10}" for i, r in enumerate(records)}
    panels = (
        ("lane_departure_probability", "Share of cases leaving the lane [-]"),
        ("max_lane_excursion_m", "Largest excursion beyond the lane edge [m]"),
    )
    for k, (ax, (col, ylabel)) in enumerate(zip(axes[0], panels, strict=True)):
        for (rec, drv), g in table.groupby(["record", "driver"], sort=False):
            g = g.sort_values("jma_intensity")
            j = records.index(rec)
            ax.plot(
                g["jma_intensity"],
                g[col],
                color=colours[rec],
                ls="--" if drv == "none" else "-",
                marker=_MARKERS[j % len(_MARKERS)],
                ms=4,
                lw=0.9,
                label=f"{rec}, {'open loop' if drv == 'none' else drv}",
            )
        ax.set_xlabel(LABELS["jma_intensity"])
        ax.set_ylabel(ylabel)
        ax.set_title(f"({chr(97 + k)})", fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
        ax.set_ylim(bottom=0)
    axes[0, 0].set_ylim(-0.03, 1.03)
    axes[0, 0].legend(fontsize=6)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
