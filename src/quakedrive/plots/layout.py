"""Fixed figure margins in inches, instead of matplotlib's layout engines.

Constrained and tight layout measure every tick label and title of a figure before drawing it;
on the paper study's ten figures that was half of ``savefig`` (about 1.5 s of the warm run).
The figures here have known contents (one axis label and tick labels of at most ~6 characters
per side), so margins fixed in inches -- the same on every figure size -- leave room for them
without measuring.  A figure whose labels are longer gives wider margins explicitly.

Panel titles go through :func:`title`, at a fixed height: matplotlib's automatic title
placement measures the y axis (tick labels, offset text) of every titled panel at each draw,
about a sixth of the paper figures' drawing time.
"""

from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

#: Default margins [in]: left fits a y label and 6-character tick labels at 10 pt, bottom an
#: x label and tick labels, top a 10 pt panel title; ``wspace``/``hspace`` between panels.
MARGINS_IN = {"left": 0.8, "right": 0.2, "bottom": 0.55, "top": 0.35, "wspace": 0.3, "hspace": 0.3}


def figure(
    nrows: int = 1,
    ncols: int = 1,
    figsize: tuple[float, float] = (6.4, 4.2),
    **kw,
) -> tuple[Figure, np.ndarray]:
    """A figure on an Agg canvas (no pyplot) with a grid of panels and margins fixed in inches.

    Parameters
    ----------
    nrows, ncols : int
        Panels.
    figsize : (float, float)
        Width and height [in].
    **kw
        ``left``, ``right``, ``bottom``, ``top`` (figure edge to the panels), ``wspace``,
        ``hspace`` (between panels), all [in] (defaults :data:`MARGINS_IN`); anything else
        goes to :meth:`matplotlib.figure.Figure.subplots` (e.g. ``sharex``).

    Returns
    -------
    (Figure, ndarray of Axes)
        The axes always 2-D, shape ``(nrows, ncols)``.
    """
    m = {k: float(kw.pop(k, v)) for k, v in MARGINS_IN.items()}
    w, h = figsize
    ax_w = (w - m["left"] - m["right"] - (ncols - 1) * m["wspace"]) / ncols
    ax_h = (h - m["top"] - m["bottom"] - (nrows - 1) * m["hspace"]) / nrows
    if ax_w <= 0 or ax_h <= 0:
        raise ValueError(f"margins {m} leave no room for {nrows}x{ncols} panels in {figsize} in")
    grid = {
        "left": m["left"] / w,
        "right": 1.0 - m["right"] / w,
        "bottom": m["bottom"] / h,
        "top": 1.0 - m["top"] / h,
        "wspace": m["wspace"] / ax_w,
        "hspace": m["hspace"] / ax_h,
    }
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, squeeze=False, gridspec_kw=grid, **kw)


def suptitle(fig: Figure, axes: np.ndarray, text: str, fontsize: float = 10, room: float = 0.3):
    """A title above every panel, moving the panels down by ``room`` [in] to make space."""
    h = fig.get_figheight()
    grid = axes.flat[0].get_gridspec()
    grid.update(top=grid.top - room / h)
    for ax in axes.flat:  # GridSpec.update does not move axes made by Figure.subplots
        ax.set_position(ax.get_subplotspec().get_position(fig))
    fig.suptitle(text, fontsize=fontsize, y=1.0 - 0.06 / h, va="top")


def title(ax, text: str, **kw):
    """A panel title at the top edge of ``ax`` (``y=1`` plus the usual padding), placed without
    measuring the axes.

    matplotlib's automatic placement only moves a title up when tick labels or the axis label
    are on top, or when a y-axis offset text (``1e-5``, ``+1000``) would overlap it; the panels
    here have neither, so the title lands where it would anyway.  ``kw``: as
    :meth:`matplotlib.axes.Axes.set_title` (``fontsize``, ``loc``).
    """
    return ax.set_title(text, y=1.0, **kw)
