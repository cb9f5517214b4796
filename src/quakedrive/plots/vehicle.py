"""Figures of the vehicle's response: the paper's Figs. 4, 9 and 12.

Each function returns a :class:`matplotlib.figure.Figure` built without pyplot (so no GUI
backend is involved; ``fig.savefig("x.png")`` renders with Agg).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from quakedrive.plots.layout import figure as _figure
from quakedrive.plots.layout import suptitle
from quakedrive.plots.layout import title as _title


def fig4_transfer(
    frequency_hz: Sequence[float],
    magnitude: Sequence[float],
    peak_frequency_hz: float | None = None,
    title: str | None = "Transfer function of the vehicle model to vertical motion (Eq. 7)",
) -> Figure:
    """Fig. 4: |z2 / z_in| of eq. (7) against frequency (log axis).

    Parameters
    ----------
    frequency_hz : sequence of float
        Frequencies [Hz].
    magnitude : sequence of float
        |z2 / z_in| [-].
    peak_frequency_hz : float, optional
        Marked with a dashed line and its value [Hz].
    """
    fig, axes = _figure(top=0.35 if title else 0.15)
    ax = axes[0, 0]
    ax.plot(frequency_hz, magnitude, color="k", lw=1.5)
    ax.set_xscale("log")
    ax.set_xlabel("Frequency [Hz]")
    ax.set_ylabel("Amplitude |z$_2$ / z$_{in}$| [-]")
    ax.grid(True, which="both", alpha=0.3)
    if peak_frequency_hz is not None:
        ax.axvline(peak_frequency_hz, color="tab:red", ls="--", lw=1)
        ax.annotate(
            f"{peak_frequency_hz:.2f} Hz",
            (peak_frequency_hz, float(np.max(magnitude))),
            xytext=(6, -12),
            textcoords="offset points",
            color="tab:red",
        )
    if title:
        _title(ax, title, fontsize=10)
    return fig


def fig9_harmonic(
    frequency_hz: Sequence[float],
    amplitude_ratio: Sequence[float],
    phase_delay_deg: Sequence[float],
    linear: Mapping[str, Sequence[float]] | None = None,
    title: str | None = None,
) -> Figure:
    """Fig. 9: (a) amplitude ratio and (b) phase delay of a_TR against harmonic input.

    Parameters
    ----------
    frequency_hz, amplitude_ratio, phase_delay_deg : sequences
        The simulated points: [Hz], [-], [deg] (positive = lag).
    linear : mapping, optional
        A curve to draw under the points, e.g. the linear bicycle model, with keys
        ``frequency_hz``, ``amplitude_ratio``, ``phase_delay_deg``.
    """
    fig, axes = _figure(2, 1, figsize=(6.4, 6.0), left=0.85, hspace=0.35, sharex=True)
    ax_a, ax_p = axes[0, 0], axes[1, 0]
    if linear is not None:
        kw = dict(color="0.5", lw=1.2, label="linear bicycle model")
        ax_a.plot(linear["frequency_hz"], linear["amplitude_ratio"], **kw)
        ax_p.plot(linear["frequency_hz"], linear["phase_delay_deg"], **kw)
    kw = dict(color="k", marker="o", ms=4, lw=1.0, label="simulation")
    ax_a.plot(frequency_hz, amplitude_ratio, **kw)
    ax_p.plot(frequency_hz, phase_delay_deg, **kw)
    ax_a.set_xscale("log")
    ax_a.set_ylabel("Amplitude ratio a$_{TR}$ / $\\ddot{y}$ [-]")
    ax_a.set_ylim(bottom=0)
    ax_p.set_ylabel("Phase delay [deg]")
    ax_p.set_xlabel("Frequency [Hz]")
    _title(ax_a, "(a) amplitude ratio", fontsize=10, loc="left")
    _title(ax_p, "(b) phase delay", fontsize=10, loc="left")
    for ax in (ax_a, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    if linear is not None:
        ax_a.legend(fontsize=8)
    if title:
        suptitle(fig, axes, title)
    return fig


def fig12_response(
    histories: Mapping[str, Mapping[str, Sequence[float]]] | Mapping[str, Sequence[float]],
    title: str | None = None,
) -> Figure:
    """Fig. 12: relative lateral velocity, yaw rate and relative lateral displacement vs time.

    Parameters
    ----------
    histories : mapping
        Either one history (keys ``t`` [s], ``v`` [m/s], ``r`` [rad/s], ``Y`` [m]) or a mapping
        label -> such a history; each labelled history gets its own column of three panels.
    """
    if "t" in histories:
        histories = {"": histories}
    n = len(histories)
    titled = any(histories)
    fig, axes = _figure(
        3, n, figsize=(4.2 * n if n > 1 else 6.4, 6.8), left=0.9, wspace=0.65, hspace=0.15,
        top=0.35 if titled else 0.15, sharex="col",
    )  # fmt: skip
    rows = (
        ("v", "Relative lateral velocity [m/s]"),
        ("r", "Yaw rate [rad/s]"),
        ("Y", "Relative lateral displacement [m]"),
    )
    for j, (label, h) in enumerate(histories.items()):
        t = np.asarray(h["t"])
        for i, (key, ylabel) in enumerate(rows):
            ax = axes[i, j]
            ax.plot(t, np.asarray(h[key]), color="k", lw=0.9)
            ax.axhline(0.0, color="0.6", lw=0.5)
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel(ylabel, fontsize=9)
        axes[-1, j].set_xlabel("Time [s]")
        if label:
            _title(axes[0, j], label, fontsize=10)
    if title:
        suptitle(fig, axes, title)
    return fig
