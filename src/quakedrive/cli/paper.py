"""``quakedrive paper``: reproduce Maruyama & Yamazaki (2002), Figs. 4 and 9-17, and its claims."""

from __future__ import annotations

import click

from quakedrive.cli.common import emit_json, json_option, progress_bar, study_options
from quakedrive.cli.deck_options import deck_option, read_deck
from quakedrive.errors import ParameterError

#: Smallest --duration-scale: the shortest synthetic motion lasts 30 s, and below 1.5 s the
#: 0.2-10 Hz band-pass and the synthetic envelope fit fail (0.001 crashed in scipy's filtfilt).
MIN_DURATION_SCALE = 0.05
#: run_paper's parameter names -> the options a CLI user typed (for the one-line errors)
OPTION_NAMES = {
    "records": "--records",
    "out_dir": "--out",
    "pga_levels": "--pga-levels",
    "speeds": "--speeds",
    "vehicle": "--vehicle",
    "seed": "--seed",
    "duration_scale": "--duration-scale",
    "driver": "--driver",
}


def _numbers(name: str, text: str | None) -> tuple[float, ...] | None:
    """``--pga-levels``/``--speeds`` (strict: :func:`quakedrive.lists.number_list`)."""
    from quakedrive.lists import number_list

    return None if text is None else number_list(text, name)


@click.command("paper", short_help="Reproduce the paper's study (Figs. 4, 9-17) and its claims.")
@study_options("paper-out", "figures PNG, data CSV, summary.json, report.html")
@click.option(
    "--pga-levels",
    default=None,
    help="Transverse PGA levels [cm/s2], comma-separated (default 100,200,...,1000).",
)
@click.option(
    "--speeds",
    default="100,120",
    show_default=True,
    help="Running speeds [km/h], comma-separated; the first is the reference speed.",
)
@click.option("--vehicle", default="compact", show_default=True, help="Vehicle preset or TOML.")
@click.option(
    "--seed", type=click.IntRange(min=0), default=None, help="Seed of the synthetic suite."
)
@click.option(
    "--duration-scale",
    type=float,
    default=1.0,
    show_default=True,
    help="Shorten the synthetic motions by this factor (quick looks; real records unchanged).",
)
@deck_option
@click.option(
    "--driver",
    default="none",
    show_default=True,
    metavar="NAME|FILE",
    help="Run the cases again with this driver (a preset or a driver TOML; 'none': the "
    "paper's open loop only) and add a lane-departure figure against JMA intensity.",
)
@click.option("--no-progress", is_flag=True, help="No progress bar on stderr.")
@json_option
def paper(
    manifest,
    out_dir,
    pga_levels,
    speeds,
    vehicle,
    seed,
    duration_scale,
    deck,
    driver,
    no_progress,
    as_json,
):
    """Reproduce the paper's study: Figs. 4, 9-17, their data and its claims.

    Without --records the five records are seeded synthetic motions in the character of the
    paper's (Kobe, El Centro, Tottori, SCT Mexico, Chiba); every output then says
    "synthetic": true.  With --records, a TOML manifest lists real records (see
    examples/records.toml).  Writes OUT/*.png, OUT/*.csv, OUT/summary.json, OUT/report.html.

    \b
    Examples:
      quakedrive paper --out paper-out
      quakedrive paper --records examples/records.toml --out paper-real --json
      quakedrive paper --pga-levels 200,600,1000 --speeds 100 --duration-scale 0.3
      quakedrive paper --deck transverse=1.5Hz:5% --out paper-viaduct   # on a viaduct
      quakedrive paper --driver average --out paper-driver   # + lane departure, a driver

    \b
    --deck drives the car with the deck's motion (docs/viaduct.md); PGA levels stay those of
    the ground motion, and the claims (about the ground) are evaluated as usual.
    --driver reruns the cases with a driver in the loop (docs/driver.md) and adds
    lane_departure.png/.csv (open loop beside the driver); the paper's figures and claims
    stay the open loop's.
    """
    from quakedrive.studies.paper import DEFAULT_PGA_LEVELS, run_paper

    levels = _numbers("--pga-levels", pga_levels) or DEFAULT_PGA_LEVELS
    sp = _numbers("--speeds", speeds)
    if duration_scale < MIN_DURATION_SCALE:  # NaN and <= 0 are run_paper's to reject
        raise ParameterError(
            "--duration-scale",
            f"must be >= {MIN_DURATION_SCALE} (the synthetic motions would last under 1.5 s), "
            f"got {duration_scale}",
        )
    try:
        with progress_bar("paper study", enabled=not no_progress) as progress:
            summary = run_paper(
                manifest,
                out_dir,
                pga_levels=levels,
                speeds=sp,
                progress=progress,
                vehicle=vehicle,
                seed=seed,
                duration_scale=duration_scale,
                deck=read_deck(deck),
                driver=driver,
            )
    except ParameterError as err:
        if err.name not in OPTION_NAMES:
            raise
        raise ParameterError(OPTION_NAMES[err.name], err.message) from None
    if as_json:
        emit_json(summary)
        return
    from rich.console import Console
    from rich.table import Table

    con = Console()
    tag = " [yellow](synthetic records)[/yellow]" if summary["synthetic"] else ""
    t = Table(title=f"Claims of Maruyama & Yamazaki (2002){tag}")
    t.add_column("Fig.")
    t.add_column("claim")
    t.add_column("holds")
    for c in summary["claims"]:
        word = {True: "[green]yes[/green]", False: "[red]NO[/red]", None: "n/a"}[c["holds"]]
        t.add_row(str(c["figure"]), c["statement"], word)
    con.print(t)
    rk = ", ".join(
        f"{d['index']} {d['dispersion_ln_combined']:.3f}"
        for d in summary["im_ranking"]
        if d["dispersion_ln_combined"] is not None
    )
    con.print(f"Index dispersion (ln, smaller is better): {rk}")
    con.print(f"Wrote {summary['outputs']['out_dir']}/report.html and summary.json")
