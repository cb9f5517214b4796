"""Vehicle commands: ``transfer`` (Fig. 4), ``harmonic`` (Fig. 9) and ``run`` (one run, Fig. 12)."""

from __future__ import annotations

import errno
import json
import math
from pathlib import Path

import click
import numpy as np

from quakedrive.cli.common import (
    check_figure_path,
    emit_json,
    json_option,
    make_dir,
    parse_band,
    progress_bar,
    read_record,
    record_options,
)
from quakedrive.cli.deck_options import deck_option, read_deck
from quakedrive.errors import EnvironmentFailure, InputError, ParameterError
from quakedrive.io.plausibility import MAX_ACC_CM_S2

DEFAULT_FREQS = "0.1,0.2,0.3,0.5,0.7,1,1.5,2,3,5"
#: Frequency range [Hz] of ``harmonic``: each run lasts >= 10 s + 5 s and >= 100 samples per
#: cycle, so far outside it the input array grows without bound (1e-6 Hz: ~5e8 samples).
HARMONIC_FREQ_RANGE_HZ = (1e-3, 100.0)
#: Frequency range [Hz] of ``transfer``: the quarter-car model's terms grow as f^4, which
#: overflows a float near 1e77 Hz (``--fmax 1e300`` printed "overflow encountered in square").
TRANSFER_FREQ_RANGE_HZ = (1e-4, 1e4)
#: Most points of ``transfer --n`` (a plotted curve needs a few hundred).
MAX_TRANSFER_POINTS = 100_000


def _vehicle(spec: str):
    from quakedrive.vehicle import get_vehicle

    return get_vehicle(spec)


def _console():
    from rich.console import Console

    return Console()


def _positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise ParameterError(name, f"must be a finite number > 0, got {value}")
    return value


def _parse_freqs(text: str) -> np.ndarray:
    """``--freq`` (strict: :func:`quakedrive.lists.number_list`), each in the harmonic range."""
    from quakedrive.lists import number_list

    out = number_list(text, "--freq", positive=True, unit="Hz")
    lo, hi = HARMONIC_FREQ_RANGE_HZ
    for f in out:
        if not lo <= f <= hi:
            raise ParameterError("--freq", f"frequencies must be in [{lo:g}, {hi:g}] Hz, got {f:g}")
    return np.array(out)


#: errno values of a machine that cannot take the output (exit 5), not of a wrong path (exit 3)
ENVIRONMENT_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EIO, errno.EACCES, errno.EPERM}
)


def _write_failure(path: Path, err: OSError, what: str) -> Exception:
    """The error for a failed write: disk full, read-only, permission -> EnvironmentFailure."""
    if err.errno in ENVIRONMENT_ERRNOS:
        return EnvironmentFailure(f"{path}: cannot write {what}: {err.strerror or err}")
    return InputError(path, f"cannot write {what}: {err.strerror or err}")


def _save(fig, path: Path) -> None:
    try:
        fig.savefig(path, dpi=150)
    except OSError as err:
        raise _write_failure(path, err, "the figure") from None


# ------------------------------------------------------------------------------------------
@click.command(short_help="Vertical transfer function of the quarter car (Eq. 7, Fig. 4).")
@click.option("--vehicle", default="compact", show_default=True, help="Preset name or TOML file.")
@click.option("--fmin", type=float, default=0.1, show_default=True, help="Lowest frequency [Hz].")
@click.option("--fmax", type=float, default=20.0, show_default=True, help="Highest frequency [Hz].")
@click.option(
    "--n", "n_freq", type=int, default=200, show_default=True, help="Points (log-spaced)."
)
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path), help="Write Fig. 4 (PNG).")
@json_option
def transfer(vehicle, fmin, fmax, n_freq, plot, as_json):
    """Vertical transfer function z2/z_in of the quarter car (Eq. 7, the paper's Fig. 4).

    \b
    Prints the peak frequency; --json gives frequency_hz, magnitude, phase_deg and
    peak_frequency_hz.

    \b
    Example:
      quakedrive transfer --fmin 0.1 --fmax 20 --plot fig4.png
      quakedrive transfer --vehicle my_car.toml --json
    """
    from quakedrive.analysis import peak_frequency, vertical_transfer

    _positive("--fmin", fmin)
    _positive("--fmax", fmax)
    lo, hi = TRANSFER_FREQ_RANGE_HZ
    for name, value in (("--fmin", fmin), ("--fmax", fmax)):
        if not lo <= value <= hi:
            raise ParameterError(name, f"must be in [{lo:g}, {hi:g}] Hz, got {value:g}")
    if fmax <= fmin:
        raise ParameterError("--fmax", f"must be > --fmin ({fmin} Hz), got {fmax}")
    if n_freq < 2:
        raise ParameterError("--n", f"need at least 2 points, got {n_freq}")
    if n_freq > MAX_TRANSFER_POINTS:
        raise ParameterError("--n", f"at most {MAX_TRANSFER_POINTS} points, got {n_freq}")
    check_figure_path(plot, "--plot")
    car = _vehicle(vehicle)
    f = np.geomspace(fmin, fmax, n_freq)
    h = vertical_transfer(car, f)
    fpk = peak_frequency(car, fmin=fmin, fmax=fmax)
    hpk = abs(vertical_transfer(car, [fpk])[0])
    if plot is not None:
        from quakedrive.plots.vehicle import fig4_transfer

        _save(fig4_transfer(f, np.abs(h), fpk), plot)
    if as_json:
        emit_json(
            {
                "vehicle": car.name,
                "frequency_hz": f,
                "magnitude": np.abs(h),
                "phase_deg": np.degrees(np.angle(h)),
                "peak_frequency_hz": fpk,
                "peak_magnitude": hpk,
                "plot": str(plot) if plot else None,
            }
        )
        return
    con = _console()
    con.print(f"vehicle {car.name}: peak of |z2/z_in| = {hpk:.3f} at {fpk:.3f} Hz (Eq. 7)")
    if plot is not None:
        con.print(f"wrote {plot}")


# ------------------------------------------------------------------------------------------
@click.command()
@click.option("--freq", "freqs", default=DEFAULT_FREQS, show_default=True, help="Frequencies [Hz].")
@click.option(
    "--amplitude", type=float, default=50.0, show_default=True, help="Input amplitude [cm/s2]."
)
@click.option("--speed", type=float, default=100.0, show_default=True, help="Speed [km/h].")
@click.option("--vehicle", default="compact", show_default=True, help="Preset name or TOML file.")
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path), help="Write Fig. 9 (PNG).")
@json_option
def harmonic(freqs, amplitude, speed, vehicle, plot, as_json):
    """Response to harmonic transverse ground acceleration (the paper's Fig. 9).

    \b
    For each frequency the simulator runs a ramped-in sine of the given amplitude to its steady
    state; the amplitude ratio and the phase delay (positive = lag) of the absolute transverse
    acceleration a_TR (Eq. 21) against the input are fitted over whole cycles.  The linear
    bicycle model's closed form is printed alongside.

    \b
    Example:
      quakedrive harmonic --freq 0.1,0.2,0.5,1,2,5 --amplitude 50 --speed 100
      quakedrive harmonic --plot fig9.png --json
    """
    from quakedrive.analysis import (
        bicycle_frequency_response,
        bicycle_low_frequency_ratio,
        harmonic_response,
        phase_delay_deg,
    )

    f = _parse_freqs(freqs)
    _positive("--amplitude", amplitude)
    _positive("--speed", speed)
    check_figure_path(plot, "--plot")
    car = _vehicle(vehicle)
    with progress_bar("harmonic runs") as progress:
        df = harmonic_response(car, speed, f, amplitude, progress=progress)
    lin = bicycle_frequency_response(car, speed, f)
    low = bicycle_low_frequency_ratio(car, speed)
    if plot is not None:
        from quakedrive.plots.vehicle import fig9_harmonic

        fl = np.geomspace(min(f.min(), 0.05), max(f.max(), 10.0), 200)
        hl = bicycle_frequency_response(car, speed, fl)
        linear = {
            "frequency_hz": fl,
            "amplitude_ratio": np.abs(hl),
            "phase_delay_deg": phase_delay_deg(hl),
        }
        fig = fig9_harmonic(
            df["frequency_hz"],
            df["amplitude_ratio"],
            df["phase_delay_deg"],
            linear=linear,
            title=f"{car.name}, {speed:g} km/h, {amplitude:g} cm/s2",
        )
        _save(fig, plot)
    if as_json:
        emit_json(
            {
                "vehicle": car.name,
                "speed_kmh": speed,
                "amplitude_cm_s2": amplitude,
                "frequency_hz": df["frequency_hz"].to_numpy(),
                "amplitude_ratio": df["amplitude_ratio"].to_numpy(),
                "phase_delay_deg": df["phase_delay_deg"].to_numpy(),
                "linear_amplitude_ratio": np.abs(lin),
                "linear_phase_delay_deg": phase_delay_deg(lin),
                "linear_low_frequency_ratio": low,
                "plot": str(plot) if plot else None,
            }
        )
        return
    from rich.markup import escape
    from rich.table import Table

    table = Table(title=f"{car.name}, {speed:g} km/h, input {amplitude:g} cm/s2")
    cols = ("f [Hz]", "ratio [-]", "delay [deg]", "linear ratio [-]", "linear delay [deg]")
    for col in cols:
        table.add_column(escape(col), justify="right")
    lin_ph = phase_delay_deg(lin)
    for k, row in enumerate(df.itertuples()):
        table.add_row(
            f"{row.frequency_hz:g}",
            f"{row.amplitude_ratio:.4f}",
            f"{row.phase_delay_deg:.2f}",
            f"{abs(lin[k]):.4f}",
            f"{lin_ph[k]:.2f}",
        )
    con = _console()
    con.print(table)
    con.print(f"linear low-frequency limit: {low:.4f}")
    if plot is not None:
        con.print(f"wrote {plot}")


# ------------------------------------------------------------------------------------------
@click.command(short_help="One run of the vehicle model on a record (Fig. 12).")
@click.argument("files", nargs=-1, required=True, type=click.Path(path_type=Path))
@record_options
@click.option("--pga", type=float, default=None, help="Target transverse PGA [cm/s2].")
@click.option("--speed", type=float, default=100.0, show_default=True, help="Speed [km/h].")
@click.option(
    "--transverse",
    type=click.Choice(["NS", "EW"]),
    default=None,
    help="Horizontal component applied transversely (default NS).",
)
@click.option("--azimuth", type=float, default=None, help="Road azimuth [deg from north].")
@click.option(
    "--band", default="0.2,10", show_default=True, help="Band-pass LOW,HIGH [Hz] or 'none'."
)
@click.option("--vehicle", default="compact", show_default=True, help="Preset name or TOML file.")
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    help="Write history.csv, history.parquet, summary.json and fig12_response.png here.",
)
@click.option("--plot", type=click.Path(dir_okay=False, path_type=Path), help="Write Fig. 12.")
@click.option(
    "--driver",
    default="none",
    show_default=True,
    help="Steering driver: none (open loop), a preset (quakedrive drivers) or a TOML file.",
)
@click.option(
    "--warning",
    type=float,
    default=None,
    help="Early warning at this time [s from the record's start]; the driver brakes after "
    "their reaction time (needs --brake and --driver).",
)
@click.option("--brake", type=float, default=None, help="Deceleration demand [g] after --warning.")
@click.option(
    "--target-speed",
    type=float,
    default=0.0,
    show_default=True,
    help="Speed the driver brakes down to [km/h] (0: a stop).",
)
@deck_option
@json_option
def run(
    files,
    pga,
    speed,
    transverse,
    azimuth,
    band,
    vehicle,
    out,
    plot,
    driver,
    warning,
    brake,
    target_speed,
    deck,
    as_json,
    **reader,
):
    """One run of the vehicle model on a record (the paper's Fig. 12).

    \b
    The record is band-passed, rotated into road axes (--transverse or --azimuth), scaled so
    that its transverse PGA is --pga, and applied to the vehicle running at --speed.  Prints
    the summary (maxima of the relative lateral velocity, yaw rate, lateral displacement...).
    With --deck the vehicle runs on a viaduct: the scaled ground motion is filtered by the
    structure's modes and the deck's absolute acceleration drives the vehicle (docs/viaduct.md).
    With --driver a two-point steering driver keeps the lane after their reaction time
    (docs/driver.md); the summary gains t_driver_start_s, lane departure and peak steering.
    With --warning T --brake G the driver brakes at G from T + their reaction time (an
    earthquake early warning, docs/driver.md sec. 4): t_stop_s, distance_m, final_speed_kmh.

    \b
    Example:
      quakedrive run RSN1106_KOBE_KJM000.AT2 RSN1106_KOBE_KJM090.AT2 RSN1106_KOBE_KJM-UP.AT2 \\
          --pga 800 --speed 100 --transverse NS --out kobe-800
      quakedrive run SMN0020010061330.NS SMN0020010061330.EW SMN0020010061330.UD --json
      quakedrive run RSN1106_KOBE_KJM000.AT2 RSN1106_KOBE_KJM090.AT2 RSN1106_KOBE_KJM-UP.AT2 \\
          --pga 400 --deck transverse=1.5Hz:5%,vertical=3Hz:2%
      quakedrive run RSN1106_KOBE_KJM000.AT2 RSN1106_KOBE_KJM090.AT2 RSN1106_KOBE_KJM-UP.AT2 \\
          --pga 400 --driver average --json
      quakedrive run RSN1106_KOBE_KJM000.AT2 RSN1106_KOBE_KJM090.AT2 RSN1106_KOBE_KJM-UP.AT2 \\
          --pga 400 --driver average --warning 2 --brake 0.3
    """
    from quakedrive.deck import apply_deck
    from quakedrive.driver import get_driver
    from quakedrive.simulation import prepare, simulate

    _check_run_options(transverse, azimuth, pga, speed)
    bandpass = parse_band(band)
    check_figure_path(plot, "--plot")
    structure = read_deck(deck)
    for path in files:
        if path.is_dir():
            raise InputError(path, "is a directory, expected a record file")
        if not path.exists():
            raise InputError(path, "no such file")
    car = _vehicle(vehicle)
    drv = get_driver(driver)  # a bad name or file: exit 3 naming it, before the record is read
    braking = _braking_options(warning, brake, target_speed, drv)
    gm = read_record([str(p) for p in files], **reader)
    kwargs = {"pga": pga, "band": bandpass}
    if azimuth is not None:
        kwargs["azimuth"] = azimuth
    else:
        kwargs["transverse"] = transverse or "NS"
    motion = prepare(gm, **kwargs)
    motion = apply_deck(motion, structure)  # the ground itself when there is no deck
    res = simulate(motion, vehicle=car, speed_kmh=speed, driver=drv, braking=braking)
    summary = dict(res.summary())
    label = f"{motion.name or files[0].name}: PGA {motion.ground_pga_transverse_cm_s2:.0f} cm/s2"
    if motion.deck:
        label += f" (ground), on deck {motion.deck}"
    applied = {
        "deck": structure.to_dict() if motion.deck else None,
        "ground_pga_transverse_cm_s2": motion.ground_pga_transverse_cm_s2,
    }
    written = _write_run(out, plot, res, summary, applied, motion, label + f", {speed:g} km/h")
    if as_json:
        emit_json(
            {
                **summary,
                "record_scale_factor": motion.scale,
                "processing": list(motion.processing),
                **applied,
                "files": [str(p) for p in files],
                "written": written,
            }
        )
        return
    from rich.table import Table

    table = Table(title=label)
    table.add_column("quantity")
    table.add_column("value", justify="right")
    if motion.deck:
        table.add_row("ground_pga_transverse_cm_s2", f"{motion.ground_pga_transverse_cm_s2:.6g}")
    for key, val in summary.items():
        if key == "lateral_displacement_envelope_m":
            continue
        table.add_row(key, f"{val:.6g}" if isinstance(val, float) else str(val))
    con = _console()
    con.print(table)
    for path in written:
        con.print(f"wrote {path}")


def _check_run_options(transverse, azimuth, pga, speed) -> None:
    """``run``'s numeric options: one of --transverse/--azimuth, a bearing, PGA and speed."""
    if transverse is not None and azimuth is not None:
        raise click.UsageError("give --transverse or --azimuth, not both")
    if azimuth is not None and not (math.isfinite(azimuth) and abs(azimuth) <= 360.0):
        # 1e308 % 360 is a number, but not the bearing anyone typed (its ulp is 1e292 deg)
        raise ParameterError("--azimuth", f"expected a bearing in [-360, 360] deg, got {azimuth}")
    if pga is not None:
        _positive("--pga", pga)
        if pga > MAX_ACC_CM_S2:
            raise ParameterError(
                "--pga",
                f"at most {MAX_ACC_CM_S2:g} cm/s2 (10 g, the plausibility ceiling of a ground "
                f"motion, docs/records.md), got {pga:g}",
            )
    if not (math.isfinite(speed) and speed >= 0):  # 0 is standstill (docs/model.md)
        raise ParameterError("--speed", f"must be a finite number >= 0, got {speed}")


def _braking_options(warning, brake, target_speed, drv):
    """``run``'s --warning/--brake/--target-speed as a BrakingScenario (None without them);
    errors name the option (braking needs a driver: their reaction time)."""
    from quakedrive.driver.braking import BrakingScenario

    if warning is None and brake is None:
        if target_speed != 0.0:
            raise click.UsageError("--target-speed needs --warning and --brake")
        return None
    if warning is None or brake is None:
        raise click.UsageError("give --warning SECONDS and --brake G together")
    if drv is None:
        raise ParameterError("--brake", "braking needs a driver (their reaction time): --driver")
    option = {"warning_time_s": "--warning", "decel_g": "--brake"}
    try:
        return BrakingScenario(warning, brake, target_speed)
    except ParameterError as err:
        raise ParameterError(option.get(err.name, "--target-speed"), err.message) from None


def _write_run(out, plot, res, summary, applied, motion, label) -> list:
    """``run``'s files: histories (CSV, Parquet) and summary.json in ``out``, the Fig. 12 plot
    in ``out`` and/or at ``plot``; returns the paths written.  A full disk -> exit 5."""
    written = []
    if out is not None:
        make_dir(out, "--out")
        frame = res.to_frame()
        paths = [out / "history.csv", out / "history.parquet", out / "summary.json"]
        meta = {**summary, **applied, "processing": list(motion.processing)}
        try:
            frame.to_csv(paths[0], index=False)
            frame.to_parquet(paths[1], index=False)
            paths[2].write_text(json.dumps(_jsonable(meta), indent=2) + "\n")
        except OSError as err:
            path = Path(err.filename) if getattr(err, "filename", None) else out
            raise _write_failure(path, err, "the run's results") from None
        written += paths
    figure_paths = ([out / "fig12_response.png"] if out is not None else []) + (
        [plot] if plot is not None else []
    )
    if figure_paths:
        from quakedrive.plots.vehicle import fig12_response

        hist = {"t": np.asarray(res.t), "v": res.v, "r": res.r, "Y": res.Y}
        fig = fig12_response({label: hist})
        for path in figure_paths:
            _save(fig, path)
            written.append(path)
    return written


def _jsonable(obj):
    from quakedrive.jsonable import to_jsonable

    return to_jsonable(obj)
