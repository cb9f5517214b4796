"""Fit the paper's simplified Magic Formula (Eqs. 8-10) and trail law to real tyre data.

Input: a Pac2002 / MF-Tyre 5.x property file (``.tir``, :func:`read_tir`) evaluated with the full
pure-slip formulas at zero camber (:func:`pac2002_fy`, :func:`pac2002_fx`, :func:`pac2002_mz`,
after Pacejka, *Tire and Vehicle Dynamics*, 2nd ed. 2006, sec. 4.3.2, and the MSC ADAMS/Tire
PAC2002 documentation), or a measured table of Fy(alpha, Fz), Fx(kappa, Fz), Mz
(:func:`read_table`).  Output (:func:`fit_tyre`): the coefficients a1-a4, C_y, E_y (Eq. 9),
b1-b5, C_x, E_x (Eq. 10) with the load in kgf (``docs/model.md``), and the trail law
t(beta) = t0 (1 - |beta|/beta0) of :func:`quakedrive.tyre.pneumatic_trail`, fitted by least
squares over a load range, with the residuals (RMS and max, in N and as % of the peak force).

The simplified formula has no shifts and a load-independent curvature E; a ``.tir`` curve is
therefore fitted through its odd part, Y(alpha) = (Fy(-alpha) - Fy(alpha)) / 2 (the shifts
S_H, S_V and the sign-dependent curvature p_Ey3 of Pac2002 are even and drop out).  Signs: the
``.tir`` and the table use ISO/TYDEX axes (Fy < 0 for alpha > 0), as :func:`tyre.lateral_force`.

Example
-------
>>> fit = fit_tyre("Sedan_Pac02Tire.tir", load_range_n=(2000.0, 8000.0))  # doctest: +SKIP
>>> fit.coefficients["a3"], fit.residuals["lateral_rms_n"]                    # doctest: +SKIP
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from quakedrive.errors import InputError, ParameterError
from quakedrive.tyre import G, lateral_force, longitudinal_force, self_aligning_torque

#: Slip ranges of the fit: |alpha| <= 0.3 rad (17 deg), 0 <= kappa <= 0.3.
ALPHA_MAX_RAD = 0.3
KAPPA_MAX = 0.3
N_SLIP = 61
N_LOADS = 7
#: Keys a .tir file must give (others default to 0, scaling factors LXXX to 1).
REQUIRED_TIR = (("VERTICAL", "FNOMIN"), ("DIMENSION", "UNLOADED_RADIUS"))
SCALING = "SCALING_COEFFICIENTS"


# ---------------------------------------------------------------------------- .tir reading
@dataclass
class TirFile:
    """A parsed ``.tir`` file: ``sections[SECTION][KEY]`` -> float or str, and where."""

    path: Path
    sections: dict[str, dict[str, float | str]]
    lines: dict[tuple[str, str], int] = field(default_factory=dict)

    def value(self, section: str, key: str, default: float | None = 0.0) -> float:
        """The number ``section.key``; ``default`` if absent (None: required)."""
        v = self.sections.get(section, {}).get(key)
        if v is None:
            if default is None:
                raise InputError(self.path, f"missing [{section}] {key}", key=key)
            return float(default)
        if not isinstance(v, float):
            raise InputError(
                self.path,
                f"[{section}] {key} must be a number, got {v!r}",
                line=self.lines.get((section, key)),
                key=key,
            )
        return v

    def coef(self, key: str) -> float:
        """A Magic Formula coefficient from any coefficient section (0 if absent)."""
        for sec in self.sections:
            if sec.endswith("_COEFFICIENTS") and sec != SCALING and key in self.sections[sec]:
                return self.value(sec, key)
        return 0.0

    def scale(self, key: str) -> float:
        """A scaling factor (1 if absent)."""
        return self.value(SCALING, key, 1.0)


def read_tir(path: str | Path) -> TirFile:
    """Read the ``[SECTION]`` / ``KEY = value $comment`` lines of a ``.tir`` file.

    ``$`` and ``!`` start comments; ``{...}`` headers and the numeric rows of table sections
    (``[SHAPE]``) are skipped.  Units must be SI (meter, newton, radian, second).

    Raises
    ------
    InputError
        Naming the file and line of a line that is not ``KEY = value``, of a bad number, or a
        missing/non-SI unit or required key.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except (UnicodeDecodeError, IsADirectoryError, OSError) as err:
        raise InputError(path, f"cannot read a .tir file: {err}") from None
    sections: dict[str, dict[str, float | str]] = {}
    lines: dict[tuple[str, str], int] = {}
    sec = None
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("$", 1)[0].strip()
        if not line or line.startswith("!"):
            continue
        if line.startswith("[") and line.endswith("]"):
            sec = line[1:-1].strip().upper()
            sections.setdefault(sec, {})
            continue
        if sec is None:
            raise InputError(path, f"expected a [SECTION] header, got {line!r}", line=n)
        if "=" not in line:
            if line.startswith("{") or _is_numeric_row(line):
                continue  # table header or row ([SHAPE])
            raise InputError(path, f"expected KEY = value, got {line!r}", line=n)
        key, val = (s.strip() for s in line.split("=", 1))
        key = key.upper()
        if val.startswith("'") or val.startswith('"'):
            sections[sec][key] = val.strip("'\" ")
        else:
            try:
                sections[sec][key] = float(val)
            except ValueError:
                raise InputError(path, f"{key}: expected a number, got {val!r}", line=n) from None
            if not math.isfinite(sections[sec][key]):
                raise InputError(path, f"{key}: must be finite, got {val!r}", line=n)
        lines[(sec, key)] = n
    if not sections:
        raise InputError(path, "no [SECTION] found: not a .tir file")
    tir = TirFile(path, sections, lines)
    units = sections.get("UNITS", {})
    for key, want in (("LENGTH", "meter"), ("FORCE", "newton"), ("ANGLE", "radian")):
        got = str(units.get(key, want)).lower()
        if got != want:
            raise InputError(
                path,
                f"[UNITS] {key} = {got!r}: only SI .tir files ({want!r}) are read",
                line=lines.get(("UNITS", key)),
                key=key,
            )
    for s, k in REQUIRED_TIR:
        if tir.value(s, k, None) <= 0:
            raise InputError(path, f"[{s}] {k} must be > 0", line=lines.get((s, k)), key=k)
    return tir


def _is_numeric_row(line: str) -> bool:
    try:
        [float(x) for x in line.split()]
    except ValueError:
        return False
    return True


# ------------------------------------------------------------------ Pac2002 pure slip, gamma=0
def _dfz(tir: TirFile, fz):
    fz0 = tir.value("VERTICAL", "FNOMIN") * tir.scale("LFZO")
    return fz0, (np.asarray(fz, dtype=float) - fz0) / fz0


def _mf(b, c, d, e, x):
    bx = b * x
    return d * np.sin(c * np.arctan(bx - e * (bx - np.arctan(bx))))


def pac2002_fy(tir: TirFile, alpha, fz) -> np.ndarray:
    """Pure lateral force Fy0 [N] at slip angle ``alpha`` [rad], load ``fz`` [N], camber 0.

    Pac2002: S_Hy = (p_Hy1 + p_Hy2 dfz) l_Hy; S_Vy = Fz (p_Vy1 + p_Vy2 dfz) l_Vy l_muy;
    C = p_Cy1 l_Cy; mu_y = (p_Dy1 + p_Dy2 dfz) l_muy; D = mu_y Fz;
    E = (p_Ey1 + p_Ey2 dfz)(1 - p_Ey3 sgn(alpha_y)) l_Ey;
    K = p_Ky1 F'z0 sin(2 arctan(Fz / (p_Ky2 F'z0))) l_Ky; B = K / (C D); with
    F'z0 = FNOMIN l_Fz0 and dfz = (Fz - F'z0) / F'z0.
    """
    shy, svy, c, d, e0, k = _lateral_parts(tir, fz)
    ay = np.asarray(alpha, dtype=float) + shy
    e = np.minimum(e0 * (1.0 - tir.coef("PEY3") * np.sign(ay)) * tir.scale("LEY"), 1.0)
    return _mf(k / (c * d), c, d, e, ay) + svy


def _lateral_parts(t: TirFile, fz):
    """S_Hy, S_Vy, C_y, D_y, p_Ey1 + p_Ey2 dfz and K_y of Pac2002 at camber 0 (arrays)."""
    fz0, dfz = _dfz(t, fz)
    fz = np.asarray(fz, dtype=float)
    shy = (t.coef("PHY1") + t.coef("PHY2") * dfz) * t.scale("LHY")
    svy = fz * (t.coef("PVY1") + t.coef("PVY2") * dfz) * t.scale("LVY") * t.scale("LMUY")
    c = t.coef("PCY1") * t.scale("LCY")
    d = (t.coef("PDY1") + t.coef("PDY2") * dfz) * t.scale("LMUY") * fz
    e0 = t.coef("PEY1") + t.coef("PEY2") * dfz
    k = t.coef("PKY1") * fz0 * np.sin(2.0 * np.arctan(fz / (t.coef("PKY2") * fz0))) * t.scale("LKY")
    return shy, svy, c, d, e0, k


def pac2002_fx(tir: TirFile, kappa, fz) -> np.ndarray:
    """Pure longitudinal force Fx0 [N] at slip ratio ``kappa`` [-], load ``fz`` [N], camber 0.

    S_Hx = (p_Hx1 + p_Hx2 dfz) l_Hx; S_Vx = Fz (p_Vx1 + p_Vx2 dfz) l_Vx l_mux; C = p_Cx1 l_Cx;
    D = (p_Dx1 + p_Dx2 dfz) l_mux Fz; E = (p_Ex1 + p_Ex2 dfz + p_Ex3 dfz^2)(1 - p_Ex4 sgn k) l_Ex;
    K = Fz (p_Kx1 + p_Kx2 dfz) exp(p_Kx3 dfz) l_Kx; B = K / (C D).
    """
    t = tir
    _, dfz = _dfz(t, fz)
    fz = np.asarray(fz, dtype=float)
    kx = np.asarray(kappa, dtype=float) + (t.coef("PHX1") + t.coef("PHX2") * dfz) * t.scale("LHX")
    svx = fz * (t.coef("PVX1") + t.coef("PVX2") * dfz) * t.scale("LVX") * t.scale("LMUX")
    c = t.coef("PCX1") * t.scale("LCX")
    d = (t.coef("PDX1") + t.coef("PDX2") * dfz) * t.scale("LMUX") * fz
    e = t.coef("PEX1") + t.coef("PEX2") * dfz + t.coef("PEX3") * dfz**2
    e = np.minimum(e * (1.0 - t.coef("PEX4") * np.sign(kx)) * t.scale("LEX"), 1.0)
    k = fz * (t.coef("PKX1") + t.coef("PKX2") * dfz) * np.exp(t.coef("PKX3") * dfz) * t.scale("LKX")
    return _mf(k / (c * d), c, d, e, kx) + svx


def pac2002_mz(tir: TirFile, alpha, fz) -> np.ndarray:
    """Pure aligning torque Mz0 = -t Fy0 + Mzr [N m], camber 0.

    Trail t = D_t cos(C_t arctan(B_t a_t - E_t (B_t a_t - arctan B_t a_t))) cos(alpha) with
    a_t = alpha + q_Hz1 + q_Hz2 dfz, B_t = (q_Bz1 + q_Bz2 dfz + q_Bz3 dfz^2) l_Ky/l_muy,
    C_t = q_Cz1, D_t = Fz (q_Dz1 + q_Dz2 dfz) R0/F'z0 l_t,
    E_t = (q_Ez1 + q_Ez2 dfz + q_Ez3 dfz^2)(1 + q_Ez4 (2/pi) arctan(B_t C_t a_t)) <= 1;
    residual torque Mzr = D_r cos(arctan(B_r a_r)) cos(alpha), a_r = alpha + S_Hy + S_Vy/K_y,
    B_r = q_Bz9 l_Ky/l_muy + q_Bz10 B_y C_y, D_r = Fz R0 (q_Dz6 + q_Dz7 dfz) l_res l_muy.
    """
    t = tir
    fz0, dfz = _dfz(t, fz)
    fz = np.asarray(fz, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    r0 = t.value("DIMENSION", "UNLOADED_RADIUS")
    lky_lmuy = t.scale("LKY") / t.scale("LMUY")
    at = alpha + t.coef("QHZ1") + t.coef("QHZ2") * dfz
    bt = (t.coef("QBZ1") + t.coef("QBZ2") * dfz + t.coef("QBZ3") * dfz**2) * lky_lmuy
    ct = t.coef("QCZ1")
    dt = fz * (t.coef("QDZ1") + t.coef("QDZ2") * dfz) * r0 / fz0 * t.scale("LTR")
    et = t.coef("QEZ1") + t.coef("QEZ2") * dfz + t.coef("QEZ3") * dfz**2
    et = np.minimum(et * (1.0 + t.coef("QEZ4") * (2.0 / np.pi) * np.arctan(bt * ct * at)), 1.0)
    trail = dt * np.cos(ct * np.arctan(bt * at - et * (bt * at - np.arctan(bt * at))))
    trail = trail * np.cos(alpha)
    shy, svy, cy, dy, _, ky = _lateral_parts(t, fz)  # the residual torque's shift, slope
    ar = alpha + shy + svy / ky
    br = t.coef("QBZ9") * lky_lmuy + t.coef("QBZ10") * (ky / (cy * dy)) * cy
    dr = fz * r0 * (t.coef("QDZ6") + t.coef("QDZ7") * dfz) * t.scale("LRES") * t.scale("LMUY")
    mzr = dr * np.cos(np.arctan(br * ar)) * np.cos(alpha)
    return -trail * pac2002_fy(tir, alpha, fz) + mzr


# ---------------------------------------------------------------------------- the data set
@dataclass
class TyreData:
    """Force samples to fit: pure lateral (alpha [rad], Fz [N], Fy [N], Mz [N m] or NaN) and
    pure longitudinal (kappa [-], Fz [N], Fx [N]); ISO signs (Fy < 0 for alpha > 0)."""

    alpha: np.ndarray
    fz_lat: np.ndarray
    fy: np.ndarray
    mz: np.ndarray
    kappa: np.ndarray
    fz_long: np.ndarray
    fx: np.ndarray
    source: str


def tir_samples(tir: TirFile, load_range_n: tuple[float, float]) -> TyreData:
    """Odd parts of Fy, Mz (alpha in [0, 0.3] rad) and Fx (kappa in [0, 0.3]) of a ``.tir``
    at :data:`N_LOADS` loads spanning ``load_range_n`` [N]."""
    lo, hi = _check_range(load_range_n, tir)
    loads = np.linspace(lo, hi, N_LOADS)
    a = np.linspace(0.0, ALPHA_MAX_RAD, N_SLIP)
    k = np.linspace(0.0, KAPPA_MAX, N_SLIP)
    aa, fa = (x.ravel() for x in np.meshgrid(a, loads))
    kk, fk = (x.ravel() for x in np.meshgrid(k, loads))
    fy = 0.5 * (pac2002_fy(tir, aa, fa) - pac2002_fy(tir, -aa, fa))
    mz = 0.5 * (pac2002_mz(tir, aa, fa) - pac2002_mz(tir, -aa, fa))
    fx = 0.5 * (pac2002_fx(tir, kk, fk) - pac2002_fx(tir, -kk, fk))
    return TyreData(aa, fa, fy, mz, kk, fk, fx, str(tir.path))


def _check_range(load_range_n, tir: TirFile | None = None) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in load_range_n)
    except (TypeError, ValueError):
        raise ParameterError(
            "load_range_n", f"expected (low, high) [N], got {load_range_n!r}"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise ParameterError("load_range_n", f"need 0 < low < high [N], got {lo:g}, {hi:g}")
    if tir is not None:
        fmin = tir.value("VERTICAL_FORCE_RANGE", "FZMIN", 0.0)
        fmax = tir.value("VERTICAL_FORCE_RANGE", "FZMAX", math.inf)
        if lo < fmin or hi > fmax:
            raise ParameterError(
                "load_range_n",
                f"{lo:g}-{hi:g} N is outside the file's valid loads {fmin:g}-{fmax:g} N "
                "(FZMIN-FZMAX of [VERTICAL_FORCE_RANGE])",
            )
    return lo, hi


TABLE_COLUMNS = ("fz_n", "slip_angle_rad", "fy_n", "mz_n_m", "slip_ratio", "fx_n")


def read_table(path: str | Path) -> TyreData:
    """A CSV table with a header naming some of :data:`TABLE_COLUMNS`.

    Rows with ``slip_angle_rad`` and ``fy_n`` (and optionally ``mz_n_m``) are lateral samples,
    rows with ``slip_ratio`` and ``fx_n`` longitudinal; every row needs ``fz_n`` > 0.  Empty
    cells are allowed.  Forces in ISO axes, as :func:`quakedrive.tyre.lateral_force` returns.
    """
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(path, f"cannot read the table: {err}") from None
    if not rows:
        raise InputError(path, "empty table")
    head = [h.strip() for h in rows[0]]
    bad = [h for h in head if h not in TABLE_COLUMNS]
    if bad or "fz_n" not in head:
        raise InputError(
            path,
            f"header must name fz_n and some of {', '.join(TABLE_COLUMNS)}, got {head}",
            line=1,
        )
    cols: dict[str, list[float]] = {h: [] for h in TABLE_COLUMNS}
    for n, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        if len(row) != len(head):
            raise InputError(path, f"expected {len(head)} cells, got {len(row)}", line=n)
        vals = dict.fromkeys(TABLE_COLUMNS, math.nan)
        for h, c in zip(head, row, strict=True):
            try:
                vals[h] = float(c) if c.strip() else math.nan
            except ValueError:
                raise InputError(path, f"{h}: expected a number, got {c!r}", line=n) from None
        if not vals["fz_n"] > 0:
            raise InputError(path, f"fz_n must be > 0 [N], got {vals['fz_n']}", line=n)
        for h in TABLE_COLUMNS:
            cols[h].append(vals[h])
    c = {h: np.asarray(v, dtype=float) for h, v in cols.items()}
    lat = np.isfinite(c["slip_angle_rad"]) & np.isfinite(c["fy_n"])
    lon = np.isfinite(c["slip_ratio"]) & np.isfinite(c["fx_n"])
    if not lat.any():
        raise InputError(path, "no lateral rows (slip_angle_rad and fy_n)")
    return TyreData(
        c["slip_angle_rad"][lat],
        c["fz_n"][lat],
        c["fy_n"][lat],
        c["mz_n_m"][lat],
        c["slip_ratio"][lon],
        c["fz_n"][lon],
        c["fx_n"][lon],
        str(path),
    )


# ---------------------------------------------------------------------------- the fit
@dataclass
class TyreFit:
    """Fitted coefficients (a :class:`quakedrive.vehicle.Tyre` table, load in kgf) and the
    residuals of the fit against the data (N, N m and % of the data's peak)."""

    coefficients: dict[str, float | str]
    residuals: dict[str, float]
    load_range_n: tuple[float, float]
    source: str

    def to_dict(self) -> dict:
        return {
            "source": self.source,
            "load_range_n": list(self.load_range_n),
            "alpha_max_rad": ALPHA_MAX_RAD,
            "kappa_max": KAPPA_MAX,
            "coefficients": dict(self.coefficients),
            "residuals": dict(self.residuals),
        }


def _vec(f):
    return np.vectorize(f, otypes=[float])


_FY = _vec(lateral_force)
_FX = _vec(longitudinal_force)
_SAT = _vec(self_aligning_torque)


def simplified_fy(alpha, fz_n, a1, a2, a3, a4, c, e) -> np.ndarray:
    """Eqs. (8)-(9) over arrays [N] (:func:`quakedrive.tyre.lateral_force`, W in kgf)."""
    return _FY(alpha, fz_n, a1, a2, a3, a4, c, e, 0)


def simplified_fx(kappa, fz_n, b1, b2, b3, b4, b5, c, e) -> np.ndarray:
    """Eqs. (8), (10) over arrays [N] (:func:`quakedrive.tyre.longitudinal_force`)."""
    return _FX(kappa, fz_n, b1, b2, b3, b4, b5, c, e, 0)


def _stats(res: np.ndarray, ref: np.ndarray, name: str, unit: str) -> dict[str, float]:
    peak = float(np.max(np.abs(ref)))
    rms, mx = float(np.sqrt(np.mean(res**2))), float(np.max(np.abs(res)))
    return {
        f"{name}_rms_{unit}": rms,
        f"{name}_max_{unit}": mx,
        f"{name}_peak_{unit}": peak,
        f"{name}_rms_percent_of_peak": 100.0 * rms / peak,
        f"{name}_max_percent_of_peak": 100.0 * mx / peak,
    }


def _guess_mu_and_stiffness(slip, fz, force):
    """Per load: the peak |F| / Fz and the small-slip slope |dF/dslip| (initial values)."""
    mus, ks, ws = [], [], []
    for w in np.unique(fz):
        m = fz == w
        s, f = np.abs(slip[m]), np.abs(force[m])
        order = np.argsort(s)
        s, f = s[order], f[order]
        small = s > 0
        if small.sum() < 2:
            continue
        mus.append(f.max() / w)
        ks.append(f[small][0] / s[small][0])
        ws.append(w / G)
    return np.array(ws), np.array(mus), np.array(ks)


def _fit_lateral(d: TyreData) -> tuple[dict, np.ndarray]:
    y = -d.fy / G  # Y(beta) [kgf]
    w, mu, k = _guess_mu_and_stiffness(d.alpha, d.fz_lat, d.fy)
    a1, a2 = np.polyfit(w, mu, 1) if w.size > 1 else (0.0, mu[0])
    a4 = max(float(w[np.argmax(k)]) if w.size else 500.0, 1e-3)
    a3 = float(np.max(k)) / G

    def res(x):
        return -simplified_fy(d.alpha, d.fz_lat, *x) / G - y

    x0 = [a1, a2, a3, a4, 1.3, 0.0]
    lo, hi = [-np.inf, 1e-6, 1e-6, 1e-6, 1.0001, -20.0], [np.inf, np.inf, np.inf, np.inf, 2.0, 0.99]
    x0 = np.clip(x0, np.array(lo) + 1e-9, np.array(hi) - 1e-9)
    sol = least_squares(res, x0, bounds=(lo, hi), x_scale="jac", xtol=1e-12, ftol=1e-12)
    names = ("a1", "a2", "a3", "a4", "c_lat", "e_lat")
    return dict(zip(names, map(float, sol.x), strict=True)), sol.fun * G


def _fit_longitudinal(d: TyreData) -> tuple[dict, np.ndarray]:
    x_ = d.fx / G  # Fx = Y(s) [kgf], positive for driving slip
    w, mu, k = _guess_mu_and_stiffness(d.kappa, d.fz_long, d.fx)
    b1, b2 = np.polyfit(w, mu, 1) if w.size > 1 else (0.0, mu[0])
    b4 = float(np.median(k / G / w))  # BCD ~ b4 W

    def res(x):
        return simplified_fx(d.kappa, d.fz_long, *x) / G - x_

    x0 = [b1, b2, 0.0, b4, 0.0, 1.65, 0.0]
    lo = [-np.inf, 1e-6, -np.inf, 1e-6, -np.inf, 1.0001, -20.0]
    hi = [np.inf, np.inf, np.inf, np.inf, np.inf, 2.5, 0.99]
    sol = least_squares(res, x0, bounds=(lo, hi), x_scale="jac", xtol=1e-12, ftol=1e-12)
    names = ("b1", "b2", "b3", "b4", "b5", "c_long", "e_long")
    return dict(zip(names, map(float, sol.x), strict=True)), sol.fun * G


def _fit_trail(d: TyreData, lat: dict) -> tuple[dict, np.ndarray]:
    m = np.isfinite(d.mz)
    alpha, fz, mz = d.alpha[m], d.fz_lat[m], d.mz[m]
    yfit = -simplified_fy(
        alpha, fz, lat["a1"], lat["a2"], lat["a3"], lat["a4"], lat["c_lat"], lat["e_lat"]
    )
    small = (np.abs(alpha) > 0) & (np.abs(alpha) < 0.02)
    t0 = float(np.median(mz[small] / yfit[small])) if small.any() else 0.03
    t0 = min(max(t0, 1e-4), 0.5)

    def res(x):
        return _SAT(alpha, yfit, x[0], x[1]) - mz

    sol = least_squares(res, [t0, 0.15], bounds=([0.0, 1e-3], [1.0, 1.5]), xtol=1e-12)
    return {"trail_t0": float(sol.x[0]), "trail_beta0": float(sol.x[1])}, sol.fun


def fit_tyre(
    source: str | Path | TirFile | TyreData,
    load_range_n: tuple[float, float] | None = None,
) -> TyreFit:
    """Least-squares fit of the simplified Magic Formula and trail law to a tyre.

    Parameters
    ----------
    source : path, TirFile or TyreData
        A ``.tir`` file (evaluated by :func:`pac2002_fy`, ``_fx``, ``_mz`` at
        :data:`N_LOADS` loads and slips up to :data:`ALPHA_MAX_RAD`, :data:`KAPPA_MAX`) or a
        table (``.csv``, :func:`read_table`).
    load_range_n : (float, float)
        Tyre loads [N] to fit over (required for a ``.tir``; a table's own loads otherwise).

    Returns
    -------
    TyreFit
        ``coefficients``: a1 [1/kgf], a2 [-], a3 [kgf/rad], a4 [kgf], c_lat, e_lat, b1..b5,
        c_long, e_long, load_unit ``"kgf"``, trail_t0 [m], trail_beta0 [rad]; ``residuals``:
        ``lateral_*_n``, ``longitudinal_*_n``, ``aligning_*_n_m`` (RMS, max, peak, % of peak).
        Longitudinal keys are absent when the data have no Fx, trail keys when no Mz (the
        trail is then not fitted).
    """
    if isinstance(source, (str, Path)):
        p = Path(source)
        source = read_table(p) if p.suffix.lower() in (".csv", ".txt") else read_tir(p)
    if isinstance(source, TirFile):
        if load_range_n is None:
            raise ParameterError("load_range_n", "give the load range [N] to fit a .tir over")
        data = tir_samples(source, load_range_n)
    else:
        data = source
    lo, hi = float(np.min(data.fz_lat)), float(np.max(data.fz_lat))
    coef: dict[str, float | str] = {}
    lat, r_lat = _fit_lateral(data)
    coef.update(lat)
    resid = _stats(r_lat, data.fy, "lateral", "n")
    if data.kappa.size:
        lon, r_lon = _fit_longitudinal(data)
        coef.update(lon)
        resid |= _stats(r_lon, data.fx, "longitudinal", "n")
    coef["load_unit"] = "kgf"
    if np.isfinite(data.mz).any():
        trail, r_mz = _fit_trail(data, lat)
        coef.update(trail)
        resid |= _stats(r_mz, data.mz[np.isfinite(data.mz)], "aligning", "n_m")
    return TyreFit(coef, resid, (lo, hi), data.source)
