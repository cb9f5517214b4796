"""Shared pieces of the CLI: error handling, JSON output, record options."""

from __future__ import annotations

import atexit
import gc
import json
import math
import sys
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import click

from quakedrive.errors import InputError, ParameterError, QuakedriveError
from quakedrive.jsonable import to_jsonable

#: Modules whose floating-point RuntimeWarnings (overflow, invalid value) end a command.
NUMERIC_WARNING_MODULES = r"(numpy|scipy|pandas|quakedrive)(\.|$)"
#: The garbage collector's thresholds while a command runs (Python's default: 700, 10, 10).
#: A command imports scipy, matplotlib, numba and pandas (a few hundred thousand long-lived
#: objects), and with the default third threshold Python walks all of them in 5-6 full
#: collections, 0.5-0.75 s of the paper study's warm run (docs/paper.md, "Run time"). 100 makes a
#: full collection ten times rarer; the young generations are collected as before.
GC_THRESHOLDS = (700, 10, 100)
_exit_freeze: list[bool] = []


def _freeze_at_exit() -> None:
    """Let the interpreter exit without walking every object: ``gc.freeze`` at exit.

    Python's shutdown runs full collections while it tears down the modules; with scipy,
    numba, matplotlib and pandas loaded that took 0.4-0.8 s of every command's wall time.
    Frozen objects are still freed by reference counting; only cyclic garbage left at exit is
    not collected (the process is ending).  Registered once per process, run at its exit (so a
    test process that calls the CLI in-process is only affected when it ends).
    """
    if not _exit_freeze:
        _exit_freeze.append(True)
        atexit.register(gc.freeze)


def run_main(group: click.Group, argv: list[str] | None = None) -> int:
    """Run ``group``; a :class:`QuakedriveError` anywhere becomes its exit code (3 for bad input,
    see :mod:`quakedrive.errors`) and one stderr line.

    A floating-point RuntimeWarning of numpy/scipy (overflow, invalid value) is made the error:
    the command stops with one line (exit 3) instead of printing warnings and then a result
    computed from infinities.
    """
    _freeze_at_exit()
    thresholds = gc.get_threshold()
    gc.set_threshold(*GC_THRESHOLDS)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings(
                "error", category=RuntimeWarning, module=NUMERIC_WARNING_MODULES
            )
            return _run_main(group, argv)
    finally:
        gc.set_threshold(*thresholds)


def _run_main(group: click.Group, argv: list[str] | None) -> int:
    try:
        group.main(args=argv, prog_name="quakedrive", standalone_mode=False)
    except RuntimeWarning as warn:
        click.echo(
            f"quakedrive: error: numerical failure ({warn}): an input value or parameter is "
            "outside the range the computation can represent",
            err=True,
        )
        return 3
    except QuakedriveError as err:
        click.echo(f"quakedrive: error: {err}", err=True)
        return err.exit_code
    except click.exceptions.Abort:
        click.echo("quakedrive: aborted", err=True)
        return 1
    except click.ClickException as err:  # usage errors: exit 2 with click's message
        err.show()
        return err.exit_code
    except (BrokenPipeError, KeyboardInterrupt):
        return 1
    except click.exceptions.Exit as ex:
        return ex.exit_code
    return 0


def emit_json(obj: Any) -> None:
    """Print one JSON object on stdout (and nothing else)."""
    sys.stdout.write(json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n")
    sys.stdout.flush()


def figure_formats() -> set[str]:
    """File extensions matplotlib can write (``png``, ``pdf``, ``svg``, ...)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return set(FigureCanvasBase.get_supported_filetypes())


def check_figure_path(path: str | Path | None, option: str) -> Path | None:
    """Validate a figure file name before any work is done; None passes through.

    The extension must be one matplotlib writes (else matplotlib would fail after the run, or
    silently append ``.png`` to a name without one), and the path must not be a directory.

    Raises
    ------
    ParameterError
        No extension or an unsupported one, or ``path`` is an existing directory.
    """
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise ParameterError(option, f"{p} is a directory; expected a figure file, e.g. fig.png")
    ext = p.suffix.lower().lstrip(".")
    formats = figure_formats()
    if ext not in formats:
        raise ParameterError(
            option,
            f"{p}: expected a figure file ending in one of "
            f"{', '.join('.' + f for f in sorted(formats))}",
        )
    return p


def make_dir(path: str | Path, option: str) -> Path:
    """Create the output folder ``path`` (and parents); file-system errors -> InputError."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(p, f"is a file; {option} expects a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(p, f"cannot create the {option} folder: {err.strerror or err}") from None
    return p


def stderr_progress_enabled() -> bool:
    """Progress bars only when stderr is a terminal (a pipe or a log gets just the result)."""
    return sys.stderr.isatty()


@contextmanager
def progress_bar(label: str, *, enabled: bool | None = None, unit: str | None = None):
    """The CLI's one progress bar, on stderr; yields the library's progress callback.

    The library reports progress through a callback ``progress(done, total, description)``
    (``simulate_batch``, ``run_paper``, ``run_sweep``, ``fragility.analyse``,
    ``closure.analyse``, ``harmonic_response``); this draws it: description, bar, done/total,
    the rate in ``unit``/s (if given), time elapsed and the time remaining.  ``enabled=None``:
    only when stderr is a terminal (:func:`stderr_progress_enabled`); a pipe or a log gets
    just the result.  Disabled, the callback is None.
    """
    if enabled is None:
        enabled = stderr_progress_enabled()
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        ProgressColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.text import Text

    class Rate(ProgressColumn):
        def render(self, task):  # noqa: D102 - rich API
            speed = task.finished_speed or task.speed
            return Text(f"  ?  {unit}/s" if speed is None else f"{speed:6.1f} {unit}/s")

    columns = [TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn()]
    columns += [Rate()] if unit else []
    columns += [TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn()]
    bar = Progress(*columns, console=Console(stderr=True), transient=False)
    task = []  # started at the first report: an error before any work draws no bar

    def update(done: int, total: int, description: str | None = None) -> None:
        if not task:
            bar.start()
            task.append(bar.add_task(label, total=total))
        bar.update(task[0], completed=done, total=total, description=description or label)

    try:
        yield update
    finally:
        if task:
            bar.stop()


def study_options(default_out: str, writes: str):
    """``--records MANIFEST`` and ``--out DIR`` of a study command (``paper``, ``viaduct``)."""

    def deco(f):
        f = click.option(
            "--out",
            "out_dir",
            type=click.Path(file_okay=False),
            default=default_out,
            show_default=True,
            help=f"Output folder ({writes}).",
        )(f)
        return click.option(
            "--records",
            "manifest",
            type=click.Path(dir_okay=False),
            default=None,
            help="Records manifest (TOML). Default: the embedded synthetic suite (labelled "
            "synthetic).",
        )(f)

    return deco


def json_option(f):
    return click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")(
        f
    )


def record_options(f):
    """Options for reading a record (see :func:`quakedrive.io.read`).

    Adds ``fmt``, ``columns``, ``units``, ``dt``, ``trim``, ``station``, ``sensor`` and
    ``allow_implausible`` keyword arguments to the command; pass them on with
    :func:`read_record`.
    """
    f = click.option(
        "--allow-implausible",
        is_flag=True,
        help="Read a record even if a sample is above 10 g or a single-sample spike "
        "(refused by default as a corrupt file; see docs/records.md).",
    )(f)
    f = click.option(
        "--sensor",
        type=click.Choice(["surface", "borehole"]),
        default=None,
        help="KiK-net sensor to pick from an NIED bundle [default: surface].",
    )(f)
    f = click.option("--station", default=None, help="Station code to pick from an NIED bundle.")(f)
    f = click.option(
        "--trim", is_flag=True, help="Cut components of different lengths to the shortest."
    )(f)
    f = click.option(
        "--dt",
        type=float,
        default=None,
        help="Sampling interval [s] for text files without a time column.",
    )(f)
    f = click.option(
        "--units",
        type=click.Choice(["g", "m/s2", "cm/s2", "gal"]),
        default=None,
        help="Units of text (and ObsPy-read) files; required for them.",
    )(f)
    f = click.option(
        "--columns",
        default=None,
        help="Columns of text files, e.g. time,NS,EW,UD (use '-' to skip a column).",
    )(f)
    f = click.option(
        "--format",
        "fmt",
        default=None,
        help="Force a reader: knet, kiknet, nied-tar, jma-csv, peer-at2, text, obspy "
        "(default: detect from content).",
    )(f)
    return f


def read_record(
    files,
    fmt=None,
    columns=None,
    units=None,
    dt=None,
    trim=False,
    station=None,
    sensor=None,
    allow_implausible=False,
):
    """Read ``files`` into one GroundMotion with the CLI's reader options."""
    from quakedrive.io import read

    opts: dict[str, Any] = {}
    if allow_implausible:
        opts["allow_implausible"] = True
    if trim:
        opts["trim"] = True
    if station:
        opts["station"] = station
    if sensor:
        opts["sensor"] = sensor
    if fmt:
        opts["format"] = fmt
    if columns:
        from quakedrive.lists import column_list

        opts["columns"] = column_list(columns, "--columns")
    if units:
        opts["units"] = units
    if dt is not None:
        opts["dt"] = dt
    return read(*files, **opts)


def parse_band(text: str | None) -> tuple[float, float] | None:
    """Parse ``--band LOW,HIGH`` [Hz] (or ``none``) into ``(low, high)`` or None."""
    if text is None or text.strip().lower() in ("none", "off", ""):
        return None
    parts = [s.strip() for s in text.split(",")]
    try:
        lo, hi = (float(s) for s in parts)
    except ValueError:
        raise ParameterError("--band", f"expected LOW,HIGH [Hz] or 'none', got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise ParameterError("--band", f"expected 0 < LOW < HIGH [Hz], got {text!r}")
    return (lo, hi)
