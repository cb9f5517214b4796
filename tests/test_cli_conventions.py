"""The CLI conventions, checked on every registered command (``quakedrive.cli.COMMANDS``).

Every command: ``--help`` exits 0 and shows an example; ``--json`` prints exactly one JSON
object on stdout with no NaN/Infinity and units in its keys; bad input exits with code 3 and one
stderr line naming the file or option, never a traceback; usage errors exit with code 2.

The inputs are small and made here: synthetic text records written with numpy (10 s at
dt = 0.01 s), one tiny sweep (2 records x 2 PGA levels x 1 speed) for fragility/closure.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from quakedrive.cli import COMMANDS, main

DT = 0.01
N = 1000  # 10 s
TEXT = ["--columns", "time,NS,EW,UD", "--units", "cm/s2"]

#: Suffixes that name a unit in a JSON key.
UNIT_SUFFIXES = (
    "_cm_s2",
    "_m_s2",
    "_cm_s",
    "_m_s",
    "_rad_s",
    "_cm",
    "_m",
    "_rad",
    "_deg",
    "_hz",
    "_s",
    "_kmh",
    "_n",
    "_kg",
)
#: Words that name a dimensional quantity: a numeric key holding one needs a unit suffix
#: (or is a ratio / fraction / count, which is dimensionless).
DIMENSIONAL_WORDS = (
    "pga",
    "pgv",
    "pgd",
    "speed",
    "velocity",
    "displacement",
    "acc",
    "yaw_rate",
    "period",
    "frequency",
    "freq",
    "duration",
    "dt",
    "time",
    "amplitude",
    "load",
    "angle",
    "azimuth",
)
DIMENSIONLESS_SUFFIXES = ("_ratio", "_fraction", "_per_100", "_factor", "_scale", "_r2", "_count")
#: Bare quantity names that are allowed only next to a "unit" key in the same object.
NEEDS_UNIT_FIELD = ("median", "threshold", "thresholds", "grid")

#: Keys (with units) that each command's --json must contain, at the top level or nested.
KNOWN_KEYS = {
    "info": ["dt_s", "duration_s", "pga_cm_s2", "pgv_cm_s", "pgd_cm", "si_cm_s", "arias_m_s"],
    "spectrum": ["dt_s", "period_s", "sa_cm_s2", "psa_cm_s2", "sv_cm_s", "sd_cm"],
    "transfer": ["frequency_hz", "phase_deg", "peak_frequency_hz"],
    "harmonic": ["speed_kmh", "amplitude_cm_s2", "frequency_hz", "phase_delay_deg"],
    "run": [
        "pga_transverse_cm_s2",
        "pgv_transverse_cm_s",
        "max_lateral_velocity_m_s",
        "max_yaw_rate_rad_s",
        "max_lateral_displacement_m",
        "max_abs_acc_transverse_m_s2",
        "min_tyre_load_n",
        "speed_kmh",
    ],
    "paper": ["pga_levels_cm_s2", "speeds_kmh", "peak_frequency_hz", "pga_transverse_cm_s2"],
    "sweep": ["max_lateral_velocity_m_s", "max_yaw_rate_rad_s", "elapsed_s"],
    "fragility": ["sigma_ln", "median", "unit", "response_column"],
    "closure": ["target_missed_fraction", "needless_per_100", "unit", "auc"],
    "vehicles": ["mass_kg", "cg_height_m", "static_stability_factor", "lateral_limit_m_s2"],
    "tyre-fit": ["load_range_n", "lateral_rms_n", "aligning_rms_n_m", "alpha_max_rad"],
    "viaduct": [
        "ground_pga_transverse_cm_s2",
        "speed_kmh",
        "deck_frequencies_hz",
        "max_yaw_rate_rad_s",
        "at_frequency_hz",
    ],
    "drivers": [
        "near_distance_m",
        "far_time_s",
        "perception_delay_s",
        "reaction_time_s",
        "max_steer_rate_deg_s",
        "speed_kmh",
        "spectral_abscissa_1_s",
        "return_time_s",
        "phase_margin_deg",
        "crossover_rad_s",
        "lead_time_s",
    ],
    "catalog": ["files_found", "records_ok", "elapsed_s", "parse_s", "measures_s"],
}
TIR = Path(__file__).parent / "data" / "tir" / "Sedan_Pac02Tire.tir"


# -- inputs --------------------------------------------------------------------------------
def _record(path: Path, seed: int, n: int = N, amp: float = 150.0) -> Path:
    """A text record: time, NS, EW, UD [cm/s2], a Gaussian-windowed random motion."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    env = np.exp(-(((t - 0.35 * t[-1]) / (0.15 * t[-1])) ** 2))
    acc = amp * env[:, None] * rng.standard_normal((n, 3))
    np.savetxt(path, np.column_stack([t, acc]), fmt="%.6f")
    return path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    """Records, a sweep spec, a sweep result folder and a few broken files."""
    root = tmp_path_factory.mktemp("conv")
    d: dict[str, Path] = {"root": root}
    d["rec"] = _record(root / "rec.txt", 1)
    data = root / "data"
    data.mkdir()
    for i in range(2):
        _record(data / f"r{i}.txt", 10 + i, amp=100.0 + 80.0 * i)
    spec = root / "spec.toml"
    spec.write_text(
        'records = "data/*.txt"\n'
        'reader_options = { format = "text", columns = ["time", "NS", "EW", "UD"], '
        'units = "cm/s2" }\n'
        'transverse = "NS"\n'
        "pga_cm_s2 = [150.0, 600.0]\n"
        "speed_kmh = [100.0]\n"
        'vehicles = ["compact"]\n'
    )
    d["spec"] = spec
    d["garbage"] = root / "garbage.txt"
    d["garbage"].write_text("this is not a record\nnor a table = [\n")
    d["empty"] = root / "empty.txt"
    d["empty"].write_text("")
    d["a_file"] = root / "a_file"
    d["a_file"].write_text("x\n")
    d["not_a_sweep"] = root / "not_a_sweep"
    d["not_a_sweep"].mkdir()
    (d["not_a_sweep"] / "notes.txt").write_text("hello\n")
    d["nan_rec"] = root / "nan_rec.txt"
    lines = d["rec"].read_text().splitlines()
    lines[40] = "0.40 1.0 nan 2.0"
    d["nan_rec"].write_text("\n".join(lines) + "\n")
    d["heavy"] = root / "heavy.toml"
    d["heavy"].write_text("m2 = 15000.0\nk_phi = 5e6\n")  # a 15 t body on the compact's tyres
    d["catalog"] = root / "catalog.parquet"
    assert main(["catalog", str(data), "--out", str(d["catalog"]), "--workers", "0"]) == 0
    return d


@pytest.fixture(scope="module")
def sweep_out(inputs) -> Path:
    """One small sweep run through the CLI (the valid input of fragility and closure)."""
    out = inputs["root"] / "sweep-out"
    rc = main(["sweep", str(inputs["spec"]), "--out", str(out), "--workers", "1", "--no-progress"])
    assert rc == 0
    return out


def _yaw_threshold(sweep_out: Path) -> float:
    """A yaw-rate threshold [rad/s] between the sweep's smallest and largest responses."""
    r = pd.read_parquet(sweep_out, columns=["max_yaw_rate_rad_s"])["max_yaw_rate_rad_s"]
    return float(np.sqrt(r.min() * r.max()))


def _valid_argv(name: str, d: dict, sweep_out_fn) -> list[str]:
    rec, root = str(d["rec"]), d["root"]
    early = _valid_argv_no_sweep(name, d)
    if early is not None:
        return early
    if name == "info":
        return ["info", rec, *TEXT]
    if name == "spectrum":
        return ["spectrum", rec, *TEXT, "--periods", "0.1,0.5,1,2"]
    if name == "transfer":
        return ["transfer", "--n", "20"]
    if name == "harmonic":
        return ["harmonic", "--freq", "1"]
    if name == "run":
        return ["run", rec, *TEXT, "--pga", "300", "--speed", "100"]
    if name == "paper":
        return [
            "paper",
            "--out",
            str(root / "paper-out"),
            "--pga-levels",
            "300,600",
            "--speeds",
            "100",
            "--duration-scale",
            "0.05",
            "--no-progress",
        ]
    if name == "sweep":
        return ["sweep", str(d["spec"]), "--out", str(root / "sweep-json"), "--workers", "1"]
    if name == "vehicles":
        return ["vehicles"]
    if name == "tyre-fit":
        return ["tyre-fit", str(TIR), "--load-range", "1000,8000"]
    if name == "viaduct":
        return ["viaduct", "--out", str(root / "viaduct-out"), "--freq", "1,2", "--no-progress"]
    out = sweep_out_fn()
    crit = f"yaw-rate={_yaw_threshold(out):.6g}"
    if name == "fragility":
        return ["fragility", str(out), "--criterion", crit, "--bootstrap", "0"]
    if name == "catalog":
        return ["catalog", str(d["rec"]), "--out", str(root / "cat-json.parquet"), "--workers", "0"]
    if name == "closure":
        return ["closure", str(out), "--criterion", crit, "--rule", "pga>=200"]
    raise KeyError(name)


def _valid_argv_no_sweep(name: str, d: dict) -> list[str] | None:
    """Commands that need no sweep (checked before the sweep fixture is built)."""
    if name == "drivers":
        return ["drivers", "average", "--stability", "--speeds", "100", "--population", "2"]
    return None


# -- checks --------------------------------------------------------------------------------
def _no_constant(token: str):
    raise ValueError(f"non-finite number {token} in JSON output")


def _parse_one_object(text: str) -> dict:
    """stdout must be exactly one JSON object (NaN/Infinity rejected)."""
    obj = json.loads(text, parse_constant=_no_constant)
    assert isinstance(obj, dict)
    return obj


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numeric(v) -> bool:
    if _is_number(v):
        return True
    return isinstance(v, list) and bool(v) and all(_is_number(x) or x is None for x in v)


def _unit_problems(obj, path: str = "") -> list[str]:
    """Numeric keys of dimensional quantities without a unit (recursively)."""
    bad = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            here = f"{path}.{k}"
            key = str(k).lower()
            if _numeric(v):
                has_unit = key.endswith(UNIT_SUFFIXES) or key.endswith(DIMENSIONLESS_SUFFIXES)
                if any(w in key for w in DIMENSIONAL_WORDS) and not has_unit:
                    bad.append(f"{here}: dimensional quantity without a unit suffix")
                if key in NEEDS_UNIT_FIELD and "unit" not in obj:
                    bad.append(f"{here}: bare {key!r} without a 'unit' field beside it")
            bad += _unit_problems(v, here)
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:3]):
            bad += _unit_problems(v, f"{path}[{i}]")
    return bad


def _all_keys(obj) -> set[str]:
    out: set[str] = set()
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.add(str(k))
            out |= _all_keys(v)
    elif isinstance(obj, list):
        for v in obj[:3]:
            out |= _all_keys(v)
    return out


def _bad_input(capsys, argv: list[str], *needles: str) -> str:
    """argv must end with exit 3, nothing on stdout and one stderr line holding ``needles``."""
    rc = main(argv)
    cap = capsys.readouterr()
    assert "Traceback" not in cap.err, cap.err
    assert rc == 3, (rc, cap.err)
    assert cap.out == "", cap.out
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1, cap.err
    assert lines[0].startswith("quakedrive: error: "), lines[0]
    for s in needles:
        assert s in lines[0], (s, lines[0])
    return lines[0]


# -- tests ---------------------------------------------------------------------------------
def test_the_lists_here_cover_every_registered_command():
    """A new command must be given a valid invocation, known keys and bad inputs here."""
    assert set(KNOWN_KEYS) == set(COMMANDS)
    assert {c for c, *_ in BAD} == set(COMMANDS)


@pytest.mark.parametrize("name", list(COMMANDS))
def test_help_has_an_example(name, capsys):
    rc = main([name, "--help"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "Example" in out
    assert f"quakedrive {name}" in out  # the example shows the command itself
    assert "--json" in out


def test_group_help_lists_every_command_with_a_whole_summary(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in COMMANDS:
        line = next(x for x in out.splitlines() if x.strip().startswith(name + " "))
        # click cuts the summary at the first ". "; "Figs." / "(Eq." cut it mid-phrase
        assert not line.rstrip().endswith(("Figs.", "(Eq.", "Fig.")), line


@pytest.mark.parametrize("name", list(COMMANDS))
def test_json_is_one_object_without_nan_and_with_units(name, inputs, sweep_out, capsys):
    argv = _valid_argv(name, inputs, lambda: sweep_out) + ["--json"]
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "Traceback" not in cap.err
    obj = _parse_one_object(cap.out)
    keys = _all_keys(obj)
    missing = [k for k in KNOWN_KEYS[name] if k not in keys]
    assert not missing, f"{name} --json lacks {missing}"
    assert not _unit_problems(obj), _unit_problems(obj)


def test_unit_lint_catches_what_it_should():
    """The unit check itself fails on unit-less keys (so the test above can fail)."""
    assert _unit_problems({"pga": 3.0})
    assert _unit_problems({"a": {"max_speed": [1.0, 2.0]}})
    assert _unit_problems({"median": 3.0})
    assert not _unit_problems({"median": 3.0, "unit": "cm/s2"})
    assert not _unit_problems({"pga_cm_s2": 3.0, "amplitude_ratio": [0.5], "n_cases": 3})
    with pytest.raises(ValueError):
        _parse_one_object('{"a": NaN}')


@pytest.mark.parametrize("name", ["run", "info"])
def test_deck_json_has_units_and_says_which_deck(name, inputs, capsys):
    """--deck on run and info: the JSON names the deck; run's --pga stays the ground's."""
    deck = "transverse=1.5Hz:5%,vertical=3Hz:2%"
    argv = _valid_argv(name, inputs, None) + ["--deck", deck, "--json"]
    assert main(argv) == 0
    obj = _parse_one_object(capsys.readouterr().out)
    assert not _unit_problems(obj), _unit_problems(obj)
    label = obj["deck"]["label"] if name == "run" else obj["deck"]["deck"]["label"]
    assert label == deck
    if name == "run":
        assert math.isclose(obj["ground_pga_transverse_cm_s2"], 300.0, rel_tol=1e-9)
        assert obj["pga_transverse_cm_s2"] != obj["ground_pga_transverse_cm_s2"]


def test_run_json_values_match_the_request(inputs, capsys):
    """run --pga P: the applied transverse PGA is P (independent of the model: the scaling)."""
    rc = main(_valid_argv("run", inputs, None) + ["--json"])
    obj = _parse_one_object(capsys.readouterr().out)
    assert rc == 0
    assert math.isclose(obj["pga_transverse_cm_s2"], 300.0, rel_tol=1e-9)
    assert obj["speed_kmh"] == 100.0 and obj["status"] == "ok"
    # the record was scaled: the factor is reported (not only the case scale 1.0)
    assert obj["record_scale_factor"] != 1.0 and obj["record_scale_factor"] > 0


# Bad input, per command: (command, argv builder, substrings of the one stderr line).
def _r(d):
    return str(d["rec"])


BAD = [
    ("info", lambda d: ["info", str(d["garbage"])], ["garbage.txt", "unknown format"]),
    ("info", lambda d: ["info", str(d["empty"])], ["empty.txt", "empty"]),
    ("info", lambda d: ["info", str(d["root"] / "none.txt")], ["none.txt", "no such file"]),
    ("info", lambda d: ["info", _r(d)], ["rec.txt", "columns"]),
    ("info", lambda d: ["info", str(d["nan_rec"]), *TEXT], ["nan_rec.txt:41", "NaN"]),
    (
        "info",
        lambda d: ["info", _r(d), "--columns", "NS,EW,UD,-", "--units", "g", "--dt", "-1"],
        ["rec.txt", "dt"],
    ),
    ("spectrum", lambda d: ["spectrum", _r(d), *TEXT, "--damping", "nan"], ["--damping"]),
    ("spectrum", lambda d: ["spectrum", _r(d), *TEXT, "--damping", "0"], ["--damping"]),
    ("spectrum", lambda d: ["spectrum", _r(d), *TEXT, "--periods", "0"], ["--periods"]),
    ("spectrum", lambda d: ["spectrum", _r(d), *TEXT, "--periods", "-1,nan"], ["--periods"]),
    # used to run for hours (sub-stepping to T/20)
    ("spectrum", lambda d: ["spectrum", _r(d), *TEXT, "--periods", "1e-9"], ["dt/50"]),
    ("spectrum", lambda d: ["spectrum", _r(d), *TEXT, "--component", "H9"], ["--component"]),
    (
        "spectrum",
        lambda d: ["spectrum", _r(d), *TEXT, "--plot", str(d["root"] / "sp.weird")],
        ["--plot", ".png"],
    ),
    (
        "spectrum",
        lambda d: ["spectrum", _r(d), *TEXT, "--plot", str(d["root"])],
        ["--plot", "directory"],
    ),
    ("transfer", lambda d: ["transfer", "--fmin", "nan"], ["--fmin"]),
    ("transfer", lambda d: ["transfer", "--fmax", "-2"], ["--fmax"]),
    ("transfer", lambda d: ["transfer", "--fmin", "5", "--fmax", "1"], ["--fmax"]),
    ("transfer", lambda d: ["transfer", "--n", "0"], ["--n"]),
    ("transfer", lambda d: ["transfer", "--n", "100000000"], ["--n"]),  # used to hang
    ("transfer", lambda d: ["transfer", "--vehicle", str(d["garbage"])], ["garbage.txt"]),
    ("transfer", lambda d: ["transfer", "--vehicle", "no-such-car"], ["vehicle"]),
    (
        "transfer",
        lambda d: ["transfer", "--plot", str(d["root"] / "f.weird")],
        ["--plot"],
    ),  # used to be a traceback from matplotlib
    (
        "transfer",
        lambda d: ["transfer", "--plot", str(d["a_file"] / "f.png")],
        ["f.png", "cannot write"],
    ),
    ("harmonic", lambda d: ["harmonic", "--freq", "1,nan"], ["--freq"]),
    ("harmonic", lambda d: ["harmonic", "--freq", "0"], ["--freq"]),
    ("harmonic", lambda d: ["harmonic", "--freq", "abc"], ["--freq"]),
    ("harmonic", lambda d: ["harmonic", "--freq", "1e-6"], ["--freq"]),  # used to be OOM
    ("harmonic", lambda d: ["harmonic", "--freq", "1e6"], ["--freq"]),  # used to be OOM
    ("harmonic", lambda d: ["harmonic", "--freq", "1", "--amplitude", "-1"], ["--amplitude"]),
    ("harmonic", lambda d: ["harmonic", "--freq", "1", "--amplitude", "inf"], ["--amplitude"]),
    ("harmonic", lambda d: ["harmonic", "--freq", "1", "--speed", "0"], ["--speed"]),
    ("run", lambda d: ["run", _r(d), *TEXT, "--pga", "nan"], ["--pga"]),
    ("run", lambda d: ["run", _r(d), *TEXT, "--pga", "-800"], ["--pga"]),
    ("run", lambda d: ["run", _r(d), *TEXT, "--speed", "-1"], ["--speed"]),
    ("run", lambda d: ["run", _r(d), *TEXT, "--azimuth", "inf"], ["--azimuth"]),
    ("run", lambda d: ["run", _r(d), *TEXT, "--band", "0,1"], ["--band"]),
    ("run", lambda d: ["run", _r(d), *TEXT, "--band", "nan,3"], ["--band"]),
    ("run", lambda d: ["run", _r(d), *TEXT, "--warning", "2", "--brake", "0.3"], ["--brake"]),
    (
        "run",
        lambda d: ["run", _r(d), *TEXT, "--driver", "average", "--warning", "2", "--brake", "3"],
        ["--brake", "1.5"],
    ),
    (
        "run",
        lambda d: ["run", _r(d), *TEXT, "--driver", "average", "--warning", "-1", "--brake", ".3"],
        ["--warning"],
    ),
    ("run", lambda d: ["run", str(d["root"]), *TEXT], ["directory"]),
    ("run", lambda d: ["run", str(d["garbage"])], ["garbage.txt", "unknown format"]),
    ("run", lambda d: ["run", str(d["root"] / "none.AT2")], ["none.AT2", "no such file"]),
    (
        "run",
        lambda d: ["run", _r(d), *TEXT, "--out", str(d["a_file"] / "sub")],
        ["sub", "cannot create"],
    ),
    (
        "run",
        lambda d: ["run", _r(d), *TEXT, "--plot", str(d["root"] / "x.weird")],
        ["--plot"],
    ),
    ("run", lambda d: ["run", _r(d), *TEXT, "--deck", "transverse=0Hz:5%"], ["--deck", "> 0"]),
    ("run", lambda d: ["run", _r(d), *TEXT, "--deck", "vertical=60Hz:2%"], ["Nyquist"]),
    ("run", lambda d: ["run", _r(d), *TEXT, "--deck", "transverse=1Hz:1.5"], ["damping"]),
    ("run", lambda d: ["run", _r(d), *TEXT, "--deck", str(d["spec"])], ["spec.toml", "unknown"]),
    ("info", lambda d: ["info", _r(d), *TEXT, "--deck", "bogus=1Hz:5%"], ["--deck", "DIRECTION"]),
    ("viaduct", lambda d: ["viaduct", "--out", str(d["root"] / "v1"), "--freq", "abc"], ["--freq"]),
    ("viaduct", lambda d: ["viaduct", "--out", str(d["root"] / "v1"), "--pga", "-1"], ["--pga"]),
    (
        "viaduct",
        lambda d: ["viaduct", "--out", str(d["root"] / "v1"), "--records", str(d["garbage"])],
        ["garbage.txt"],
    ),
    ("viaduct", lambda d: ["viaduct", "--out", str(d["a_file"] / "sub")], ["sub"]),
    ("paper", lambda d: ["paper", "--out", str(d["root"] / "p1"), "--pga-levels", ","], ["pga"]),
    ("paper", lambda d: ["paper", "--out", str(d["root"] / "p1"), "--pga-levels", "0"], ["pga"]),
    ("paper", lambda d: ["paper", "--out", str(d["root"] / "p1"), "--speeds", "nan"], ["speeds"]),
    (
        "paper",
        lambda d: ["paper", "--out", str(d["root"] / "p1"), "--duration-scale", "0.001"],
        ["--duration-scale"],
    ),  # used to be a traceback from scipy
    (
        "paper",
        lambda d: ["paper", "--out", str(d["root"] / "p1"), "--records", str(d["garbage"])],
        ["garbage.txt", "TOML"],
    ),
    (
        "paper",
        lambda d: ["paper", "--out", str(d["root"] / "p1"), "--records", str(d["spec"])],
        ["spec.toml"],
    ),  # a sweep spec is not a records manifest
    (
        "paper",
        lambda d: ["paper", "--out", str(d["a_file"] / "sub"), "--pga-levels", "300"],
        ["sub"],
    ),
    (
        "paper",
        lambda d: ["paper", "--out", str(d["root"] / "p1"), "--driver", "sleepy"],
        ["--driver", "sleepy"],
    ),
    (
        "paper",
        lambda d: ["paper", "--out", str(d["root"] / "p1"), "--driver", str(d["garbage"])],
        ["garbage.txt"],
    ),
    (
        "sweep",
        lambda d: ["sweep", str(_edit(d, 'drivers = ["sleepy"]')), "--out", str(d["root"] / "s1")],
        ["[drivers[1]]", "sleepy"],
    ),
    (
        "sweep",
        lambda d: [
            "sweep",
            str(_edit(d, "[braking]\ndecel_g = 0.3")),
            "--out",
            str(d["root"] / "s2"),
        ],
        ["[braking]", "driver"],
    ),
    ("sweep", lambda d: ["sweep", str(d["garbage"]), "--out", str(d["root"] / "s1")], ["TOML"]),
    ("sweep", lambda d: ["sweep", str(d["empty"]), "--out", str(d["root"] / "s1")], ["[records]"]),
    (
        "sweep",
        lambda d: ["sweep", str(d["root"] / "none.toml"), "--out", str(d["root"] / "s1")],
        ["none.toml"],
    ),
    (
        "sweep",
        lambda d: ["sweep", str(_edit(d, "pga_cm_s2 = [nan]")), "--out", str(d["root"] / "s1")],
        ["[pga_cm_s2]"],
    ),
    (
        "sweep",
        lambda d: ["sweep", str(_edit(d, "speed_kmh = [-100.0]")), "--out", str(d["root"] / "s1")],
        ["[speed_kmh]"],
    ),
    (
        "sweep",
        lambda d: ["sweep", str(_edit(d, "bogus = 1")), "--out", str(d["root"] / "s1")],
        ["[bogus]"],
    ),
    (
        "sweep",
        lambda d: ["sweep", str(d["spec"]), "--out", str(d["a_file"] / "sub"), "--workers", "1"],
        ["sub"],
    ),
    ("fragility", lambda d: _frag(d, str(d["not_a_sweep"])), ["not_a_sweep", "Parquet"]),
    ("fragility", lambda d: _frag(d, str(d["garbage"])), ["garbage.txt", "Parquet"]),
    ("fragility", lambda d: _frag(d, str(d["root"] / "none")), ["none", "no such"]),
    ("fragility", lambda d: _frag(d, str(d["rec"])), ["rec.txt"]),
    ("fragility", lambda d: _frag(d, "{sweep}", crit="yaw-rate=nan"), ["criterion"]),
    ("fragility", lambda d: _frag(d, "{sweep}", crit="bogus"), ["criterion"]),
    ("fragility", lambda d: _frag(d, "{sweep}", "--level", "1.5"), ["--level"]),
    (
        "fragility",
        lambda d: _frag(d, "{sweep}", "--lane-width", "0", crit="lane-departure"),
        ["lane_width"],
    ),
    (
        "fragility",
        lambda d: _frag(d, "{sweep}", "--reaction-time", "nan", crit="lane-departure"),
        ["reaction_time"],
    ),
    ("fragility", lambda d: _frag(d, "{sweep}", "--im", "pga,bogus"), ["bogus"]),
    (
        "fragility",
        lambda d: _frag(d, "{sweep}", "--plot", str(d["a_file"] / "sub")),
        ["sub"],
    ),  # used to be a traceback from mkdir
    ("drivers", lambda d: ["drivers", "sleepy"], ["sleepy", "DRIVER"]),
    ("drivers", lambda d: ["drivers", "none"], ["open loop"]),
    ("drivers", lambda d: ["drivers", str(d["garbage"])], ["garbage.txt", "TOML"]),
    ("drivers", lambda d: ["drivers", str(d["root"] / "nobody.toml")], ["nobody.toml"]),
    ("drivers", lambda d: ["drivers", str(_driver_file(d))], ["[reaction_time_s]"]),
    ("drivers", lambda d: ["drivers", "--stability", "--speeds", "0"], ["--speeds"]),
    ("drivers", lambda d: ["drivers", "--stability", "--speeds", "x"], ["--speeds"]),
    (
        "drivers",
        lambda d: ["drivers", "--stability", "--vehicle", "no-such-car"],
        ["vehicle"],
    ),
    ("closure", lambda d: _clo(d, str(d["not_a_sweep"])), ["not_a_sweep"]),
    ("closure", lambda d: _clo(d, str(d["root"] / "none")), ["none"]),
    ("closure", lambda d: _clo(d, "{sweep}", "--target", "0"), ["--target"]),
    ("closure", lambda d: _clo(d, "{sweep}", "--target", "nan"), ["--target"]),
    ("closure", lambda d: _clo(d, "{sweep}", "--rule", "pga>=-1"), ["pga>=-1"]),
    ("closure", lambda d: _clo(d, "{sweep}", "--rule", "pga>=nan"), ["pga>=nan"]),
    ("closure", lambda d: _clo(d, "{sweep}", "--rule", "bogus>=3"), ["bogus"]),
    ("closure", lambda d: _clo(d, "{sweep}", crit="lane-departure=-1"), ["criterion"]),
    ("closure", lambda d: _clo(d, "{sweep}", "--plot", str(d["root"] / "roc.weird")), ["--plot"]),
    (
        "closure",
        lambda d: _clo(d, "{sweep}", "--plot", str(d["a_file"] / "roc.png")),
        ["a_file"],
    ),  # used to be a traceback from mkdir
    (
        "catalog",
        lambda d: ["catalog", str(d["root"] / "none"), "--out", str(d["root"] / "c.parquet")],
        ["none", "no such file"],
    ),
    ("catalog", lambda d: ["catalog", str(d["garbage"])], ["--out"]),
    (
        "catalog",
        lambda d: ["catalog", _r(d), "--out", str(d["root"] / "c.csv")],
        ["--out", ".parquet"],
    ),
    ("catalog", lambda d: ["catalog", _r(d), "--out", str(d["root"])], ["--out", ".parquet"]),
    (
        "catalog",
        lambda d: ["catalog", str(d["root"] / "none.parquet")],
        ["none.parquet", "not found"],
    ),
    (
        "catalog",
        lambda d: ["catalog", str(d["catalog"]), "--where", "nosuch > 1"],
        ["where", "nosuch"],
    ),
    ("catalog", lambda d: ["catalog", str(d["catalog"]), "--where", "jma >"], ["where"]),
    (
        "catalog",
        lambda d: ["catalog", str(d["catalog"]), "--export", str(d["root"] / "x.weird")],
        ["--export"],
    ),
    ("catalog", lambda d: ["catalog", str(d["catalog"]), "--workers", "2"], ["--workers"]),
]


BAD += [
    ("vehicles", lambda d: ["vehicles", str(d["garbage"])], ["garbage.txt", "TOML"]),
    ("vehicles", lambda d: ["vehicles", str(d["heavy"])], ["heavy.toml", "tyre.a1"]),
    ("vehicles", lambda d: ["vehicles", str(d["root"] / "none.toml")], ["none.toml"]),
    ("tyre-fit", lambda d: ["tyre-fit", str(TIR)], ["--load-range"]),
    ("tyre-fit", lambda d: ["tyre-fit", str(TIR), "--load-range", "5,1"], ["--load-range"]),
    ("tyre-fit", lambda d: ["tyre-fit", str(TIR), "--load-range", "1e3,1e6"], ["FZMAX"]),
    ("tyre-fit", lambda d: ["tyre-fit", str(d["garbage"]), "--load-range", "1,2"], ["garbage.txt"]),
    (
        "tyre-fit",
        lambda d: ["tyre-fit", str(d["root"] / "no.tir"), "--load-range", "1,2"],
        ["no.tir"],
    ),
]


def _driver_file(d: dict) -> Path:
    """A driver TOML with a negative reaction time."""
    p = d["root"] / "bad_driver.toml"
    p.write_text('base = "average"\n[parameters]\nreaction_time_s = -1.0\n')
    return p


def _edit(d: dict, line: str) -> Path:
    """The sweep spec with ``line`` replacing its key's line (or appended)."""
    key = line.split("=")[0].strip()
    text = [x for x in d["spec"].read_text().splitlines() if not x.startswith(key + " ")]
    p = d["root"] / f"spec_{abs(hash(line))}.toml"
    p.write_text("\n".join([*text, line]) + "\n")
    return p


def _frag(d, results, *extra, crit="yaw-rate=0.05"):
    return ["fragility", results, "--criterion", crit, "--bootstrap", "0", *extra, "--json"]


def _clo(d, results, *extra, crit="yaw-rate=0.05"):
    return ["closure", results, "--criterion", crit, *extra, "--json"]


@pytest.mark.parametrize(
    "name,build,needles",
    BAD,
    ids=[f"{c}-{i}" for i, (c, *_) in enumerate(BAD)],
)
def test_bad_input_is_exit_3_and_one_line(name, build, needles, inputs, sweep_out, capsys):
    argv = [a.replace("{sweep}", str(sweep_out)) for a in build(inputs)]
    assert argv[0] == name
    _bad_input(capsys, argv, *needles)


@pytest.mark.parametrize(
    "argv",
    [
        ["info", "--no-such-option", "x"],
        ["spectrum", "x.txt", "--damping", "abc"],
        ["transfer", "--n", "many"],
        ["harmonic", "--speed", "fast"],
        ["run"],  # FILES required
        ["run", "x.txt", "--transverse", "UP"],
        ["paper", "--seed", "-1"],  # used to be a traceback from numpy
        ["sweep", "spec.toml", "--out", "o", "--workers", "0"],
        ["fragility", "x", "--criterion", "lift-off", "--seed", "-1"],  # numpy traceback
        ["closure", "x"],  # --criterion required
        ["drivers", "--population", "many"],
        ["nosuchcommand"],
    ],
)
def test_usage_errors_exit_2_without_traceback(argv, capsys):
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == 2, cap.err
    assert "Traceback" not in cap.err and cap.out == ""


def test_existing_sweep_folder_is_refused_without_resume(inputs, sweep_out, capsys):
    _bad_input(
        capsys,
        ["sweep", str(inputs["spec"]), "--out", str(sweep_out), "--workers", "1"],
        str(sweep_out),
        "--resume",
    )


def test_plot_files_are_written_where_named(inputs, capsys, tmp_path):
    """--plot writes the named file (matplotlib would add .png to a name without one)."""
    for ext in ("png", "svg"):
        target = tmp_path / f"fig4.{ext}"
        assert main(["transfer", "--n", "20", "--plot", str(target), "--json"]) == 0
        assert _parse_one_object(capsys.readouterr().out)["plot"] == str(target)
        assert target.is_file() and target.stat().st_size > 0
    _bad_input(capsys, ["transfer", "--plot", str(tmp_path / "noext")], "--plot")
    assert not (tmp_path / "noext.png").exists() and not (tmp_path / "noext").exists()
