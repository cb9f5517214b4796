"""Fragility curves P(failure | intensity) by maximum likelihood, and the efficiency of indices.

Models (``docs/decisions.md``)

* lognormal in PGA, PGV, SI:  P(x) = Phi(ln(x / median) / beta)
* normal in JMA intensity I:  P(I) = Phi((I - median) / beta)
  (I is already a logarithm of acceleration, so this is the same family; ``median`` is the
  intensity at 50 % and ``beta`` its standard deviation).

Both are probit regressions P = Phi(a + b z) in z = ln x (or I); the binomial log-likelihood
is concave in (a, b), so its maximum (found with ``scipy.optimize.minimize``) is unique when the
outcomes overlap.  Degenerate outcomes get a status instead of a number that means nothing:
``"no-failures"``, ``"all-fail"``, ``"separated"`` (a step, beta = 0, median between the
largest safe and the smallest failing value), ``"decreasing"`` (the fitted probability falls
with the index) and ``"insufficient"`` (fewer than two distinct index values).

Confidence bands: bootstrap over records (the records are resampled with replacement; each
case is weighted by how many times its record was drawn) -- the cases of one record are not
independent, the records are.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd
from scipy import optimize, special

from quakedrive import indices as _indices
from quakedrive.criteria import check_columns
from quakedrive.errors import InputError, ParameterError

#: index name -> (column, unit, model, label): the one list, :data:`quakedrive.indices.INDICES`
INDICES = _indices.INDICES

STATUSES = ("ok", "no-failures", "all-fail", "separated", "decreasing", "insufficient")


def parse_indices(text: str | Sequence[str]) -> list[str]:
    """``"pga,jma"`` -> ``["pga", "jma"]`` (unknown or repeated names -> ParameterError)."""
    names = [s.strip().lower() for s in (text.split(",") if isinstance(text, str) else text)]
    names = [n for n in names if n]
    if not names:
        raise ParameterError("im", f"no index given; expected some of {', '.join(INDICES)}")
    for n in names:
        if n not in INDICES:
            raise ParameterError(
                "im", f"unknown index {n!r}; expected some of {', '.join(INDICES)}"
            )
    if len(set(names)) != len(names):
        raise ParameterError("im", f"an index is repeated in {','.join(names)}")
    return names


#: significant digits an index value is decided at (:func:`index_values`)
INDEX_DIGITS = 12


def significant(x: np.ndarray, digits: int = INDEX_DIGITS) -> np.ndarray:
    """``x`` rounded to ``digits`` significant decimal digits (0, inf and NaN kept).

    The scaling of a record to a level leaves float noise of an ulp in the measured index (a
    record scaled to 900 cm/s2 measures 900.0 on one machine, 899.9999999999999 on another:
    numpy's and LAPACK's kernels differ by CPU).  Rounded, the cases of one level tie again,
    so that a rule ``pga>=900`` closes all of them, an ROC curve has one point per level and
    a threshold search does not step between twins.  12 digits keep five decimal orders
    above that noise and are far below any measured index's precision.
    """
    x = np.asarray(x, dtype=float)
    out = x.copy()
    ok = np.isfinite(x) & (np.abs(x) > 1e-290)  # (10**e of smaller ones is not normal)
    p = 10.0 ** np.floor(np.log10(np.abs(x[ok])))  # the decade: x / p in [1, 10)
    k = 10.0 ** (digits - 1)
    out[ok] = np.round(x[ok] / p * k) / k * p
    return out


def index_values(df: pd.DataFrame, index: str, source=None) -> np.ndarray:
    """The values of ``index`` per case (cm/s2, cm/s or JMA intensity), checked finite and,
    for the lognormal indices, > 0; rounded to :data:`INDEX_DIGITS` significant digits
    (:func:`significant`: float noise must not split a tie of one level)."""
    col, model = INDICES[index].column, INDICES[index].model
    check_columns(df, [col], source)
    try:
        x = df[col].to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise InputError(source, "column is not numeric", key=col) from None
    bad = ~np.isfinite(x) if model == "normal" else ~(np.isfinite(x) & (x > 0))
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        need = "finite" if model == "normal" else "finite and > 0"
        raise InputError(source, f"row {row}: value {x[row]!r} (must be {need})", key=col)
    return significant(x)


def _regressor(x: np.ndarray, model: str) -> np.ndarray:
    return np.log(x) if model == "lognormal" else np.asarray(x, dtype=float)


@dataclass
class FragilityFit:
    """One fitted fragility curve.

    Attributes
    ----------
    index : str
        ``pga``, ``pgv``, ``jma`` or ``si``.
    model : str
        ``"lognormal"`` or ``"normal"``.
    unit : str
        Unit of ``median`` (cm/s2, cm/s, or ``-`` for JMA intensity).
    median : float or None
        Index value at P = 0.5 (None when undefined: no-failures, all-fail, decreasing).
    beta : float or None
        Log standard deviation (lognormal) or standard deviation (normal); 0 for a step.
    loglik : float
        Binomial log-likelihood at the fit (the limit for degenerate data) [-].
    n_cases, n_failures : int
    status : str
        One of :data:`STATUSES`.
    message : str
        What the status means for these data.
    p_at_median : float or None
        ``separated`` only: P at the step (the failure fraction of cases tied there).
    """

    index: str
    model: str
    unit: str
    median: float | None
    beta: float | None
    loglik: float
    n_cases: int
    n_failures: int
    status: str
    message: str = ""
    p_at_median: float | None = None

    def probability(self, x: np.ndarray) -> np.ndarray:
        """P(failure | x) of the fit; the limit curve for degenerate fits (never NaN)."""
        z = _regressor(np.asarray(x, dtype=float), self.model)
        if self.status == "all-fail":
            return np.ones_like(z)
        if self.status == "no-failures":
            return np.zeros_like(z)
        if self.median is None:  # decreasing / insufficient: the observed rate, flat
            return np.full_like(z, self.n_failures / max(self.n_cases, 1))
        m = _regressor(np.asarray(self.median), self.model)
        if self.beta == 0:
            p_m = 0.5 if self.p_at_median is None else self.p_at_median
            return np.where(z > m, 1.0, np.where(z < m, 0.0, p_m))
        return special.ndtr((z - m) / self.beta)

    def as_dict(self) -> dict:
        return asdict(self)


def _loglik(a: float, b: float, z: np.ndarray, y: np.ndarray, w: np.ndarray) -> float:
    eta = a + b * z
    return float(np.sum(w * (y * special.log_ndtr(eta) + (1 - y) * special.log_ndtr(-eta))))


def _probit_terms(p, s, y, w):
    """-ln L of P = Phi(p0 + p1 s) (Eq. D6), its gradient and Hessian in (p0, p1)."""
    eta = p[0] + p[1] * s
    lp, lq = special.log_ndtr(eta), special.log_ndtr(-eta)
    lphi = -0.5 * eta * eta - 0.5 * math.log(2 * math.pi)
    lam1 = np.exp(lphi - lp)  # phi(eta) / Phi(eta), stable in the tails
    lam0 = np.exp(lphi - lq)  # phi(eta) / Phi(-eta)
    d1 = y * lam1 - (1 - y) * lam0  # d ln L_i / d eta
    d2 = -y * lam1 * (eta + lam1) - (1 - y) * lam0 * (lam0 - eta)  # d2 ln L_i / d eta2 < 0
    f = -np.sum(w * (y * lp + (1 - y) * lq))
    g = -np.array([np.sum(w * d1), np.sum(w * d1 * s)])
    h2 = -w * d2
    hess = np.array([[h2.sum(), (h2 * s).sum()], [(h2 * s).sum(), (h2 * s * s).sum()]])
    return f, g, hess


def _probit_mle(
    z: np.ndarray, y: np.ndarray, w: np.ndarray, x0: tuple[float, float] | None = None
) -> tuple[float, float, bool]:
    """Weighted probit MLE of P = Phi(a + b z) (Newton trust region, exact Hessian).

    Returns (a, b, converged).  ``x0`` is a start (a, b) in the units of ``z``.
    """
    mu = float(np.average(z, weights=w))
    sd = float(math.sqrt(np.average((z - mu) ** 2, weights=w)))
    s = (z - mu) / sd  # standardised regressor: a well-conditioned problem
    if x0 is None:
        pbar = float(np.clip(np.average(y, weights=w), 1e-6, 1 - 1e-6))
        start = np.array([special.ndtri(pbar), 1.0])
    else:
        start = np.array([x0[0] + x0[1] * mu, x0[1] * sd])
    cache: dict = {}

    def terms(p):
        key = (float(p[0]), float(p[1]))
        if key not in cache:
            cache.clear()
            cache[key] = _probit_terms(p, s, y, w)
        return cache[key]

    res = optimize.minimize(
        lambda p: terms(p)[0],
        x0=start,
        jac=lambda p: terms(p)[1],
        hess=lambda p: terms(p)[2],
        method="trust-exact",
        options={"gtol": 1e-9 * max(1.0, float(w.sum())), "maxiter": 200},
    )
    a_s, b_s = res.x
    return float(a_s - b_s * mu / sd), float(b_s / sd), bool(res.success)


def fit_fragility(
    x: np.ndarray,
    failed: np.ndarray,
    *,
    index: str = "pga",
    weights: np.ndarray | None = None,
    start: FragilityFit | None = None,
) -> FragilityFit:
    """Fit one fragility curve by maximum likelihood (binomial outcomes).

    Parameters
    ----------
    x : ndarray
        Index per case: PGA [cm/s2], PGV [cm/s], SI [cm/s] (lognormal) or JMA intensity
        (normal), see :data:`INDICES`.
    failed : ndarray of bool
        Outcome per case.
    index : str
        Which index ``x`` is (selects the model).
    weights : ndarray, optional
        Case weights (bootstrap multiplicities); cases with weight 0 are left out.
    start : FragilityFit, optional
        A fit to start the optimizer from (the bootstrap starts from the full-data fit).

    Returns
    -------
    FragilityFit
    """
    if index not in INDICES:
        raise ParameterError("im", f"unknown index {index!r}")
    unit, model = INDICES[index].unit, INDICES[index].model
    x = np.asarray(x, dtype=float)
    y = np.asarray(failed, dtype=bool)
    w = np.ones_like(x) if weights is None else np.asarray(weights, dtype=float)
    keep = w > 0
    x, y, w = x[keep], y[keep].astype(float), w[keep]
    n, nf = int(round(w.sum())), int(round((w * y).sum()))
    z = _regressor(x, model)

    def result(median, beta, loglik, status, message):
        return FragilityFit(index, model, unit, median, beta, loglik, n, nf, status, message)

    if n == 0 or np.unique(z).size < 2:
        return result(
            None,
            None,
            0.0 if nf in (0, n) else _flat_loglik(y, w),
            "insufficient",
            "fewer than two distinct index values",
        )
    if nf == 0:
        return result(
            None,
            None,
            0.0,
            "no-failures",
            f"no case fails; median above {_back(z.max(), model):.4g} {unit}",
        )
    if nf == n:
        return result(
            None,
            None,
            0.0,
            "all-fail",
            f"every case fails; median below {_back(z.min(), model):.4g} {unit}",
        )
    safe_max, fail_min = z[y == 0].max(), z[y == 1].min()
    if safe_max <= fail_min:
        m = 0.5 * (safe_max + fail_min)
        tied = z == m
        # the supremum of D6 over steps at m: the tied cases get their own failure fraction
        ll, p_tie = 0.0, None
        if tied.any():
            p_tie = float(np.sum(w[tied] * y[tied]) / np.sum(w[tied]))
            ll = float(
                np.sum(w[tied] * (y[tied] * math.log(p_tie) + (1 - y[tied]) * math.log(1 - p_tie)))
            )
        fit = result(
            _back(m, model),
            0.0,
            ll,
            "separated",
            f"outcomes separated between {_back(safe_max, model):.4g} and "
            f"{_back(fail_min, model):.4g} {unit}: a step (beta = 0)",
        )
        fit.p_at_median = p_tie if p_tie is not None else 0.5
        return fit
    x0 = None
    if start is not None and start.status == "ok":
        b0 = 1.0 / start.beta
        x0 = (-_regressor(np.asarray(start.median), model) * b0, b0)
    a, b, ok = _probit_mle(z, y, w, x0)
    ll = _loglik(a, b, z, y, w)
    if not b > 0:
        return result(
            None, None, ll, "decreasing", "the failure rate does not increase with the index"
        )
    median, beta = _back(-a / b, model), 1.0 / b
    msg = "" if ok else "optimizer stopped before full convergence"
    return result(median, beta, ll, "ok", msg)


def _back(z: float, model: str) -> float:
    return float(math.exp(z)) if model == "lognormal" else float(z)


def _flat_loglik(y, w):
    p = np.average(y, weights=w)
    return float(np.sum(w * (y * math.log(p) + (1 - y) * math.log(1 - p))))


# --------------------------------------------------------------------------- bootstrap


@dataclass
class FragilityBand:
    """Bootstrap band of a fragility curve (resampling records).

    Attributes
    ----------
    grid : ndarray
        Index values where the band is given (same unit as the fit's median).
    p_fit, p_low, p_high : ndarray
        Fitted probability and the band's percentiles at ``grid``.
    level : float
        Band level (e.g. 0.90).
    median_ci, beta_ci : list of float or None
        Percentile intervals of the median and beta over the resamples where they are defined.
    n_boot : int
    statuses : dict
        How many resamples ended in each status.
    """

    grid: np.ndarray
    p_fit: np.ndarray
    p_low: np.ndarray
    p_high: np.ndarray
    level: float
    median_ci: list | None
    beta_ci: list | None
    n_boot: int
    statuses: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return asdict(self)


def bootstrap_band(
    x: np.ndarray,
    failed: np.ndarray,
    groups: np.ndarray,
    *,
    index: str = "pga",
    n_boot: int = 200,
    level: float = 0.90,
    seed: int = 0,
    grid: np.ndarray | None = None,
    n_grid: int = 60,
) -> FragilityBand:
    """Confidence band of :func:`fit_fragility` by bootstrap over groups (records).

    Each resample draws as many records as there are, with replacement; a case's weight is the
    number of times its record was drawn.  Degenerate resamples contribute their limit curves.

    Parameters
    ----------
    x, failed : ndarray
        Index and outcome per case.
    groups : ndarray
        Record (group) label per case.
    n_boot : int
        Number of resamples.
    level : float
        Two-sided level of the band in (0, 1).
    seed : int
        Seed of the resampling (numpy Generator).
    """
    if not 0 < level < 1:
        raise ParameterError("level", f"must be in (0, 1), got {level}")
    if n_boot < 1:
        raise ParameterError("bootstrap", f"must be >= 1, got {n_boot}")
    model = INDICES[index].model
    x = np.asarray(x, dtype=float)
    failed = np.asarray(failed, dtype=bool)
    codes, uniq = pd.factorize(pd.Series(groups).astype(str))
    n_groups = len(uniq)
    if grid is None:
        lo, hi = x.min(), x.max()
        grid = np.geomspace(lo, hi, n_grid) if model == "lognormal" else np.linspace(lo, hi, n_grid)
    fit = fit_fragility(x, failed, index=index)
    rng = np.random.default_rng(seed)
    curves = np.empty((n_boot, grid.size))
    medians, betas, statuses = [], [], {}
    for k in range(n_boot):
        counts = np.bincount(rng.integers(0, n_groups, n_groups), minlength=n_groups)
        f = fit_fragility(x, failed, index=index, weights=counts[codes], start=fit)
        statuses[f.status] = statuses.get(f.status, 0) + 1
        curves[k] = f.probability(grid)
        if f.median is not None:
            medians.append(f.median)
            betas.append(f.beta)
    q = [100 * (1 - level) / 2, 100 * (1 + level) / 2]
    lo_hi = np.percentile(curves, q, axis=0)
    return FragilityBand(
        grid=grid,
        p_fit=fit.probability(grid),
        p_low=lo_hi[0],
        p_high=lo_hi[1],
        level=level,
        median_ci=[float(v) for v in np.percentile(medians, q)] if medians else None,
        beta_ci=[float(v) for v in np.percentile(betas, q)] if betas else None,
        n_boot=n_boot,
        statuses=statuses,
    )


# ------------------------------------------------------------------------ efficiency


@dataclass
class Dispersion:
    """Efficiency of an index: scatter of ln(response) about its regression on the index.

    ``ln R = c0 + c1 ln x + e`` (PGA, PGV, SI) or ``ln R = c0 + c1 I + e`` (JMA); ``sigma`` is
    the standard deviation of e with n - 2 degrees of freedom [-, natural log units].
    """

    index: str
    sigma: float | None
    slope: float | None
    intercept: float | None
    n_cases: int
    n_excluded: int
    status: str = "ok"

    def as_dict(self) -> dict:
        return asdict(self)


def dispersion(x: np.ndarray, response: np.ndarray, *, index: str = "pga") -> Dispersion:
    """Standard deviation of the log residuals of ``response`` given ``index``.

    Parameters
    ----------
    x : ndarray
        Index per case (see :data:`INDICES`).
    response : ndarray
        Continuous response per case (> 0; non-positive values are left out and counted).
    """
    d = _indices.log_dispersion(x, response, INDICES[index].semi_log)
    n, excl = d["n"], d["n_excluded"]
    if d["sigma_ln"] is None:
        return Dispersion(index, None, None, None, n, excl, "insufficient")
    return Dispersion(index, d["sigma_ln"], d["slope"], d["intercept"], n, excl)


def rank_indices(
    fits: dict[str, FragilityFit], dispersions: dict[str, Dispersion], by: str = "dispersion"
) -> list[str]:
    """Indices best first: smallest dispersion (``by="dispersion"``) or largest
    log-likelihood of the fragility fit (``by="loglik"``); the other criterion breaks ties,
    and indices without a value come last."""
    if by not in ("dispersion", "loglik"):
        raise ParameterError("rank_by", f"expected 'dispersion' or 'loglik', got {by!r}")

    def key(name):
        s = dispersions[name].sigma if name in dispersions else None
        ll = fits[name].loglik if name in fits else None
        ks = (s is None, s if s is not None else 0.0)
        kl = (ll is None, -ll if ll is not None else 0.0)
        return (ks + kl) if by == "dispersion" else (kl + ks)

    return sorted(set(fits) | set(dispersions), key=key)


@dataclass
class FragilityAnalysis:
    """Everything ``quakedrive fragility`` reports."""

    criterion: dict
    n_cases: int
    n_failures: int
    n_failed_runs: int
    fits: dict[str, FragilityFit]
    bands: dict[str, FragilityBand]
    dispersions: dict[str, Dispersion]
    ranking: list[str]
    rank_by: str


def analyse(
    df: pd.DataFrame,
    criterion,
    *,
    indices: Sequence[str] = ("pga", "pgv", "jma", "si"),
    n_boot: int = 200,
    level: float = 0.90,
    seed: int = 0,
    rank_by: str = "dispersion",
    source=None,
    progress=None,
) -> FragilityAnalysis:
    """Fragility curves, bands, dispersions and ranking for one criterion over a results table.

    Parameters
    ----------
    df : DataFrame
        Sweep results (needs ``record`` for the bootstrap, the index columns, and the
        criterion's columns).
    criterion : Criterion or str
        See :mod:`quakedrive.criteria`.
    indices : sequence of str
        Which of :data:`INDICES`.
    n_boot, level, seed
        Bootstrap settings (:func:`bootstrap_band`); ``n_boot=0`` skips the bands.
    rank_by : {"dispersion", "loglik"}
    source : str or Path, optional
        Named in errors.
    progress : callable, optional
        ``progress(done, total, description)`` after each index.
    """
    from quakedrive import criteria as crit

    if isinstance(criterion, str):
        criterion = crit.parse_criterion(criterion)
    crit.check_columns(df, ["record"], source)
    df, n_bad = crit.usable_cases(df)
    if len(df) == 0:
        raise InputError(source, "no case with a usable run (all have status 'failed')")
    failed = crit.evaluate(df, criterion, source=source).to_numpy()
    if criterion.name == "lift-off":
        crit.check_columns(df, ["max_load_transfer_ratio"], source)
        response = df["max_load_transfer_ratio"].to_numpy(dtype=float)
    else:
        response = crit.response_values(df, criterion, source=source)
    groups = df["record"].astype(str).to_numpy()
    fits, bands, disp = {}, {}, {}
    for i, name in enumerate(indices):
        x = index_values(df, name, source)
        fits[name] = fit_fragility(x, failed, index=name)
        disp[name] = dispersion(x, response, index=name)
        if n_boot > 0:
            bands[name] = bootstrap_band(
                x, failed, groups, index=name, n_boot=n_boot, level=level, seed=seed
            )
        if progress is not None:
            progress(i + 1, len(indices), f"fragility fit {name}")
    return FragilityAnalysis(
        criterion=criterion.as_dict(),
        n_cases=len(df),
        n_failures=int(failed.sum()),
        n_failed_runs=n_bad,
        fits=fits,
        bands=bands,
        dispersions=disp,
        ranking=rank_indices(fits, disp, rank_by),
        rank_by=rank_by,
    )
