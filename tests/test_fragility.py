"""Fragility fits: recovery of known curves, an independent likelihood maximum, degenerate data,
bootstrap bands and the index efficiency (dispersion) and ranking."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from quakedrive.errors import InputError, ParameterError
from quakedrive.fragility import (
    analyse,
    bootstrap_band,
    dispersion,
    fit_fragility,
    index_values,
    parse_indices,
    rank_indices,
)


def draw_lognormal(seed, n=2000, median=300.0, beta=0.4, lo=50.0, hi=1500.0):
    rng = np.random.default_rng(seed)
    x = np.exp(rng.uniform(math.log(lo), math.log(hi), n))
    y = rng.random(n) < stats.norm.cdf(np.log(x / median) / beta)
    return x, y


def fisher_se(z, a, b):
    """Asymptotic standard errors of (a, b) of the probit P = Phi(a + b z) (Fisher information)."""
    eta = a + b * z
    p = stats.norm.cdf(eta)
    wgt = stats.norm.pdf(eta) ** 2 / (p * (1 - p))
    info = np.array([[wgt.sum(), (wgt * z).sum()], [(wgt * z).sum(), (wgt * z * z).sum()]])
    return np.linalg.inv(info)


def test_lognormal_recovery_within_three_standard_errors():
    median, beta = 300.0, 0.4
    x, y = draw_lognormal(2026, median=median, beta=beta)
    fit = fit_fragility(x, y, index="pga")
    assert fit.status == "ok" and fit.model == "lognormal" and fit.unit == "cm/s2"
    # standard errors at the truth, by the delta method: ln m = -a/b, beta = 1/b
    z = np.log(x)
    a, b = -math.log(median) / beta, 1.0 / beta
    cov = fisher_se(z, a, b)
    g_lnm = np.array([-1 / b, a / b**2])
    g_beta = np.array([0.0, -1 / b**2])
    se_lnm = math.sqrt(g_lnm @ cov @ g_lnm)
    se_beta = math.sqrt(g_beta @ cov @ g_beta)
    assert se_lnm < 0.03 and se_beta < 0.03  # the test is sharp: a few percent
    assert abs(math.log(fit.median / median)) < 3 * se_lnm
    assert abs(fit.beta - beta) < 3 * se_beta
    assert fit.n_cases == 2000 and fit.n_failures == int(y.sum())


def test_normal_jma_recovery():
    rng = np.random.default_rng(7)
    i = rng.uniform(3.0, 7.0, 2000)
    y = rng.random(2000) < stats.norm.cdf((i - 5.2) / 0.3)
    fit = fit_fragility(i, y, index="jma")
    assert fit.model == "normal" and fit.status == "ok"
    cov = fisher_se(i, -5.2 / 0.3, 1 / 0.3)
    a, b = -5.2 / 0.3, 1 / 0.3
    se_m = math.sqrt(np.array([-1 / b, a / b**2]) @ cov @ np.array([-1 / b, a / b**2]))
    se_s = math.sqrt(np.array([0, -1 / b**2]) @ cov @ np.array([0, -1 / b**2]))
    assert abs(fit.median - 5.2) < 3 * se_m
    assert abs(fit.beta - 0.3) < 3 * se_s


def test_mle_is_the_maximum_of_an_independent_likelihood():
    x, y = draw_lognormal(11, n=400)
    fit = fit_fragility(x, y, index="pga")

    def ll(m, s):
        e = np.log(x / m) / s
        return np.sum(np.where(y, stats.norm.logcdf(e), stats.norm.logsf(e)))

    assert fit.loglik == pytest.approx(ll(fit.median, fit.beta), rel=1e-9)
    # a brute-force grid around the fit never beats it
    ms = fit.median * np.exp(np.linspace(-0.2, 0.2, 41))
    bs = fit.beta * np.exp(np.linspace(-0.3, 0.3, 41))
    best = max(ll(m, s) for m in ms for s in bs)
    assert fit.loglik >= best - 1e-7


def test_weights_equal_repetition():
    x, y = draw_lognormal(3, n=300)
    w = np.random.default_rng(0).integers(0, 4, x.size)
    a = fit_fragility(x, y, index="pga", weights=w)
    b = fit_fragility(np.repeat(x, w), np.repeat(y, w), index="pga")
    assert a.median == pytest.approx(b.median, rel=1e-5)
    assert a.beta == pytest.approx(b.beta, rel=1e-5)
    assert a.loglik == pytest.approx(b.loglik, rel=1e-7)


def test_degenerate_outcomes():
    x = np.array([100.0, 200.0, 300.0, 400.0])
    none = fit_fragility(x, np.zeros(4, bool), index="pga")
    assert none.status == "no-failures" and none.median is None and none.loglik == 0.0
    allf = fit_fragility(x, np.ones(4, bool), index="pga")
    assert allf.status == "all-fail" and allf.median is None
    sep = fit_fragility(x, np.array([0, 0, 1, 1], bool), index="pga")
    assert sep.status == "separated" and sep.beta == 0.0
    assert sep.median == pytest.approx(math.sqrt(200 * 300))  # geometric midpoint of the gap
    assert sep.loglik == 0.0
    tied = fit_fragility(np.array([100, 200, 200, 300.0]), np.array([0, 0, 1, 1], bool))
    assert tied.status == "separated" and tied.median == pytest.approx(200.0)
    assert tied.loglik == pytest.approx(2 * math.log(0.5))
    # three tied at 200, two of them failing: the step's likelihood is best with P(200) = 2/3,
    # the limit of probit curves Phi(b (ln x - ln 200) + c) with b -> inf, Phi(c) = 2/3
    x3, y3 = np.array([100, 200, 200, 200, 300.0]), np.array([0, 1, 0, 1, 1], bool)
    tied3 = fit_fragility(x3, y3)
    assert tied3.loglik == pytest.approx(2 * math.log(2 / 3) + math.log(1 / 3))
    eta = 1e3 * np.log(x3 / 200.0) + stats.norm.ppf(2 / 3)
    limit = np.sum(np.where(y3, stats.norm.logcdf(eta), stats.norm.logsf(eta)))
    assert tied3.loglik == pytest.approx(limit, abs=1e-9)
    assert tied3.probability(np.array([200.0]))[0] == pytest.approx(2 / 3)
    jsep = fit_fragility(np.array([4.0, 4.4, 5.0, 5.5]), np.array([0, 0, 1, 1], bool), index="jma")
    assert jsep.median == pytest.approx(4.7)
    dec = fit_fragility(x, np.array([1, 0, 1, 0], bool), index="pga")
    assert dec.status == "decreasing" and dec.median is None
    one = fit_fragility(np.full(3, 80.0), np.array([0, 1, 0], bool), index="pga")
    assert one.status == "insufficient"
    grid = np.geomspace(50, 500, 7)
    for f in (none, allf, sep, tied, dec, one):
        p = f.probability(grid)
        assert np.isfinite(p).all() and ((p >= 0) & (p <= 1)).all()
    assert sep.probability(np.array([240.0, 250.0])).tolist() == [0.0, 1.0]


def test_bootstrap_band_covers_the_truth():
    x, y = draw_lognormal(5, n=2000)
    groups = np.arange(x.size) % 100  # 100 "records" of 20 cases
    band = bootstrap_band(x, y, groups, index="pga", n_boot=200, level=0.95, seed=1)
    assert band.statuses == {"ok": 200}
    assert band.median_ci[0] < 300.0 < band.median_ci[1]
    assert band.beta_ci[0] < 0.4 < band.beta_ci[1]
    assert np.all(band.p_low <= band.p_fit + 1e-12) and np.all(band.p_fit <= band.p_high + 1e-12)
    true = stats.norm.cdf(np.log(band.grid / 300.0) / 0.4)
    inside = (band.p_low - 1e-9 <= true) & (true <= band.p_high + 1e-9)
    assert inside.mean() > 0.9
    with pytest.raises(ParameterError):
        bootstrap_band(x, y, groups, level=1.5)


def test_dispersion_closed_forms():
    rng = np.random.default_rng(2)
    pga = np.exp(rng.uniform(np.log(50), np.log(1000), 4000))
    # R = 0.002 PGA^1.1 exactly: no scatter
    exact = dispersion(pga, 0.002 * pga**1.1, index="pga")
    assert exact.sigma < 1e-10 and exact.slope == pytest.approx(1.1)
    # lognormal scatter of 0.3: sigma ~ 0.3 (standard error 0.3/sqrt(2n) = 0.0034)
    noisy = dispersion(pga, 0.002 * pga * np.exp(0.3 * rng.standard_normal(pga.size)))
    assert noisy.sigma == pytest.approx(0.3, abs=0.015)
    # non-positive responses are left out and counted
    r = 0.002 * pga
    r[:5] = 0.0
    assert dispersion(pga, r).n_excluded == 5


def make_table(seed=0, n_records=8, per_record=40):
    """Cases where the response follows JMA intensity exactly and PGA only per record."""
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(n_records):
        shape = 10 ** rng.uniform(-0.4, 0.4)  # record-to-record: filtered acc / PGA
        for scale in np.geomspace(0.2, 5.0, per_record):
            pga = 150.0 * scale
            jma = 2 * math.log10(pga * shape) + 0.94
            rows.append(
                {
                    "record": f"r{k}",
                    "station": "S",
                    "scale": scale,
                    "status": "ok",
                    "pga_transverse_cm_s2": pga,
                    "pgv_transverse_cm_s": pga * 0.1 * shape**0.5,
                    "si_cm_s": pga * 0.12 * shape**0.7,
                    "jma_intensity": jma,
                    "max_yaw_rate_rad_s": 0.02 * 10 ** ((jma - 4.0) / 2),
                }
            )
    return pd.DataFrame(rows)


def test_analyse_ranks_the_index_that_carries_the_response_first():
    df = make_table()
    res = analyse(df, "yaw-rate=0.1", n_boot=20)
    assert res.ranking[0] == "jma"
    assert res.dispersions["jma"].sigma < 1e-9
    assert res.dispersions["pga"].sigma > 0.1
    assert res.fits["jma"].status == "separated"  # the response is a function of JMA
    # yaw rate 0.1 at 0.02 * 10**((I - 4)/2) = 0.1 -> I = 4 + 2 log10(5) = 5.398
    assert res.fits["jma"].median == pytest.approx(4 + 2 * math.log10(5), abs=0.05)
    assert set(res.bands) == {"pga", "pgv", "jma", "si"}
    assert res.n_cases == len(df) and res.n_failures == int((df.max_yaw_rate_rad_s >= 0.1).sum())


def test_analyse_drops_failed_runs_and_checks_columns():
    df = make_table(per_record=10)
    df.loc[3, "status"] = "failed"
    df.loc[3, "max_yaw_rate_rad_s"] = np.nan
    res = analyse(df, "yaw-rate=0.1", n_boot=0, indices=["pga", "jma"])
    assert res.n_failed_runs == 1 and res.n_cases == len(df) - 1 and res.bands == {}
    with pytest.raises(InputError) as err:
        analyse(df.drop(columns="record"), "yaw-rate=0.1", n_boot=0)
    assert err.value.key == "record"
    bad = make_table(per_record=5)
    bad.loc[0, "pga_transverse_cm_s2"] = 0.0
    with pytest.raises(InputError) as err:
        index_values(bad, "pga")
    assert err.value.key == "pga_transverse_cm_s2"


def test_rank_by_loglik_and_parse_indices():
    df = make_table(per_record=10)
    res = analyse(df, "yaw-rate=0.1", n_boot=0, rank_by="loglik")
    lls = [res.fits[n].loglik for n in res.ranking]
    assert lls == sorted(lls, reverse=True)
    with pytest.raises(ParameterError):
        rank_indices(res.fits, res.dispersions, by="magic")
    assert parse_indices("pga, JMA") == ["pga", "jma"]
    for bad in ("", "pga,foo", "pga,pga"):
        with pytest.raises(ParameterError):
            parse_indices(bad)


# ------------------------------------------------------------------ the paper's real records


def real_record_sweep(records_dir) -> pd.DataFrame:
    """Cases of the paper's records (examples/records.toml) at PGA 100-800 cm/s2, 100/120 km/h."""
    from pathlib import Path

    import quakedrive
    from quakedrive.intensity import si_value
    from quakedrive.io import read
    from quakedrive.manifest import load_manifest

    manifest = Path(__file__).resolve().parents[1] / "examples" / "records.toml"
    frames = []
    for entry in load_manifest(manifest):
        # the manifest points at ../shared/records; follow the records_dir fixture instead
        files = [records_dir / Path(*f.parts[f.parts.index("records") + 1 :]) for f in entry.files]
        gm = read(*files, **({"trim": True} | entry.reader_options))
        motion = quakedrive.prepare(gm, **entry.orientation(), name=entry.name)
        df = quakedrive.simulate_batch(
            motion, pgas_cm_s2=np.geomspace(100.0, 800.0, 6), speeds_kmh=(100.0, 120.0)
        )
        df["record"] = entry.name
        df["station"] = entry.name
        df["si_cm_s"] = si_value(motion.y, motion.dt) * df["scale"]
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def test_real_records_jma_ranks_above_pga(records_dir):
    """The paper's conclusion (Figs. 13-16): the responses of all records collapse against JMA
    intensity, not against PGA -- so JMA is the more efficient index (smaller dispersion of the
    lateral velocity and yaw rate given the index)."""
    df = real_record_sweep(records_dir)
    assert (df["status"] == "ok").all() and df["record"].nunique() >= 3
    for crit in ("lateral-velocity=0.3", "yaw-rate=0.03"):
        res = analyse(df, crit, indices=["pga", "jma"], n_boot=0)
        assert 0 < res.n_failures < res.n_cases
        assert res.ranking.index("jma") < res.ranking.index("pga"), crit
        assert res.dispersions["jma"].sigma < res.dispersions["pga"].sigma
