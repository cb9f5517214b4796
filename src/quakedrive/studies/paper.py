"""The paper's study end to end: Maruyama & Yamazaki (2002), Figs. 4 and 9-17, and its claims.

:func:`run_paper` takes five records (the embedded synthetic suite by default, or a records
manifest), applies each as the paper did -- band-pass 0.2-10 Hz, strong horizontal component
transverse to the road, all three components scaled by one factor so that the transverse PGA hits
each target level -- and runs the vehicle model over every (PGA level, speed) pair in one compiled
batch per record.  It writes every figure (PNG), the data behind it (CSV), ``summary.json`` and a
self-contained ``report.html``, and checks each of the paper's findings (MODEL.md, "What the
paper reports") with the numbers that decide it.  A finding that does not hold is reported as not
holding.

Index dispersion (``im_ranking``): for an intensity measure IM and a response R (the maxima of
all records and levels at the reference speed), fit ``ln R = a + b ln IM`` (PGA, PGV, SI) or
``ln R = a + b I`` (JMA intensity I, itself a logarithm: ``I = 2 log10 a0 + 0.94``) by least
squares; the dispersion is the standard deviation of the residuals ``sqrt(SSR/(n - 2))`` [ln
units].  The smaller it is, the better the index collapses the records.  The combined dispersion
is the root-mean-square over the responses.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from quakedrive.errors import ParameterError

DEFAULT_PGA_LEVELS = tuple(float(x) for x in np.linspace(100.0, 1000.0, 10))  #: [cm/s2]
DEFAULT_SPEEDS = (100.0, 120.0)  #: [km/h]
DEFAULT_BAND = (0.2, 10.0)  #: [Hz], the paper's input filter
#: Fig. 9 frequencies [Hz] (0.1-5 Hz, log-spaced)
DEFAULT_HARMONIC_FREQS = tuple(float(x) for x in np.round(np.geomspace(0.1, 5.0, 12), 4))
HARMONIC_AMPLITUDE = 20.0  #: [cm/s2], small: the linear regime of Fig. 9
FIG11_PGA = 300.0  #: [cm/s2], the paper's Fig. 11 scaling
FIG11_PERIODS = tuple(float(x) for x in np.geomspace(0.05, 5.0, 80))  #: [s]
DAMPING = 0.05  #: Fig. 11

#: Responses ranked by the indices: summary column -> label
RESPONSES = {
    "max_lateral_velocity_m_s": "max relative lateral velocity [m/s]",
    "max_yaw_rate_rad_s": "max yaw rate [rad/s]",
    "max_abs_acc_transverse_m_s2": "max absolute transverse acceleration [m/s2]",
}
#: Intensity measures: key -> (case column, semi-log fit?)
INDICES = {
    "pga": ("pga_transverse_cm_s2", False),
    "pgv": ("pgv_transverse_cm_s", False),
    "jma": ("jma_intensity", True),
    "si": ("si_transverse_cm_s", False),
}
#: How the claims recognise the paper's records from their names (lower case substrings).
ROLES = {
    "kobe": ("kobe",),
    "elcentro": ("centro",),
    "tottori": ("tottori", "kofu", "smn002"),
    "sct": ("sct", "mexico"),
    "chiba": ("chiba",),
}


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
        n = self.name.lower().replace(" ", "").replace("-", "").replace("_", "")
        for role, keys in ROLES.items():
            if any(k in n for k in keys):
                return role
        return None


# -- validation ------------------------------------------------------------------------------
def _positive_list(name: str, values: Sequence[float]) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ParameterError(name, f"expected numbers, got {values!r}") from None
    if not out:
        raise ParameterError(name, "expected at least one value")
    bad = [v for v in out if not (math.isfinite(v) and v > 0)]
    if bad:
        raise ParameterError(name, f"every value must be finite and > 0, got {bad[0]!r}")
    if len(set(out)) != len(out):
        raise ParameterError(name, f"values must be distinct, got {list(out)}")
    return out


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


# -- statistics ------------------------------------------------------------------------------
def linear_fit(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares line ``y = a + b x``; returns ``(a, b, R^2)`` (R^2 = 1 - SSR/SST)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    b, a = np.polyfit(x, y, 1)
    ssr = float(np.sum((y - (a + b * x)) ** 2))
    sst = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - ssr / sst if sst > 0 else (1.0 if ssr == 0 else 0.0)
    return float(a), float(b), r2


def log_dispersion(index: np.ndarray, response: np.ndarray, semi_log: bool) -> dict:
    """Dispersion of ``ln response`` about its least-squares line on ``ln index`` (or ``index``).

    Returns
    -------
    dict
        ``sigma_ln`` = sqrt(SSR/(n-2)) [-], ``slope``, ``intercept``, ``n``.
    """
    x = np.asarray(index, dtype=float)
    y = np.asarray(response, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y) & (y > 0) & (semi_log | (x > 0))
    x, y = x[ok], y[ok]
    xx = x if semi_log else np.log(x)
    if x.size < 3 or np.ptp(xx) <= 1e-9 * max(1.0, float(np.max(np.abs(xx)))):
        # no line through (nearly) a single index value
        return {"sigma_ln": None, "slope": None, "intercept": None, "n": int(x.size)}
    ly = np.log(y)
    b, a = np.polyfit(xx, ly, 1)
    res = ly - (a + b * xx)
    return {
        "sigma_ln": float(np.sqrt(np.sum(res**2) / (x.size - 2))),
        "slope": float(b),
        "intercept": float(a),
        "n": int(x.size),
    }


def im_ranking(cases: pd.DataFrame, speed_kmh: float) -> list[dict]:
    """Rank PGA, PGV, JMA intensity and SI by how well each collapses the records' maxima.

    Parameters
    ----------
    cases : DataFrame
        One row per (record, level, speed) with the index columns of :data:`INDICES` and the
        response columns of :data:`RESPONSES`; rows whose ``status`` is ``"failed"`` are left out.
    speed_kmh : float
        The speed whose rows are used [km/h].

    Returns
    -------
    list of dict
        ``{"index", "column", "fit": "log-log"|"semi-log", "dispersion_ln": {response: sigma},
        "dispersion_ln_combined"}`` sorted best (smallest combined dispersion) first.
    """
    df = cases[(cases["speed_kmh"] == speed_kmh) & (cases["status"] != "failed")]
    out = []
    for key, (col, semi) in INDICES.items():
        if col not in df:
            continue
        per = {r: log_dispersion(df[col], df[r], semi)["sigma_ln"] for r in RESPONSES if r in df}
        vals = [v for v in per.values() if v is not None]
        comb = float(np.sqrt(np.mean(np.square(vals)))) if vals else None
        out.append(
            {
                "index": key,
                "column": col,
                "fit": "semi-log" if semi else "log-log",
                "dispersion_ln": per,
                "dispersion_ln_combined": comb,
            }
        )
    out.sort(
        key=lambda d: (
            math.inf if d["dispersion_ln_combined"] is None else d["dispersion_ln_combined"]
        )
    )
    return out


def slope_through_origin(x: np.ndarray, y: np.ndarray) -> float:
    """Least-squares ``b`` of ``y = b x`` (response per unit PGA)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    return float(np.sum(x * y) / np.sum(x * x))


# -- claims ----------------------------------------------------------------------------------
def _claim(cid: str, figure: str, statement: str, holds: bool | None, **numbers) -> dict:
    return {
        "id": cid,
        "figure": figure,
        "statement": statement,
        "holds": None if holds is None else bool(holds),
        "numbers": numbers,
    }


def evaluate_claims(
    *,
    cases: pd.DataFrame,
    roles: dict[str, str],
    speeds: Sequence[float],
    ranking: list[dict],
    fig4: dict | None,
    fig9: pd.DataFrame | None,
    fig9_closed_form: float | None,
    fig12: dict[str, dict] | None,
    fig11: pd.DataFrame | None = None,
) -> list[dict]:
    """Each finding of the paper with ``holds`` and the numbers that decide it.

    ``holds`` is None when the study lacks what the claim needs (e.g. no SCT record, one speed).
    """
    claims: list[dict] = []
    ref = float(speeds[0])
    ok = cases[cases["status"] != "failed"]
    by_role = {role: name for name, role in roles.items() if role}

    # Fig. 4
    if fig4 is not None:
        fp = fig4["peak_frequency_hz"]
        claims.append(
            _claim(
                "fig4_vertical_peak",
                "4",
                "The vertical transfer function z_in -> z2 (eq. 7) peaks at about 1.2 Hz.",
                1.0 <= fp <= 1.4,
                peak_frequency_hz=fp,
                paper_hz=1.2,
                accepted_range_hz=[1.0, 1.4],
            )
        )
    # Fig. 9
    if fig9 is not None and len(fig9) >= 2:
        f9 = fig9.sort_values("frequency_hz")
        ratio = f9["amplitude_ratio"].to_numpy()
        phase = f9["phase_delay_deg"].to_numpy()
        low = float(ratio[0])
        rel = abs(low - fig9_closed_form) / fig9_closed_form if fig9_closed_form else None
        claims.append(
            _claim(
                "fig9_low_frequency_limit",
                "9a",
                "At low frequency the amplitude ratio tends to the constant of the linear "
                "bicycle model (closed form).",
                None if rel is None else rel <= 0.02,
                frequency_hz=float(f9["frequency_hz"].iloc[0]),
                simulated_ratio=low,
                closed_form_ratio=fig9_closed_form,
                relative_difference=rel,
                tolerance=0.02,
            )
        )
        claims.append(
            _claim(
                "fig9_close_to_one",
                "9a",
                "At low frequency the amplitude ratio is close to 1.0 (the paper's words).",
                abs(low - 1.0) <= 0.15,
                simulated_ratio=low,
                paper_value=1.0,
                tolerance=0.15,
            )
        )
        rises = np.diff(ratio)
        claims.append(
            _claim(
                "fig9_ratio_falls",
                "9a",
                "The amplitude ratio falls with frequency.",
                bool(ratio[-1] < ratio[0]) and bool(np.all(rises <= 0.02 * ratio[0])),
                ratio_first=low,
                ratio_last=float(ratio[-1]),
                frequency_last_hz=float(f9["frequency_hz"].iloc[-1]),
                monotone=bool(np.all(rises <= 0)),
                largest_rise=float(max(rises.max(), 0.0)),
            )
        )
        claims.append(
            _claim(
                "fig9_phase_grows",
                "9b",
                "The phase delay grows with frequency.",
                bool(phase[-1] > phase[0]),
                phase_first_deg=float(phase[0]),
                phase_last_deg=float(phase[-1]),
                monotone=bool(np.all(np.diff(phase) >= 0)),
            )
        )

    # Fig. 11: spectral content of the inputs (mean SA over a frequency band)
    if fig11 is not None and len(fig11):

        def band_mean(f_hi: float) -> dict[str, float]:
            d = fig11[(fig11["frequency_hz"] >= 0.2) & (fig11["frequency_hz"] <= f_hi)]
            return {n: float(g["sa_cm_s2"].mean()) for n, g in d.groupby("record")}

        below1 = band_mean(1.0)
        sct11 = by_role.get("sct")
        if sct11 in below1 and len(below1) >= 2:
            nxt = max((n for n in below1 if n != sct11), key=below1.get)
            claims.append(
                _claim(
                    "fig11_sct_long_period",
                    "11",
                    "At equal PGA, SCT has much larger spectral acceleration below 1 Hz than "
                    "the other records (mean 5 % SA over 0.2-1 Hz, >= 2x the next).",
                    below1[sct11] >= 2.0 * below1[nxt],
                    mean_sa_0_2_to_1_hz_cm_s2=below1,
                    ratio_to_next=below1[sct11] / below1[nxt],
                    next=nxt,
                    threshold=2.0,
                )
            )
        below2 = band_mean(2.0)
        st = [by_role[r] for r in ("kobe", "elcentro") if by_role.get(r) in below2]
        wk = [by_role[r] for r in ("tottori", "chiba") if by_role.get(r) in below2]
        if st and wk:
            claims.append(
                _claim(
                    "fig11_kobe_elcentro_exceed_tottori_chiba",
                    "11",
                    "Below 2 Hz the spectra of El Centro and Kobe exceed those of Tottori and "
                    "Chiba (mean 5 % SA over 0.2-2 Hz at equal PGA).",
                    min(below2[n] for n in st) > max(below2[n] for n in wk),
                    mean_sa_0_2_to_2_hz_cm_s2=below2,
                )
            )

    # Figs. 13-14: near-linearity with PGA, per record and speed
    r2s = {}
    for (name, sp), g in ok.groupby(["record", "speed_kmh"]):
        for col in ("max_lateral_velocity_m_s", "max_yaw_rate_rad_s"):
            if g["pga_transverse_cm_s2"].nunique() >= 3:
                r2s[f"{name} @ {sp:g} km/h: {col}"] = linear_fit(g["pga_transverse_cm_s2"], g[col])[
                    2
                ]
    if r2s:
        worst = min(r2s, key=r2s.get)
        claims.append(
            _claim(
                "fig13_14_linear_in_pga",
                "13, 14",
                "Maxima of relative lateral velocity and yaw rate grow almost linearly with PGA "
                "(R^2 of a linear fit >= 0.95 for every record and speed).",
                r2s[worst] >= 0.95,
                min_r2=r2s[worst],
                worst=worst,
                median_r2=float(np.median(list(r2s.values()))),
            )
        )

    # per-PGA responses at each speed (slope through the origin)
    slopes: dict[str, dict[str, float]] = {}
    for col in ("max_lateral_velocity_m_s", "max_yaw_rate_rad_s"):
        d = ok[ok["speed_kmh"] == ref]
        slopes[col] = {
            n: slope_through_origin(g["pga_transverse_cm_s2"], g[col])
            for n, g in d.groupby("record")
        }
    sct = by_role.get("sct")
    for col, cid, fig, what in (
        (
            "max_lateral_velocity_m_s",
            "fig13_sct_largest_lateral_velocity",
            "13",
            "lateral velocity",
        ),
        ("max_yaw_rate_rad_s", "fig14_sct_largest_yaw_rate", "14", "yaw rate"),
    ):
        s = slopes[col]
        if sct is None or sct not in s or len(s) < 2:
            claims.append(
                _claim(cid, fig, f"SCT gives the largest {what} per PGA.", None, reason="no SCT")
            )
            continue
        others = {n: v for n, v in s.items() if n != sct}
        nxt = max(others, key=others.get)
        claims.append(
            _claim(
                cid,
                fig,
                f"SCT (long-period) gives the largest max {what} per unit PGA at {ref:g} km/h.",
                s[sct] > others[nxt],
                per_pga={n: v for n, v in s.items()},
                sct=sct,
                ratio_to_next=s[sct] / others[nxt],
                next=nxt,
            )
        )
    if sct is not None and sct in slopes["max_yaw_rate_rad_s"]:
        s = slopes["max_yaw_rate_rad_s"]
        others = [v for n, v in s.items() if n != sct]
        if others:
            ratio = s[sct] / max(others)
            claims.append(
                _claim(
                    "fig14_sct_much_larger_yaw_rate",
                    "14",
                    "SCT's yaw rate per PGA is much larger (>= 1.5x) than any other record's.",
                    ratio >= 1.5,
                    ratio_to_next=ratio,
                    threshold=1.5,
                )
            )
    strong = [by_role[r] for r in ("kobe", "elcentro") if r in by_role]
    weak = [by_role[r] for r in ("tottori", "chiba") if r in by_role]
    if strong and weak:
        detail = {}
        holds = True
        for col in ("max_lateral_velocity_m_s", "max_yaw_rate_rad_s"):
            s = slopes[col]
            lo = min(s[n] for n in strong)
            hi = max(s[n] for n in weak)
            detail[col] = {"min_kobe_elcentro": lo, "max_tottori_chiba": hi}
            holds &= lo > hi
        claims.append(
            _claim(
                "fig12_13_kobe_elcentro_exceed_tottori_chiba",
                "12, 13, 14",
                "El Centro and Kobe give larger responses per PGA than Tottori and Chiba.",
                holds,
                strong=strong,
                weak=weak,
                per_pga=detail,
            )
        )
    # speed
    if len(speeds) >= 2:
        hi_sp = max(speeds)
        lo_sp = min(speeds)
        ratios = []
        key = ["record", "scale"]
        a = ok[ok["speed_kmh"] == lo_sp].set_index(key)
        b = ok[ok["speed_kmh"] == hi_sp].set_index(key)
        common = a.index.intersection(b.index)
        for col in ("max_lateral_velocity_m_s", "max_yaw_rate_rad_s"):
            ratios.extend((b.loc[common, col] / a.loc[common, col]).to_numpy().tolist())
        ratios = np.asarray(ratios, dtype=float)
        ratios = ratios[np.isfinite(ratios)]
        if ratios.size:
            med = float(np.median(ratios))
            frac = float(np.mean(ratios > 1.0))
            claims.append(
                _claim(
                    "fig13_14_faster_slightly_larger",
                    "13, 14",
                    f"At {hi_sp:g} km/h the responses are slightly larger than at {lo_sp:g} km/h "
                    "(median ratio in (1, 1.5), larger in >= 80 % of the cases).",
                    1.0 < med < 1.5 and frac >= 0.8,
                    median_ratio=med,
                    min_ratio=float(ratios.min()),
                    max_ratio=float(ratios.max()),
                    fraction_larger=frac,
                )
            )
    # Fig. 12: straight-line drift after the shaking
    if fig12:
        r2 = {n: d["drift_r2"] for n, d in fig12.items() if d.get("drift_r2") is not None}
        err = {
            n: abs(d["drift_slope_m_s"] - d["expected_drift_slope_m_s"])
            / abs(d["expected_drift_slope_m_s"])
            for n, d in fig12.items()
            if d.get("drift_r2") is not None
            and "expected_drift_slope_m_s" in d
            and d["expected_drift_slope_m_s"] != 0
        }
        if r2:
            worst = min(r2, key=r2.get)
            max_err = max(err.values()) if err else None
            claims.append(
                _claim(
                    "fig12_drift_straight_line",
                    "12",
                    "After the shaking the relative lateral displacement grows along a straight "
                    "line (R^2 >= 0.98 of a linear fit of Y after the strong motion), because the "
                    "vehicle keeps a yaw angle: the slope is V0 sin psi_end (eq. 6b) within 5 %.",
                    r2[worst] >= 0.98 and (max_err is None or max_err <= 0.05),
                    min_r2=r2[worst],
                    worst=worst,
                    max_slope_rel_error=max_err,
                    per_record=fig12,
                )
            )

    # Figs. 15-17: collapse
    rank = {d["index"]: d for d in ranking}

    def sig(index, resp):
        d = rank.get(index)
        return None if d is None else d["dispersion_ln"].get(resp)

    vr = ("max_lateral_velocity_m_s", "max_yaw_rate_rad_s")
    if sct is not None and sig("pgv", vr[0]) is not None:
        d = ok[(ok["speed_kmh"] == ref) & (ok["record"] != sct)]
        wo = [log_dispersion(d["pgv_transverse_cm_s"], d[r], False)["sigma_ln"] for r in vr]
        with_all = [sig("pgv", r) for r in vr]
        resid = {}
        dd = ok[ok["speed_kmh"] == ref]
        for r in vr:
            fit = log_dispersion(dd["pgv_transverse_cm_s"], dd[r], False)
            pred = fit["intercept"] + fit["slope"] * np.log(dd["pgv_transverse_cm_s"])
            res = np.log(dd[r]) - pred
            for n, g in res.groupby(dd["record"]):
                resid.setdefault(n, []).append(float(np.mean(np.abs(g))))
        mean_res = {n: float(np.mean(v)) for n, v in resid.items()}
        odd = max(mean_res, key=mean_res.get)
        claims.append(
            _claim(
                "fig15_pgv_collapse_except_sct",
                "15",
                "Against PGV the records collapse except SCT (SCT is the outlier, and leaving it "
                "out lowers the dispersion).",
                odd == sct and all(a < b for a, b in zip(wo, with_all, strict=True)),
                outlier=odd,
                mean_abs_ln_residual=mean_res,
                dispersion_ln_without_sct=dict(zip(vr, wo, strict=True)),
                dispersion_ln_all=dict(zip(vr, with_all, strict=True)),
            )
        )
    if all(sig(i, r) is not None for i in ("jma", "pga") for r in vr):
        j = [sig("jma", r) for r in vr]
        p = [sig("pga", r) for r in vr]
        claims.append(
            _claim(
                "fig16_jma_collapse_better_than_pga",
                "16",
                "Against JMA intensity the records collapse (SCT included) better than against "
                "PGA: smaller dispersion for lateral velocity and yaw rate.",
                all(a < b for a, b in zip(j, p, strict=True)),
                dispersion_ln_jma=dict(zip(vr, j, strict=True)),
                dispersion_ln_pga=dict(zip(vr, p, strict=True)),
            )
        )
        col = "max_abs_acc_transverse_m_s2"
        if sig("jma", col) is not None and sig("pga", col) is not None:
            claims.append(
                _claim(
                    "fig17_abs_acc_jma_better_than_pga",
                    "17",
                    "The maximum absolute acceleration collapses against JMA intensity, not "
                    "against PGA.",
                    sig("jma", col) < sig("pga", col),
                    dispersion_ln_jma=sig("jma", col),
                    dispersion_ln_pga=sig("pga", col),
                )
            )
    if ranking and ranking[0]["dispersion_ln_combined"] is not None:
        claims.append(
            _claim(
                "conclusion_jma_best_index",
                "16, 17",
                "JMA instrumental intensity is the best single index of vehicle response "
                "(smallest combined dispersion among PGA, PGV, JMA, SI).",
                ranking[0]["index"] == "jma",
                ranking=[(d["index"], d["dispersion_ln_combined"]) for d in ranking],
            )
        )
    return claims


def drift_line(t: np.ndarray, y: np.ndarray, t_from: float) -> dict:
    """Linear fit of the lateral displacement ``y(t)`` for ``t >= t_from`` (Fig. 12 drift)."""
    m = t >= t_from
    if m.sum() < 10:
        return {"drift_r2": None, "drift_from_s": float(t_from)}
    _, b, r2 = linear_fit(t[m], y[m])
    return {"drift_r2": r2, "drift_slope_m_s": b, "drift_from_s": float(t_from)}


# -- the study -------------------------------------------------------------------------------
def _progress(enabled: bool):
    if not enabled:
        return nullcontext(None)
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        transient=False,
    )


def _si(acc: np.ndarray, dt: float) -> float:
    from quakedrive.intensity import si_value

    return float(si_value(acc, dt))


def run_paper(
    records: Any = None,
    out_dir: str | Path = "paper-out",
    pga_levels: Sequence[float] = DEFAULT_PGA_LEVELS,
    speeds: Sequence[float] = DEFAULT_SPEEDS,
    progress: bool = True,
    *,
    vehicle: Any = "compact",
    seed: int | None = None,
    duration_scale: float = 1.0,
    band: tuple[float, float] = DEFAULT_BAND,
    harmonic_freqs: Sequence[float] = DEFAULT_HARMONIC_FREQS,
    report: bool = True,
    sim_options: dict | None = None,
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
    progress : bool
        A rich progress bar on stderr.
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

    Returns
    -------
    dict
        The summary (also written to ``out_dir/summary.json``).
    """
    from quakedrive import analysis, spectra
    from quakedrive import simulation as sim
    from quakedrive.plots import paper as plots

    levels = _positive_list("pga_levels", pga_levels)
    speeds = _positive_list("speeds", speeds)
    if not (np.isfinite(duration_scale) and duration_scale > 0):
        raise ParameterError("duration_scale", f"must be > 0, got {duration_scale!r}")
    harmonic_freqs = _positive_list("harmonic_freqs", harmonic_freqs)
    sim_options = dict(sim_options or {})
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ParameterError("out_dir", f"cannot create {out}: {err.strerror}") from None
    ref_speed = speeds[0]
    timings: dict[str, float] = {}
    t_all = time.perf_counter()

    recs = load_records(records, seed=seed, duration_scale=duration_scale)
    synthetic = all(r.synthetic for r in recs)
    n_steps = 3 * len(recs) + len(harmonic_freqs) + 2 + len(plots.INDEX_FIGURES)
    figures: dict[str, str] = {}
    tables: dict[str, str] = {}

    def save(fig, stem: str, caption: str) -> None:
        path = out / f"{stem}.png"
        fig.savefig(path, dpi=110)
        figures[stem] = caption

    def table(df: pd.DataFrame, stem: str) -> None:
        df.to_csv(out / f"{stem}.csv", index=False)
        tables[stem] = f"{stem}.csv"

    with _progress(progress) as bar:
        task = bar.add_task("paper study", total=n_steps) if bar is not None else None

        def step(desc: str) -> None:
            if bar is not None:
                bar.update(task, advance=1, description=desc)

        # 1. prepare (band-pass, rotate) at scale 1
        t0 = time.perf_counter()
        for r in recs:
            r.motion = sim.prepare(
                r.gm, pga=None, transverse=r.transverse, azimuth=r.azimuth, band=band, name=r.name
            )
            r.extra["si_transverse_cm_s"] = _si(np.asarray(r.motion.y), r.motion.dt)
            step(f"prepared {r.name}")
        timings["prepare_s"] = time.perf_counter() - t0

        # 2. one batch per record: all PGA levels x speeds
        t0 = time.perf_counter()
        frames = []
        for r in recs:
            pga1 = float(r.motion.pga_transverse_cm_s2)
            scales = [lv / pga1 for lv in levels]
            df = sim.simulate_batch(
                r.motion, scales=scales, speeds_kmh=list(speeds), vehicle=vehicle, **sim_options
            )
            df = df.copy()
            df.insert(0, "record", r.name)
            df.insert(1, "pga_level_cm_s2", _level_of(df["scale"].to_numpy(), scales, levels))
            df["si_transverse_cm_s"] = df["scale"] * r.extra["si_transverse_cm_s"]
            frames.append(df)
            step(f"simulated {r.name} ({len(df)} cases)")
        cases = pd.concat(frames, ignore_index=True)
        timings["batches_s"] = time.perf_counter() - t0

        # 3. Fig. 12 histories at fig12_pga, reference speed
        t0 = time.perf_counter()
        hist12 = {}
        fig12_info: dict[str, dict] = {}
        rows12 = []
        for r in recs:
            f = r.fig12_pga / float(r.motion.pga_transverse_cm_s2)
            res = sim.simulate(
                r.motion.scaled(f), vehicle=vehicle, speed_kmh=ref_speed, **sim_options
            )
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
            fig12_info[r.name] = info
            hist12[f"{r.name} ({r.fig12_pga:g} cm/s$^2$)"] = {"t": t, "v": v, "r": yaw, "Y": Y}
            rows12.append(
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
        timings["fig12_s"] = time.perf_counter() - t0

        # 4. Fig. 4 and Fig. 9
        t0 = time.perf_counter()
        f4 = np.geomspace(0.1, 30.0, 400)
        mag = np.abs(analysis.vertical_transfer(vehicle, f4))
        fpk = float(analysis.peak_frequency(vehicle))
        fig4 = {"peak_frequency_hz": fpk}
        step("Fig. 4")
        fig9 = analysis.harmonic_response(
            vehicle,
            ref_speed,
            harmonic_freqs,
            amplitude_cm_s2=HARMONIC_AMPLITUDE,
            progress=lambda: step("Fig. 9 harmonic"),
        )
        closed = float(analysis.bicycle_low_frequency_ratio(vehicle, ref_speed))
        fl = np.geomspace(min(harmonic_freqs), max(harmonic_freqs), 200)
        lin = analysis.bicycle_frequency_response(vehicle, ref_speed, fl)
        lin = {
            "frequency_hz": fl,
            "amplitude_ratio": np.abs(lin),
            "phase_delay_deg": analysis.phase_delay_deg(lin),
        }
        timings["fig4_fig9_s"] = time.perf_counter() - t0

        # 5. Fig. 11 spectra (transverse component scaled to 300 cm/s2)
        t0 = time.perf_counter()
        per = np.asarray(FIG11_PERIODS)
        rows11 = []
        for r in recs:
            y = np.asarray(r.motion.y) * (FIG11_PGA / float(r.motion.pga_transverse_cm_s2))
            sp = spectra.response_spectrum(y, r.motion.dt, per, DAMPING)
            rows11.append(
                pd.DataFrame(
                    {
                        "record": r.name,
                        "period_s": per,
                        "frequency_hz": 1.0 / per,
                        "sa_cm_s2": np.asarray(sp.sa_cm_s2),
                    }
                )
            )
        timings["fig11_s"] = time.perf_counter() - t0

        # 6. claims and ranking
        roles = {r.name: r.role for r in recs}
        ranking = im_ranking(cases, ref_speed)
        claims = evaluate_claims(
            cases=cases,
            roles=roles,
            speeds=speeds,
            ranking=ranking,
            fig4=fig4,
            fig9=fig9,
            fig9_closed_form=closed,
            fig12=fig12_info,
            fig11=pd.concat(rows11, ignore_index=True),
        )

        # 7. figures and tables
        t0 = time.perf_counter()
        label = " (synthetic)" if synthetic else ""
        from quakedrive.plots import vehicle as vplots

        table(pd.DataFrame({"frequency_hz": f4, "magnitude": mag}), "fig04_transfer")
        save(
            vplots.fig4_transfer(f4, mag, fpk),
            "fig04_transfer",
            f"Fig. 4: transfer function |z2/z_in| of the vertical model (eq. 7); "
            f"peak {fpk:.2f} Hz.",
        )
        f9 = fig9.copy()
        f9["bicycle_low_frequency_ratio"] = closed
        table(f9, "fig09_harmonic")
        save(
            vplots.fig9_harmonic(
                fig9["frequency_hz"], fig9["amplitude_ratio"], fig9["phase_delay_deg"], lin
            ),
            "fig09_harmonic",
            f"Fig. 9: amplitude ratio and phase delay of the absolute transverse acceleration "
            f"under harmonic transverse ground acceleration ({HARMONIC_AMPLITUDE:g} cm/s2, "
            f"{ref_speed:g} km/h); grey: linear bicycle model, low-frequency limit {closed:.3f}.",
        )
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
            plots.fig10_inputs(rows10),
            "fig10_inputs",
            f"Fig. 10: transverse ground acceleration as recorded, band-passed "
            f"{band[0]:g}-{band[1]:g} Hz{label}.",
        )
        d11 = pd.concat(rows11, ignore_index=True)
        table(d11, "fig11_spectra")
        save(
            plots.fig11_spectra(d11),
            "fig11_spectra",
            f"Fig. 11: 5 %-damped absolute acceleration response spectra of the transverse "
            f"components scaled to PGA = {FIG11_PGA:g} cm/s2, against frequency 1/T{label}.",
        )
        table(pd.concat(rows12, ignore_index=True), "fig12_response")
        save(
            vplots.fig12_response(hist12),
            "fig12_response",
            f"Fig. 12: relative lateral velocity, yaw rate and relative lateral displacement at "
            f"{ref_speed:g} km/h, each record at its Fig. 12 PGA{label}.",
        )
        table(cases.drop(columns=["lateral_displacement_envelope_m"], errors="ignore"), "cases")
        for stem, spec in plots.INDEX_FIGURES.items():
            cols = ["record", "speed_kmh"]
            cols += list(dict.fromkeys(c for pair in spec["pairs"] for c in pair))
            d = cases if spec["all_speeds"] else cases[cases["speed_kmh"] == ref_speed]
            table(d[cols], stem)
            save(
                plots.fig_vs_index(d, spec, speeds if spec["all_speeds"] else (ref_speed,)),
                stem,
                spec["caption"].format(speed=ref_speed) + label + ".",
            )
            step(f"figure {stem}")
        timings["figures_s"] = time.perf_counter() - t0
        step("done")

    timings["total_s"] = time.perf_counter() - t_all
    summary = {
        "synthetic": synthetic,
        "settings": {
            "pga_levels_cm_s2": list(levels),
            "speeds_kmh": list(speeds),
            "reference_speed_kmh": ref_speed,
            "vehicle": vehicle
            if isinstance(vehicle, str)
            else str(getattr(vehicle, "name", "custom")),
            "band_hz": list(band),
            "harmonic_freqs_hz": list(harmonic_freqs),
            "harmonic_amplitude_cm_s2": HARMONIC_AMPLITUDE,
            "fig11_pga_cm_s2": FIG11_PGA,
            "fig11_damping": DAMPING,
            "seed": recs[0].extra.get("seed") if synthetic else None,
            "duration_scale": duration_scale if synthetic else None,
            "sim_options": sim_options,
            "im_fit": "ln R on ln IM (PGA, PGV, SI) or on I (JMA); sigma = sqrt(SSR/(n-2))",
            "records_measures": "as applied at scale 1: band-passed, rotated, not scaled; per "
            "level in cases.csv",
        },
        "records": [
            {
                "name": r.name,
                "files": r.files,
                "synthetic": r.synthetic,
                "role": r.role,
                "transverse": r.transverse,
                "azimuth_deg": float(r.motion.azimuth_deg),
                "dt_s": float(r.motion.dt),
                "duration_s": float((len(r.motion.y) - 1) * r.motion.dt),
                "fig12_pga_cm_s2": r.fig12_pga,
                "pga_transverse_cm_s2": float(r.motion.pga_transverse_cm_s2),
                "pgv_transverse_cm_s": float(r.motion.pgv_transverse_cm_s),
                "jma_intensity": float(r.motion.jma_intensity),
                "si_transverse_cm_s": r.extra["si_transverse_cm_s"],
                **({"model": r.extra["model"]} if "model" in r.extra else {}),
            }
            for r in recs
        ],
        "cases": {
            "n": int(len(cases)),
            "status_counts": {str(k): int(v) for k, v in cases["status"].value_counts().items()},
        },
        "fig4": fig4,
        "fig9": {
            "closed_form_low_frequency_ratio": closed,
            "frequency_hz": fig9["frequency_hz"].tolist(),
            "amplitude_ratio": fig9["amplitude_ratio"].tolist(),
            "phase_delay_deg": fig9["phase_delay_deg"].tolist(),
        },
        "fig12": fig12_info,
        "im_ranking": ranking,
        "claims": claims,
        "claims_hold": int(sum(c["holds"] is True for c in claims)),
        "claims_fail": int(sum(c["holds"] is False for c in claims)),
        "outputs": {
            "out_dir": str(out),
            "figures": {f"{k}.png": v for k, v in figures.items()},
            "tables": sorted(f"{k}.csv" for k in tables),
        },
        "timings_s": timings,
    }
    from quakedrive.cli.common import to_jsonable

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
