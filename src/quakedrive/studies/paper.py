"""The paper's study end to end: Maruyama & Yamazaki (2002), Figs. 4 and 9-17, and its claims.

:func:`run_paper` takes five records (the embedded synthetic suite by default, or a records
manifest), applies each as the paper did -- band-pass 0.2-10 Hz, strong horizontal component
transverse to the road, all three components scaled by one factor so that the transverse PGA hits
each target level -- and runs the vehicle model over every (PGA level, speed) pair in one compiled
batch per record.  It writes every figure (PNG), the data behind it (CSV), ``summary.json`` and a
self-contained ``report.html``, and checks each of the paper's findings
(:mod:`quakedrive.studies.claims`) with the numbers that decide it.  A finding that does not hold
is reported as not holding.

:func:`run_paper` is a chain of named steps, each a function of this module:
:func:`load_records` -> :func:`prepare_records` -> :func:`input_spectra` ->
:func:`quakedrive.studies.figures.input_figures` -> :func:`simulate_cases` ->
:func:`fig12_histories` -> :func:`vehicle_curves` -> claims ->
:func:`quakedrive.studies.figures.write_figures` -> :func:`build_summary` -> :func:`write_summary`.
On a cold numba cache the kernel compiles in a child process meanwhile
(:func:`kernel_compiled_ahead`) until the first batch.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from quakedrive import progress as _progress
from quakedrive.errors import ParameterError
from quakedrive.indices import log_dispersion  # noqa: F401 - re-exported
from quakedrive.lists import number_list
from quakedrive.resources import usable_cores
from quakedrive.studies.claims import (  # noqa: F401 - re-exported: the study's statistics
    RESPONSES,
    ROLES,
    drift_line,
    evaluate_claims,
    im_ranking,
    linear_fit,
    role_of,
    slope_through_origin,
)

DEFAULT_PGA_LEVELS = tuple(float(x) for x in np.linspace(100.0, 1000.0, 10))  #: [cm/s2]
DEFAULT_SPEEDS = (100.0, 120.0)  #: [km/h]
DEFAULT_BAND = (0.2, 10.0)  #: [Hz], the paper's input filter
#: Fig. 9 frequencies [Hz] (0.1-5 Hz, log-spaced)
DEFAULT_HARMONIC_FREQS = tuple(float(x) for x in np.round(np.geomspace(0.1, 5.0, 12), 4))
HARMONIC_AMPLITUDE = 20.0  #: [cm/s2], small: the linear regime of Fig. 9
FIG11_PGA = 300.0  #: [cm/s2], the paper's Fig. 11 scaling
FIG11_PERIODS = tuple(float(x) for x in np.geomspace(0.05, 5.0, 80))  #: [s]
DAMPING = 0.05  #: Fig. 11


@dataclass
class StudyRecord:
    """One record as the study uses it."""

    name: str
    gm: Any  # GroundMotion
    files: list[str]
    transverse: str | None = "NS"
    azimuth: float | None = None
    fig12_pga: float = 800.0
    synthetic: bool = False
    motion: Any = None  # RoadMotion at scale 1 (band-passed, unscaled)
    extra: dict = field(default_factory=dict)

    @property
    def role(self) -> str | None:
        return role_of(self.name)


def _positive_list(name: str, values: Sequence[float]) -> tuple[float, ...]:
    """Distinct finite numbers > 0 (:func:`quakedrive.lists.number_list`)."""
    return number_list(values, name, positive=True, distinct=True)


def load_records(
    records: Any = None, seed: int | None = None, duration_scale: float = 1.0
) -> list[StudyRecord]:
    """The study's records: the synthetic suite (``None``), a manifest path, or RecordEntries."""
    from quakedrive.manifest import RecordEntry, load_manifest
    from quakedrive.synthetic import DEFAULT_SEED, synthetic_suite

    if records is None:
        suite = synthetic_suite(
            seed=DEFAULT_SEED if seed is None else seed, duration_scale=duration_scale
        )
        return [
            StudyRecord(
                name=name,
                gm=gm,
                files=list(gm.sources),
                transverse=opts["transverse"],
                fig12_pga=opts["fig12_pga"],
                synthetic=True,
                extra={"model": gm.metadata["model"], "seed": gm.metadata["seed"]},
            )
            for name, gm, opts in suite
        ]
    if isinstance(records, (str, Path)):
        records = load_manifest(records)
    out = []
    for e in records:
        if not isinstance(e, RecordEntry):
            raise ParameterError("records", f"expected a manifest path or RecordEntry, got {e!r}")
        gm = e.read()
        out.append(
            StudyRecord(
                name=e.name,
                gm=gm,
                files=[str(f) for f in e.files],
                transverse=e.transverse,
                azimuth=e.azimuth,
                fig12_pga=e.fig12_pga,
                synthetic=bool(gm.metadata.get("synthetic", False)),
            )
        )
    return out


# -- the steps -------------------------------------------------------------------------------
def prepare_records(recs: list[StudyRecord], band, step: Callable[[str], None], deck=None) -> None:
    """Step 1: each record's motion as applied at scale 1 (band-passed, rotated, not scaled);
    with a ``deck`` (:class:`quakedrive.deck.Deck`), the deck's motion on that ground motion
    (PGA levels then refer to the ground: ``RoadMotion.ground_pga_transverse_cm_s2``)."""
    from quakedrive import simulation as sim
    from quakedrive.deck import apply_deck

    for r in recs:
        r.motion = sim.prepare(
            r.gm, pga=None, transverse=r.transverse, azimuth=r.azimuth, band=band, name=r.name
        )
        r.motion = apply_deck(r.motion, deck)  # the ground motion itself without a deck
        r.extra["si_cm_s"] = r.motion.measures()["si_cm_s"]
        step(f"prepared {r.name}")


def simulate_cases(
    recs: list[StudyRecord], levels, speeds, vehicle, sim_options: dict, step
) -> pd.DataFrame:
    """Step 3: one batch per record, every PGA level x speed; one row per case."""
    from quakedrive import simulation as sim
    from quakedrive.indices import scale_measure

    frames = []
    for r in recs:
        pga1 = float(r.motion.ground_pga_transverse_cm_s2)  # = the motion's PGA on the ground
        scales = [lv / pga1 for lv in levels]
        df = sim.simulate_batch(
            r.motion, scales=scales, speeds_kmh=list(speeds), vehicle=vehicle, **sim_options
        )
        df = df.copy()
        df.insert(0, "record", r.name)
        df.insert(1, "pga_level_cm_s2", _level_of(df["scale"].to_numpy(), scales, levels))
        df["si_cm_s"] = [scale_measure("si_cm_s", r.extra["si_cm_s"], f) for f in df["scale"]]
        frames.append(df)
        step(f"simulated {r.name} ({len(df)} cases)")
    return pd.concat(frames, ignore_index=True)


def fig12_histories(recs: list[StudyRecord], vehicle, ref_speed: float, sim_options, step) -> dict:
    """Step 4: Fig. 12 time histories, each record at its Fig. 12 PGA and the reference speed.

    Returns ``{"info": {record: drift fit and end values}, "hist": {label: arrays},
    "rows": [DataFrame per record]}``.
    """
    from quakedrive import simulation as sim

    out: dict = {"info": {}, "hist": {}, "rows": []}
    for r in recs:
        f = r.fig12_pga / float(r.motion.ground_pga_transverse_cm_s2)
        res = sim.simulate(r.motion.scaled(f), vehicle=vehicle, speed_kmh=ref_speed, **sim_options)
        t = np.asarray(res.t, dtype=float)
        v, yaw, Y = (np.asarray(getattr(res, k), dtype=float) for k in ("v", "r", "Y"))
        psi = np.asarray(res.psi, dtype=float)
        summ = res.summary()
        t95 = float(summ.get("t_strong_motion_end_s", t[-1] * 0.75))
        info = drift_line(t, Y, t95)
        info.update(
            pga_cm_s2=r.fig12_pga,
            status=summ.get("status"),
            final_yaw_angle_rad=float(psi[-1]),
            expected_drift_slope_m_s=float(ref_speed / 3.6 * math.sin(psi[-1])),
            max_lateral_displacement_m=float(np.max(np.abs(Y))),
        )
        out["info"][r.name] = info
        out["hist"][f"{r.name} ({r.fig12_pga:g} cm/s$^2$)"] = {"t": t, "v": v, "r": yaw, "Y": Y}
        out["rows"].append(
            pd.DataFrame(
                {
                    "record": r.name,
                    "time_s": t,
                    "lateral_velocity_m_s": v,
                    "yaw_rate_rad_s": yaw,
                    "lateral_displacement_m": Y,
                    "yaw_angle_rad": psi,
                }
            )
        )
        step(f"Fig. 12 {r.name}")
    return out


def vehicle_curves(vehicle, ref_speed: float, harmonic_freqs, step) -> dict:
    """Step 5: Fig. 4 (vertical transfer function) and Fig. 9 (harmonic response) with the
    linear bicycle model beside it."""
    from quakedrive import analysis

    f4 = np.geomspace(0.1, 30.0, 400)
    mag = np.abs(analysis.vertical_transfer(vehicle, f4))
    fpk = float(analysis.peak_frequency(vehicle))
    step("Fig. 4")
    fig9 = analysis.harmonic_response(
        vehicle,
        ref_speed,
        harmonic_freqs,
        amplitude_cm_s2=HARMONIC_AMPLITUDE,
        progress=lambda *_: step("Fig. 9 harmonic"),
    )
    closed = float(analysis.bicycle_low_frequency_ratio(vehicle, ref_speed))
    fl = np.geomspace(min(harmonic_freqs), max(harmonic_freqs), 200)
    lin = analysis.bicycle_frequency_response(vehicle, ref_speed, fl)
    lin = {
        "frequency_hz": fl,
        "amplitude_ratio": np.abs(lin),
        "phase_delay_deg": analysis.phase_delay_deg(lin),
    }
    return {"f4": f4, "mag": mag, "fpk": fpk, "fig9": fig9, "closed": closed, "lin": lin}


def input_spectra(recs: list[StudyRecord]) -> pd.DataFrame:
    """Step 2: Fig. 11 spectra of the transverse components scaled to :data:`FIG11_PGA`."""
    from quakedrive import spectra

    per = np.asarray(FIG11_PERIODS)
    rows = []
    for r in recs:
        y = np.asarray(r.motion.y) * (FIG11_PGA / float(r.motion.ground_pga_transverse_cm_s2))
        sp = spectra.response_spectrum(y, r.motion.dt, per, DAMPING)
        rows.append(
            pd.DataFrame(
                {
                    "record": r.name,
                    "period_s": per,
                    "frequency_hz": 1.0 / per,
                    "sa_cm_s2": np.asarray(sp.sa_cm_s2),
                }
            )
        )
    return pd.concat(rows, ignore_index=True)


#: What the child of :func:`kernel_compiled_ahead` runs: a tiny batch through the public
#: entry point (8 cases: the lane kernel whatever is compiled), so that it compiles exactly
#: what the study's own first batch would; ``{vehicle}`` a vehicle of the study's tyre form
#: (compact: E = 0, the flat form; sedan: E != 0, the general one, lanes.block_kernel).
_WARMUP_TEMPLATE = """
import numpy as np
from quakedrive.motion import RoadMotion
from quakedrive.simulation import simulate_batch
a = np.zeros(64)
a[8] = 1.0
m = RoadMotion(0.01, a, a, a)
simulate_batch(m, scales=[1.0] * 8, speeds_kmh=[100.0] * 8, vehicle="{vehicle}")
"""
#: the child's code for the default study (the compact car)
_KERNEL_WARMUP = _WARMUP_TEMPLATE.format(vehicle="compact")


def kernel_compiled_ahead(vehicle: Any = "compact"):
    """On a cold numba cache, compile the kernel in a child process while the study prepares
    its records (:class:`quakedrive.numba_cache.CompileAhead`); on a warm cache, nothing.

    The study runs every case on the lane kernel (its batches, and its single histories too
    while the scalar kernel is not compiled: :func:`quakedrive.simulation._on_lanes`), so
    the lane kernel is all it compiles.  That compilation is most of a cold run and runs on
    one core; the records, filters and spectra (with their own compilation) take the other.
    The compiled variant depends on the vehicle only through its tyre's curvature factor
    (E = 0: the flat form), not on the record, so the child's tiny case with a vehicle of the
    same form compiles what the study calls; anything else is compiled on first use.  A
    ``vehicle`` that does not resolve starts nothing (the study reports it).
    """
    from quakedrive import lanes
    from quakedrive.numba_cache import CompileAhead, is_cached
    from quakedrive.vehicle import get_vehicle

    try:
        flat = lanes.flat_tyre(get_vehicle(vehicle).tyre.e_lat)
    except Exception:  # noqa: BLE001 - the study's own check reports a bad vehicle
        return CompileAhead(None)
    if is_cached(lanes.block_kernel(False, flat)):
        return CompileAhead(None)
    return CompileAhead(_KERNEL_WARMUP if flat else _WARMUP_TEMPLATE.format(vehicle="sedan"))


def _figure_workers() -> int:
    """2 (half of the figures drawn in a forked child) when this process may use 2 cores."""
    return 2 if usable_cores() >= 2 else 1


@dataclass
class _Run:
    """Progress and timings of one study."""

    total: int
    progress: Callable[[int, int, str], None] | None
    done: int = 0
    timings: dict[str, float] = field(default_factory=dict)

    def step(self, description: str) -> None:
        self.done += 1
        if self.progress:
            self.progress(self.done, self.total, description)

    @contextmanager
    def timed(self, key: str):
        t0 = time.perf_counter()
        yield
        self.timings[key] = time.perf_counter() - t0


# -- the study -------------------------------------------------------------------------------
def run_paper(
    records: Any = None,
    out_dir: str | Path = "paper-out",
    pga_levels: Sequence[float] = DEFAULT_PGA_LEVELS,
    speeds: Sequence[float] = DEFAULT_SPEEDS,
    progress: Callable[[int, int, str], None] | None = None,
    *,
    vehicle: Any = "compact",
    seed: int | None = None,
    duration_scale: float = 1.0,
    band: tuple[float, float] = DEFAULT_BAND,
    harmonic_freqs: Sequence[float] = DEFAULT_HARMONIC_FREQS,
    report: bool = True,
    sim_options: dict | None = None,
    deck: Any = None,
    driver: Any = None,
) -> dict:
    """Reproduce the paper: Figs. 4 and 9-17, their data, ``summary.json`` and ``report.html``.

    Parameters
    ----------
    records : None, str, Path or list of RecordEntry
        None: the embedded synthetic suite (:func:`quakedrive.synthetic.synthetic_suite`; every
        output is then labelled ``"synthetic": true``).  A path: a records manifest
        (:func:`quakedrive.manifest.load_manifest`).
    out_dir : str or Path
        Output folder (created).
    pga_levels : sequence of float
        Transverse PGA levels [cm/s2] (default 100, 200, ..., 1000).
    speeds : sequence of float
        Running speeds [km/h] (default 100, 120).  The first is the reference speed of
        Figs. 12, 15-17 and of the index ranking.
    progress : callable, optional
        ``progress(done, total, description)`` after each step (the CLI draws a bar with it).
    vehicle : str, dict or Vehicle
        Vehicle (default the paper's compact car, Table I).
    seed : int, optional
        Seed of the synthetic suite (default :data:`quakedrive.synthetic.DEFAULT_SEED`).
    duration_scale : float
        Shortens the synthetic motions (tests); ignored for real records.
    band : (float, float)
        Band-pass corners [Hz] (the paper: 0.2-10 Hz).
    harmonic_freqs : sequence of float
        Fig. 9 frequencies [Hz].
    report : bool
        Write ``report.html``.
    sim_options : dict, optional
        Passed to :func:`quakedrive.simulation.simulate_batch` / ``simulate``.
    deck : Deck, optional
        Run the study on a viaduct (:mod:`quakedrive.deck`, docs/viaduct.md): the vehicle is
        driven by the deck's motion; PGA levels are those of the ground motion; Fig. 11 and the
        intensity indices are the deck motion's.  The paper's claims are about the ground.
    driver : str, Path or DriverParams, optional
        ``None``/``"none"`` (the default): the paper's open loop, nothing else is run.  A
        driver (a preset, a driver TOML; :func:`quakedrive.driver.get_driver`): the study's
        cases are run again with this driver in the loop, and a figure of the lane departure
        against JMA intensity per record, open loop beside the driver
        (:mod:`quakedrive.studies.lane`), is added, with its data in ``summary.json``
        (``lane_departure``).  The paper's figures and claims stay those of the open loop.

    Returns
    -------
    dict
        The summary (also written to ``out_dir/summary.json``).
    """
    levels = _positive_list("pga_levels", pga_levels)
    speeds = _positive_list("speeds", speeds)
    harmonic_freqs = _positive_list("harmonic_freqs", harmonic_freqs)
    drv = _get_driver(driver)  # before the output folder is made
    out, sim_options = _check_run(duration_scale, out_dir), dict(sim_options or {})
    t_all, ref = time.perf_counter(), speeds[0]
    workers = _figure_workers()
    with kernel_compiled_ahead(vehicle) as ahead:  # first: a cold kernel is the longest task
        from quakedrive.plots.paper import INDEX_FIGURES  # matplotlib
        from quakedrive.studies.figures import case_figures, input_figures, write_figures

        recs = load_records(records, seed=seed, duration_scale=duration_scale)
        n = (3 + (drv is not None)) * len(recs) + len(harmonic_freqs) + 2 + len(INDEX_FIGURES)
        run = _Run(n, _progress.callback(progress))
        with run.timed("prepare_s"):
            prepare_records(recs, band, run.step, deck)
        with run.timed("fig11_s"):
            d11 = input_spectra(recs)
        synthetic = all(r.synthetic for r in recs)
        with run.timed("input_figures_s"):  # while a cold kernel compiles, else behind
            drawn = input_figures(out, recs=recs, d11=d11, band=band, synthetic=synthetic,
                                  behind=workers > 1 and not ahead.started)  # fmt: skip
        with run.timed("compile_wait_s"):
            ahead.wait()
    with run.timed("batches_s"):
        cases = simulate_cases(recs, levels, speeds, vehicle, sim_options, run.step)
    if workers > 1:  # Figs. 13-17 drawn on the other core while Figs. 4, 9, 12 run
        case_figures(drawn, cases=cases, speeds=speeds, synthetic=synthetic)
    lane = None
    if drv is not None:
        with run.timed("driver_batches_s"):
            lane = driver_cases(recs, cases, levels, speeds, vehicle, sim_options, drv, run.step)
    with run.timed("fig12_s"):
        fig12 = fig12_histories(recs, vehicle, ref, sim_options, run.step)
    with run.timed("fig4_fig9_s"):
        veh = vehicle_curves(vehicle, ref, harmonic_freqs, run.step)
    ranking = im_ranking(cases, ref)
    claims = _claims(recs, cases, speeds, ranking, veh, fig12, d11)
    with run.timed("figures_s"):
        figs = write_figures(
            out, recs=recs, cases=cases, veh=veh, fig12=fig12, d11=d11, band=band,
            speeds=speeds, synthetic=synthetic, step=run.step, lane=lane, drawn=drawn,
            workers=workers,
        )  # fmt: skip
    run.step("done")
    run.timings["total_s"] = time.perf_counter() - t_all
    settings = dict(levels=levels, speeds=speeds, vehicle=vehicle, band=band,
                    harmonic_freqs=harmonic_freqs, duration_scale=duration_scale,
                    sim_options=sim_options)  # fmt: skip
    if deck is not None:
        settings["deck"] = deck.to_dict()
    summary = build_summary(recs, settings, cases, veh, fig12, ranking, claims, figs, run.timings)
    if lane is not None:
        summary["settings"]["driver"] = drv.name
        summary["lane_departure"] = lane_summary(lane)
    return write_summary(summary, out, report)


def _get_driver(driver):
    """The study's driver: None (the open loop) or a DriverParams (:func:`get_driver`)."""
    from quakedrive.driver import get_driver

    return get_driver("none" if driver is None else driver)


def driver_cases(recs, cases, levels, speeds, vehicle, sim_options, drv, step) -> dict:
    """Step 2b (with a driver): the cases again with ``drv`` in the loop, and the lane
    departure table of the open loop beside the driver
    (:func:`quakedrive.studies.lane.lane_departure_by_intensity`).

    Returns ``{"driver": name, "cases": the driver's rows, "table": the lane table}``.
    """
    from quakedrive.studies.lane import lane_departure_by_intensity

    dcases = simulate_cases(recs, levels, speeds, vehicle, {**sim_options, "driver": drv}, step)
    both = pd.concat(
        [cases.assign(driver="none"), dcases.assign(driver=drv.name)], ignore_index=True
    )
    return {"driver": drv.name, "cases": dcases, "table": lane_departure_by_intensity(both)}


def lane_summary(lane: dict) -> dict:
    """``summary.json``'s ``lane_departure``: the driver, the lane, and per record and driver
    the share of departures and the largest excursion against JMA intensity."""
    from quakedrive.criteria import LANE_WIDTH_M
    from quakedrive.studies.lane import lane_departure_summary

    dc = lane["cases"]
    return {
        "driver": lane["driver"],
        "lane_width_m": LANE_WIDTH_M,
        "speeds_kmh": sorted(float(s) for s in pd.unique(dc["speed_kmh"])),
        "driver_cases": {
            "n": int(len(dc)),
            "status_counts": {str(k): int(v) for k, v in dc["status"].value_counts().items()},
        },
        "records": lane_departure_summary(lane["table"]),
    }


def _claims(recs, cases, speeds, ranking, veh, fig12, d11) -> list[dict]:
    """:func:`quakedrive.studies.claims.evaluate_claims` on the study's results."""
    return evaluate_claims(
        cases=cases,
        roles={r.name: r.role for r in recs},
        speeds=speeds,
        ranking=ranking,
        fig4={"peak_frequency_hz": veh["fpk"]},
        fig9=veh["fig9"],
        fig9_closed_form=veh["closed"],
        fig12=fig12["info"],
        fig11=d11,
    )


def _check_run(duration_scale: float, out_dir) -> Path:
    """Validate ``duration_scale``; create the output folder."""
    if not (np.isfinite(duration_scale) and duration_scale > 0):
        raise ParameterError("duration_scale", f"must be > 0, got {duration_scale!r}")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ParameterError("out_dir", f"cannot create {out}: {err.strerror}") from None
    return out


def build_summary(recs, settings, cases, veh, fig12, ranking, claims, figs, timings) -> dict:
    """The study's ``summary.json`` (docs/paper.md): settings, records with their measures and
    processing log, case counts, Figs. 4, 9, 12, the index ranking and the claims."""
    synthetic = all(r.synthetic for r in recs)
    vehicle, band = settings["vehicle"], settings["band"]
    fig9, closed, out = veh["fig9"], veh["closed"], figs.out
    return {
        "synthetic": synthetic,
        "settings": {
            "pga_levels_cm_s2": list(settings["levels"]),
            "speeds_kmh": list(settings["speeds"]),
            "reference_speed_kmh": settings["speeds"][0],
            "vehicle": vehicle
            if isinstance(vehicle, str)
            else str(getattr(vehicle, "name", "custom")),
            "band_hz": list(band),
            "harmonic_freqs_hz": list(settings["harmonic_freqs"]),
            "harmonic_amplitude_cm_s2": HARMONIC_AMPLITUDE,
            "fig11_pga_cm_s2": FIG11_PGA,
            "fig11_damping": DAMPING,
            "seed": recs[0].extra.get("seed") if synthetic else None,
            "duration_scale": settings["duration_scale"] if synthetic else None,
            "sim_options": settings["sim_options"],
            **({"deck": settings["deck"]} if "deck" in settings else {}),
            "im_fit": "ln R on ln IM (PGA, PGV, SI) or on I (JMA); sigma = sqrt(SSR/(n-2))",
            "records_measures": "as applied at scale 1: band-passed, rotated, not scaled; per "
            "level in cases.csv",
        },
        "records": [_record_summary(r) for r in recs],
        "cases": {
            "n": int(len(cases)),
            "status_counts": {str(k): int(v) for k, v in cases["status"].value_counts().items()},
        },
        "fig4": {"peak_frequency_hz": veh["fpk"]},
        "fig9": {
            "closed_form_low_frequency_ratio": closed,
            "frequency_hz": fig9["frequency_hz"].tolist(),
            "amplitude_ratio": fig9["amplitude_ratio"].tolist(),
            "phase_delay_deg": fig9["phase_delay_deg"].tolist(),
        },
        "fig12": fig12["info"],
        "im_ranking": ranking,
        "claims": claims,
        "claims_hold": int(sum(c["holds"] is True for c in claims)),
        "claims_fail": int(sum(c["holds"] is False for c in claims)),
        "outputs": {
            "out_dir": str(out),
            "figures": {f"{k}.png": v for k, v in figs.figures.items()},
            "tables": sorted(f"{k}.csv" for k in figs.tables),
        },
        "timings_s": timings,
    }


def _record_summary(r: StudyRecord) -> dict:
    """One record in ``summary.json``: files, role, its measures at scale 1, processing log."""
    m = r.motion
    return {
        "name": r.name,
        "files": r.files,
        "synthetic": r.synthetic,
        "role": r.role,
        "transverse": r.transverse,
        "azimuth_deg": float(m.azimuth_deg),
        "dt_s": float(m.dt),
        "duration_s": float((len(m.y) - 1) * m.dt),
        "fig12_pga_cm_s2": r.fig12_pga,
        "pga_transverse_cm_s2": float(m.pga_transverse_cm_s2),
        "pgv_transverse_cm_s": float(m.pgv_transverse_cm_s),
        "jma_intensity": float(m.jma_intensity),
        "si_cm_s": r.extra["si_cm_s"],
        **({"model": r.extra["model"]} if "model" in r.extra else {}),
        "processing": list(m.processing),
    }


def write_summary(summary: dict, out: Path, report: bool) -> dict:
    """Write ``summary.json`` (JSON types, NaN -> null) and, if ``report``, ``report.html``."""
    from quakedrive.jsonable import to_jsonable

    summary = to_jsonable(summary)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    if report:
        from quakedrive.studies.report import write_report

        summary["outputs"]["report"] = str(write_report(summary, out))
        (out / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    return summary


def _level_of(scale: np.ndarray, scales: Sequence[float], levels: Sequence[float]) -> np.ndarray:
    """PGA level [cm/s2] of each case, from its scale factor."""
    s = np.asarray(scales)
    idx = np.abs(scale[:, None] - s[None, :]).argmin(axis=1)
    return np.asarray(levels)[idx]
