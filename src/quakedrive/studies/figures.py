"""The paper study's figures (PNG) and the data behind each (CSV): Figs. 4 and 9-17.

:func:`write_figures` is the last step of :func:`quakedrive.studies.paper.run_paper`; it draws
with :mod:`quakedrive.plots` and writes ``<stem>.png`` and ``<stem>.csv`` into the output folder.
Figs. 10 and 11 (the records alone) can be drawn before the simulations (:func:`input_figures`).

Drawing is most of this step (about 0.1-0.9 s a figure, in matplotlib's tick and text code),
so with ``workers=2`` the figures are split between this process and one forked child (POSIX
``fork``: the child inherits the data, nothing is pickled) that draws its share and exits;
a child that fails is redrawn here, so the PNGs never depend on it.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

#: Relative drawing cost of a figure (Fig. 12: 15 panels of long histories), to split the work
COST = {"fig12_response": 4.0, "fig10_inputs": 1.5}
DPI = 110


@dataclass
class Outputs:
    """The figures and tables written: stem -> caption, stem -> CSV file name.

    :meth:`save` queues a figure (a function that builds it); :meth:`draw` renders the queue.
    """

    out: Path
    figures: dict[str, str] = field(default_factory=dict)
    tables: dict[str, str] = field(default_factory=dict)
    queue: list[tuple[str, Callable]] = field(default_factory=list)
    _behind: list = field(default_factory=list, repr=False)

    def save(self, build: Callable, stem: str, caption: str) -> None:
        self.queue.append((stem, build))
        self.figures[stem] = caption

    def draw(self, workers: int = 1) -> None:
        """Render every queued figure to ``<stem>.png``; ``workers=2``: half in a forked child.

        Figures handed to :meth:`draw_behind` before are finished too (:meth:`finish`)."""
        jobs, self.queue = self.queue, []
        child = []
        if workers > 1 and len(jobs) > 1 and _can_fork():
            jobs, child = _split(jobs)
        proc = _fork_drawing(child, self.out) if child else None
        _draw(jobs, self.out)
        _join(proc, child, self.out)
        self.finish()

    def draw_behind(self) -> None:
        """Render the queued figures in a forked child while this process goes on (drawn here
        and now where ``fork`` is not available); :meth:`finish` (or the next :meth:`draw`)
        waits for it and redraws here whatever a failed child did not write."""
        jobs, self.queue = self.queue, []
        if not jobs:
            return
        if not _can_fork():
            _draw(jobs, self.out)
            return
        self._behind.append((_fork_drawing(jobs, self.out), jobs))

    def finish(self) -> None:
        """Wait for the figures drawn behind (:meth:`draw_behind`)."""
        while self._behind:
            proc, jobs = self._behind.pop()
            _join(proc, jobs, self.out)

    def table(self, df: pd.DataFrame, stem: str) -> None:
        df.to_csv(self.out / f"{stem}.csv", index=False)
        self.tables[stem] = f"{stem}.csv"


def _split(jobs: list) -> tuple[list, list]:
    """Two shares of about equal drawing cost (greedy, the costliest first)."""
    shares: tuple[list, list] = ([], [])
    cost = [0.0, 0.0]
    for job in sorted(jobs, key=lambda j: -COST.get(j[0], 1.0)):
        k = 0 if cost[0] <= cost[1] else 1
        shares[k].append(job)
        cost[k] += COST.get(job[0], 1.0)
    return shares


def _can_fork() -> bool:
    return "fork" in multiprocessing.get_all_start_methods()


def _fork_drawing(jobs: list, out: Path):
    proc = multiprocessing.get_context("fork").Process(
        target=_draw_and_exit, args=(jobs, out), daemon=True
    )
    proc.start()
    return proc


def _join(proc, jobs: list, out: Path) -> None:
    if proc is not None:
        proc.join()
        if proc.exitcode != 0:  # never trust a failed child's files
            _draw(jobs, out)


def _draw(jobs: list, out: Path) -> None:
    for stem, build in jobs:
        build().savefig(out / f"{stem}.png", dpi=DPI)


def _draw_and_exit(jobs: list, out: Path) -> None:  # pragma: no cover - runs in the child
    try:
        _draw(jobs, out)
    except BaseException:
        os._exit(1)
    os._exit(0)  # no atexit handlers, no flushing of the parent's inherited buffers


def input_figures(
    out: Path, *, recs, d11: pd.DataFrame, band, synthetic: bool, behind: bool = False
) -> Outputs:
    """Figs. 10 and 11 and their CSVs: the figures of the records alone, drawn first.

    They need no simulation, so :func:`quakedrive.studies.paper.run_paper` draws them while
    the kernel may still be compiling (this process would wait anyway), or, with ``behind``
    (a warm cache: nothing to wait for), in a forked child while the simulations run here
    (:meth:`Outputs.draw_behind`); :func:`write_figures` then adds the others and waits for
    that child.
    """
    o = Outputs(Path(out))
    _input_figures(o, recs, d11, band, " (synthetic)" if synthetic else "")
    if behind:
        o.draw_behind()
    else:
        o.draw()
    return o


def write_figures(
    out: Path,
    *,
    recs,
    cases: pd.DataFrame,
    veh: dict,
    fig12: dict,
    d11: pd.DataFrame,
    band,
    speeds,
    synthetic: bool,
    step: Callable[[str], None],
    workers: int = 1,
    lane: dict | None = None,
    drawn: Outputs | None = None,
) -> Outputs:
    """Every figure and its CSV.

    Parameters
    ----------
    recs : list of StudyRecord
        The records, prepared.
    cases : DataFrame
        The batch rows of every record.
    veh : dict
        Figs. 4 and 9 (:func:`quakedrive.studies.paper.vehicle_curves`).
    fig12 : dict
        Fig. 12 histories (:func:`quakedrive.studies.paper.fig12_histories`).
    d11 : DataFrame
        Fig. 11 spectra.
    band, speeds
        Band-pass corners [Hz] and speeds [km/h] of the study (the first is the reference).
    synthetic : bool
        Every record is synthetic (captions say so).
    step : callable
        Called with a description for each index figure, once all are drawn.
    workers : int
        2: draw about half of the figures in a forked child process (see the module).
    lane : dict, optional
        With a driver (:func:`quakedrive.studies.paper.driver_cases`): the lane-departure
        figure ``lane_departure`` and the driver's cases ``cases_driver.csv``.
    drawn : Outputs, optional
        Figs. 10 and 11 already drawn (:func:`input_figures`); else they are drawn here.

    Returns
    -------
    Outputs
        Every figure's caption by stem, in the order of the figures' numbers.
    """
    from quakedrive.plots.paper import INDEX_FIGURES

    o = drawn if drawn is not None else input_figures(out, recs=recs, d11=d11, band=band,
                                                      synthetic=synthetic)  # fmt: skip
    label = " (synthetic)" if synthetic else ""
    _vehicle_figures(o, veh, float(speeds[0]))
    _fig12(o, fig12, float(speeds[0]), label)
    if "cases" not in o.tables:  # not queued before (case_figures)
        _case_figures(o, cases, speeds, label)
    if lane is not None:
        _lane_figure(o, lane, speeds, label)
    o.draw(workers)
    o.figures = dict(sorted(o.figures.items()))  # fig04, fig09, fig10, ...: stems sort as numbers
    for stem in INDEX_FIGURES:
        step(f"figure {stem}")
    return o


def _vehicle_figures(o: Outputs, veh: dict, ref_speed: float) -> None:
    """Figs. 4 and 9: the vehicle alone."""
    from quakedrive.plots import vehicle as vplots
    from quakedrive.studies.paper import HARMONIC_AMPLITUDE

    table, save = o.table, o.save
    f4, mag, fpk = veh["f4"], veh["mag"], veh["fpk"]
    fig9, closed, lin = veh["fig9"], veh["closed"], veh["lin"]
    table(pd.DataFrame({"frequency_hz": f4, "magnitude": mag}), "fig04_transfer")
    save(
        lambda: vplots.fig4_transfer(f4, mag, fpk),
        "fig04_transfer",
        f"Fig. 4: transfer function |z2/z_in| of the vertical model (eq. 7); peak {fpk:.2f} Hz.",
    )
    f9 = fig9.copy()
    f9["bicycle_low_frequency_ratio"] = closed
    table(f9, "fig09_harmonic")
    save(
        lambda: vplots.fig9_harmonic(
            fig9["frequency_hz"], fig9["amplitude_ratio"], fig9["phase_delay_deg"], lin
        ),
        "fig09_harmonic",
        f"Fig. 9: amplitude ratio and phase delay of the absolute transverse acceleration "
        f"under harmonic transverse ground acceleration ({HARMONIC_AMPLITUDE:g} cm/s2, "
        f"{ref_speed:g} km/h); grey: linear bicycle model, low-frequency limit {closed:.3f}.",
    )


def _input_figures(o: Outputs, recs, d11, band, label) -> None:
    """Figs. 10 and 11: the inputs."""
    from quakedrive.plots import paper as plots
    from quakedrive.studies.paper import FIG11_PGA

    table, save = o.table, o.save
    rows10 = [
        pd.DataFrame(
            {
                "record": r.name,
                "time_s": np.arange(len(r.motion.y)) * r.motion.dt,
                "acc_transverse_cm_s2": np.asarray(r.motion.y),
            }
        )
        for r in recs
    ]
    table(pd.concat(rows10, ignore_index=True), "fig10_inputs")
    save(
        lambda: plots.fig10_inputs(rows10),
        "fig10_inputs",
        f"Fig. 10: transverse ground acceleration as recorded, band-passed "
        f"{band[0]:g}-{band[1]:g} Hz{label}.",
    )
    table(d11, "fig11_spectra")
    save(
        lambda: plots.fig11_spectra(d11),
        "fig11_spectra",
        f"Fig. 11: 5 %-damped absolute acceleration response spectra of the transverse "
        f"components scaled to PGA = {FIG11_PGA:g} cm/s2, against frequency 1/T{label}.",
    )


def _fig12(o: Outputs, fig12: dict, ref_speed: float, label) -> None:
    """Fig. 12: the histories at the reference speed."""
    from quakedrive.plots import vehicle as vplots

    rows12, hist12 = fig12["rows"], fig12["hist"]
    o.table(pd.concat(rows12, ignore_index=True), "fig12_response")
    o.save(
        lambda: vplots.fig12_response(hist12),
        "fig12_response",
        f"Fig. 12: relative lateral velocity, yaw rate and relative lateral displacement at "
        f"{ref_speed:g} km/h, each record at its Fig. 12 PGA{label}.",
    )


def _case_figures(o: Outputs, cases, speeds, label) -> None:
    """Figs. 13-17 and ``cases.csv``: the batch rows against the intensity indices."""
    from quakedrive.plots import paper as plots

    table, save = o.table, o.save
    ref_speed = float(speeds[0])
    table(cases.drop(columns=["lateral_displacement_envelope_m"], errors="ignore"), "cases")
    for stem, spec in plots.INDEX_FIGURES.items():
        cols = ["record", "speed_kmh"]
        cols += list(dict.fromkeys(c for pair in spec["pairs"] for c in pair))
        d = cases if spec["all_speeds"] else cases[cases["speed_kmh"] == ref_speed]
        table(d[cols], stem)
        sp = speeds if spec["all_speeds"] else (ref_speed,)
        save(
            lambda d=d, spec=spec, sp=sp: plots.fig_vs_index(d, spec, sp),
            stem,
            spec["caption"].format(speed=ref_speed) + label + ".",
        )


def case_figures(o: Outputs, *, cases: pd.DataFrame, speeds, synthetic: bool) -> None:
    """Queue Figs. 13-17 (the batch rows alone) into ``o`` and draw them behind
    (:meth:`Outputs.draw_behind`): :func:`quakedrive.studies.paper.run_paper` calls it right
    after the batches, so that they are drawn on the other core while Figs. 4, 9 and 12 are
    computed; :func:`write_figures` then adds the others and waits."""
    _case_figures(o, cases, speeds, " (synthetic)" if synthetic else "")
    o.draw_behind()


def _lane_figure(o: Outputs, lane: dict, speeds, label) -> None:
    """The driver run: lane departure against JMA intensity, open loop beside the driver."""
    from quakedrive.plots.paper import fig_lane_departure

    table = lane["table"]
    o.table(lane["cases"].drop(columns=["lateral_displacement_envelope_m"], errors="ignore"),
            "cases_driver")  # fmt: skip
    o.table(table, "lane_departure")
    sp = ", ".join(f"{float(s):g}" for s in speeds)
    o.save(
        lambda: fig_lane_departure(table, f"driver {lane['driver']} against the open loop"),
        "lane_departure",
        f"Lane departure against JMA instrumental intensity, per record: (a) share of the "
        f"cases ({sp} km/h) whose body left the lane, (b) largest excursion beyond the lane "
        f"edge [m]; solid: driver {lane['driver']}, dashed: the open loop{label}.",
    )
