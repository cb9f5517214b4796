"""``quakedrive fragility`` and ``quakedrive closure``: decisions from a sweep results table."""

from __future__ import annotations

from pathlib import Path

import click

from quakedrive.cli.common import (
    check_figure_path,
    emit_json,
    json_option,
    make_dir,
    progress_bar,
)
from quakedrive.errors import InputError, ParameterError
from quakedrive.sweep.store import read_results


def _criterion_options(f):
    f = click.option(
        "--partial",
        is_flag=True,
        help="Accept a sweep folder that is running, interrupted or has failed or missing "
        "cases (its stored cases only); refused by default.",
    )(f)
    f = click.option(
        "--lane-width",
        "lane_width_m",
        type=float,
        default=3.5,
        show_default=True,
        help="Lane width [m] for lane-departure without a margin.",
    )(f)
    f = click.option(
        "--reaction-time",
        "reaction_time_s",
        type=float,
        default=1.5,
        show_default=True,
        help="Driver reaction time [s] added to the end of strong motion (lane-departure).",
    )(f)
    f = click.option(
        "--window",
        type=click.Choice(["reaction", "record"]),
        default="reaction",
        show_default=True,
        help="Lane-departure window: strong-motion end + reaction time, or the whole run.",
    )(f)
    f = click.option(
        "--criterion",
        "criterion_text",
        required=True,
        help="Failure criterion: lane-departure[=M], lane-exit[=M] (the whole run's body "
        "footprint, with a driver too), lift-off, load-transfer[=LTR], sideslip, "
        "lateral-velocity=M_S, yaw-rate=RAD_S, abs-acc=M_S2.",
    )(f)
    return f


def _parse(criterion_text, window, reaction_time_s, lane_width_m):
    from quakedrive.criteria import parse_criterion

    return parse_criterion(
        criterion_text, window=window, reaction_time_s=reaction_time_s, lane_width_m=lane_width_m
    )


@click.command()
@click.argument("results", type=click.Path(path_type=Path))
@_criterion_options
@click.option(
    "--im",
    "im_text",
    default="pga,pgv,jma,si",
    show_default=True,
    help="Indices to fit, comma separated: pga, pgv, jma, si.",
)
@click.option(
    "--bootstrap",
    "n_boot",
    type=click.IntRange(min=0),
    default=200,
    show_default=True,
    help="Bootstrap resamples of records for the bands (0: no bands).",
)
@click.option(
    "--level", type=float, default=0.90, show_default=True, help="Level of the bands (0-1)."
)
@click.option(
    "--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Bootstrap seed."
)
@click.option(
    "--rank-by",
    type=click.Choice(["dispersion", "loglik"]),
    default="dispersion",
    show_default=True,
    help="Rank indices by the dispersion of the response or the fit's log-likelihood.",
)
@click.option(
    "--plot",
    "plot_dir",
    type=click.Path(path_type=Path, file_okay=False),
    default=None,
    help="Directory for the figure fragility_<criterion>.png.",
)
@json_option
def fragility(
    results,
    criterion_text,
    window,
    reaction_time_s,
    lane_width_m,
    partial,
    im_text,
    n_boot,
    level,
    seed,
    rank_by,
    plot_dir,
    as_json,
):
    """Fragility curves P(failure | index) from a sweep results table.

    Maximum-likelihood fits (lognormal in PGA, PGV, SI; normal in JMA intensity), bands by
    bootstrap over records, the dispersion of the response given each index, and the indices
    ranked best first.

    \b
    Example:
      quakedrive fragility sweep-out --criterion yaw-rate=0.1 --plot figs
      quakedrive fragility sweep-out --criterion lane-departure --im pga,jma --json
    """
    from quakedrive import criteria
    from quakedrive import fragility as frag
    from quakedrive.indices import INDICES

    crit = _parse(criterion_text, window, reaction_time_s, lane_width_m)
    indices = frag.parse_indices(im_text)
    if not 0 < level < 1:  # checked again by analyse; here before the table is read
        raise ParameterError("--level", f"must be in (0, 1), got {level}")
    cols = ["record", *criteria.required_columns(crit)] + [INDICES[n].column for n in indices]
    df = read_results(results, require=cols, sort=False, nonempty=True, partial=partial)
    with progress_bar("fragility fits") as progress:
        result = frag.analyse(
            df,
            crit,
            indices=indices,
            n_boot=n_boot,
            level=level,
            seed=seed,
            rank_by=rank_by,
            source=results,
            progress=progress,
        )
    plot_path = None
    if plot_dir is not None:
        from quakedrive.plots.decisions import plot_fragility

        make_dir(plot_dir, "--plot")
        used, _ = criteria.usable_cases(df)
        failed = criteria.evaluate(used, crit, source=results).to_numpy()
        data = {n: (frag.index_values(used, n, results), failed) for n in indices}
        safe = crit.label.replace("=", "_")
        target = plot_dir / f"fragility_{safe}.png"
        try:
            plot_path = plot_fragility(result, data, target)
        except OSError as err:
            raise InputError(target, f"cannot write the figure: {err.strerror or err}") from None
    if as_json:
        emit_json(_fragility_json(result, results, plot_path))
        return
    _fragility_table(result, plot_path)


def _fragility_json(result, source, plot_path) -> dict:
    from quakedrive.indices import INDICES

    fits = {}
    for name, fit in result.fits.items():
        d = fit.as_dict()
        d["column"] = INDICES[name].column
        fits[name] = d
    bands = {}
    for name, band in result.bands.items():
        d = band.as_dict()
        d["unit"] = INDICES[name].unit
        bands[name] = d
    disp = {}
    for name, d in result.dispersions.items():
        dd = d.as_dict()
        dd["sigma_ln"] = dd.pop("sigma")
        disp[name] = dd
    return {
        "source": str(source),
        "criterion": result.criterion,
        "n_cases": result.n_cases,
        "n_failures": result.n_failures,
        "n_failed_runs": result.n_failed_runs,
        "fragility": fits,
        "bands": bands,
        "dispersion": disp,
        "ranking": result.ranking,
        "rank_by": result.rank_by,
        "plot": str(plot_path) if plot_path else None,
    }


def _fmt(v, spec=".4g"):
    return "-" if v is None else format(v, spec)


def _fragility_table(result, plot_path) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(
        title=f"Fragility: {result.criterion['label']} ({result.n_failures} of "
        f"{result.n_cases} cases fail)"
    )
    for col in (
        "rank",
        "index",
        "median",
        "beta",
        "loglik",
        "sigma_ln R",
        "band of median",
        "status",
    ):
        table.add_column(col)
    for rank, name in enumerate(result.ranking, 1):
        fit, disp = result.fits[name], result.dispersions[name]
        band = result.bands.get(name)
        ci = band.median_ci if band is not None else None
        ci_txt = f"{ci[0]:.4g} - {ci[1]:.4g}" if ci else "-"
        table.add_row(
            str(rank),
            name,
            f"{_fmt(fit.median)} {fit.unit if fit.unit != '-' else ''}".strip(),
            _fmt(fit.beta, ".3f"),
            _fmt(fit.loglik, ".2f"),
            _fmt(disp.sigma, ".3f"),
            ci_txt,
            fit.status,
        )
    console = Console()
    console.print(table)
    if result.n_failed_runs:
        console.print(f"{result.n_failed_runs} case(s) with a failed run left out")
    if plot_path:
        console.print(f"figure: {plot_path}")


@click.command(short_help="Needless closures and missed failures of closure rules.")
@click.argument("results", type=click.Path(path_type=Path))
@_criterion_options
@click.option(
    "--rule",
    "rule_texts",
    multiple=True,
    default=("pga>=80", "jma>=4.5", "si>=30"),
    show_default=True,
    help="Closure rule INDEX>=VALUE (repeat): pga [cm/s2], pgv [cm/s], si [cm/s], jma.",
)
@click.option(
    "--target",
    type=float,
    default=0.05,
    show_default=True,
    help="Allowed probability that a failure is left open, P(open | failure).",
)
@click.option(
    "--per",
    type=click.Choice(["event", "case"]),
    default="event",
    show_default=True,
    help="Unit of the ROC curves and target thresholds (event: one applied ground motion).",
)
@click.option(
    "--im",
    "im_text",
    default=None,
    help="Indices for ROC curves and target thresholds (default: those of the rules).",
)
@click.option(
    "--plot",
    "plot_file",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="Figure file with the ROC curves and the rules marked (png, pdf, svg).",
)
@json_option
def closure(
    results,
    criterion_text,
    window,
    reaction_time_s,
    lane_width_m,
    partial,
    rule_texts,
    target,
    per,
    im_text,
    plot_file,
    as_json,
):
    """Needless closures and missed failures of closure rules over a sweep results table.

    For each rule: closed events without failure (needless) and failures left open (missed),
    per case and per event (one applied ground motion), also per 100 events; ROC curves of each
    index; and the highest threshold per index that leaves less than a fraction TARGET of
    failures open, with its cost in needless closures.

    \b
    Example:
      quakedrive closure sweep-out --criterion lane-departure --rule "pga>=80" --rule "jma>=4.5"
      quakedrive closure sweep-out --criterion yaw-rate=0.1 --target 0.01 --plot roc.png --json
      quakedrive closure sweep-out --criterion lane-exit --rule "jma>=5.5"   # with drivers
    """
    from quakedrive import closure as clo
    from quakedrive import criteria
    from quakedrive.fragility import parse_indices
    from quakedrive.indices import INDICES

    crit = _parse(criterion_text, window, reaction_time_s, lane_width_m)
    rules = [clo.parse_rule(r) for r in rule_texts]
    if not 0 < target < 1:
        raise ParameterError("--target", f"must be in (0, 1), got {target}")
    check_figure_path(plot_file, "--plot")
    indices = parse_indices(im_text) if im_text else list(dict.fromkeys(r.index for r in rules))
    needed = set(indices) | {r.index for r in rules}
    cols = criteria.required_columns(crit) + [INDICES[n].column for n in needed]
    df = read_results(results, require=cols, sort=False, nonempty=True, partial=partial)
    result = clo.analyse(df, crit, rules, target=target, per=per, indices=indices, source=results)
    if plot_file is not None:
        from quakedrive.plots.decisions import plot_roc

        make_dir(plot_file.parent, "--plot")
        try:
            plot_roc(result, plot_file)
        except OSError as err:
            raise InputError(plot_file, f"cannot write the figure: {err.strerror or err}") from None
    if as_json:
        emit_json(_closure_json(result, results, target, per, plot_file))
        return
    _closure_table(result, target, per, plot_file)


def _closure_json(result, source, target, per, plot_file) -> dict:
    from quakedrive.indices import INDICES

    return {
        "source": str(source),
        "criterion": result.criterion,
        "n_cases": result.n_cases,
        "n_events": result.n_events,
        "n_failed_runs": result.n_failed_runs,
        "target_missed_fraction": target,
        "per": per,
        "rules": [r.as_dict() | {"unit": INDICES[r.index].unit} for r in result.rules],
        "thresholds": {
            n: t.as_dict() | {"unit": INDICES[n].unit} for n, t in result.targets.items()
        },
        "roc": {
            n: {
                "auc": r.auc,
                "unit": INDICES[n].unit,
                "thresholds": [None if abs(t) == float("inf") else t for t in r.thresholds],
                "tpr": r.tpr,
                "fpr": r.fpr,
            }
            for n, r in result.roc.items()
        },
        "plot": str(plot_file) if plot_file else None,
    }


def _closure_table(result, target, per, plot_file) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    table = Table(
        title=f"Closure rules: {result.criterion['label']} "
        f"({result.n_events} events, {result.n_cases} cases)"
    )
    table.add_column("rule", no_wrap=True)
    for col in (
        "closed ev.",
        "needless",
        "missed",
        "needless /100 ev.",
        "missed /100 ev.",
        "P(open | failure)",
        "missed cases",
    ):
        table.add_column(col)
    for r in result.rules:
        e = r.events
        table.add_row(
            r.rule,
            str(e["n_closed"]),
            str(e["needless_closures"]),
            str(e["missed_failures"]),
            _fmt(e["needless_per_100"], ".1f"),
            _fmt(e["missed_per_100"], ".1f"),
            _fmt(e["missed_fraction"], ".3f"),
            f"{r.cases['missed_failures']}/{r.cases['n_failures']}",
        )
    console.print(table)
    t2 = Table(title=f"Threshold with P(open | failure) < {target:g} (per {per})")
    for col in ("index", "threshold", "needless", "needless /100", "missed", "status"):
        t2.add_column(col)
    for name, t in result.targets.items():
        o = t.outcome or {}
        t2.add_row(
            name,
            _fmt(t.threshold),
            str(o.get("needless_closures", "-")),
            _fmt(o.get("needless_per_100"), ".1f"),
            str(o.get("missed_failures", "-")),
            t.status,
        )
    console.print(t2)
    if result.n_failed_runs:
        console.print(f"{result.n_failed_runs} case(s) with a failed run left out")
    if plot_file:
        console.print(f"figure: {plot_file}")
