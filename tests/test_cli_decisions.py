"""``quakedrive fragility`` and ``quakedrive closure``: exit codes, JSON keys, figures."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from quakedrive.cli import main

IMS = ("pga", "pgv", "jma", "si")


def write_table(path, seed=0, n_records=6, per_record=12):
    """A results dataset: two Parquet parts, IMs consistent per event, yaw rate ~ JMA."""
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(n_records):
        shape = 10 ** rng.uniform(-0.3, 0.3)
        for scale in np.geomspace(0.3, 4.0, per_record):
            pga = 150.0 * scale
            jma = 2 * math.log10(pga * shape) + 0.94
            for speed in (100.0, 120.0):
                yaw = 0.02 * 10 ** ((jma - 4.0) / 2) * (1 + 0.1 * (speed == 120.0))
                rows.append(
                    {
                        "record": f"rec{k}",
                        "station": "S",
                        "vehicle": "compact",
                        "speed_kmh": speed,
                        "scale": scale,
                        "status": "ok",
                        "pga_transverse_cm_s2": pga,
                        "pgv_transverse_cm_s": pga * 0.1 * shape**0.3,
                        "jma_intensity": jma,
                        "si_cm_s": pga * 0.12 * shape**0.6,
                        "max_yaw_rate_rad_s": yaw * math.exp(0.2 * rng.standard_normal()),
                        "max_lateral_velocity_m_s": 0.5 * yaw,
                        "max_lateral_displacement_m": 10 * yaw,
                        "lateral_displacement_envelope_m": list(np.linspace(0, 10 * yaw, 40)),
                        "t_strong_motion_end_s": 12.0,
                        "envelope_dt_s": 0.5,
                    }
                )
    df = pd.DataFrame(rows)
    path.mkdir()
    half = len(df) // 2
    df.iloc[:half].to_parquet(path / "part-0.parquet")
    df.iloc[half:].to_parquet(path / "part-1.parquet")
    return df


@pytest.fixture
def table(tmp_path):
    out = tmp_path / "sweep-out"
    return out, write_table(out)


def run_json(capsys, argv):
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


def test_fragility_json(table, capsys, tmp_path):
    out, df = table
    figs = tmp_path / "figs"
    doc = run_json(
        capsys,
        [
            "fragility",
            str(out),
            "--criterion",
            "yaw-rate=0.1",
            "--bootstrap",
            "20",
            "--plot",
            str(figs),
            "--json",
        ],
    )
    assert doc["n_cases"] == len(df)
    assert doc["n_failures"] == int((df.max_yaw_rate_rad_s >= 0.1).sum())
    assert doc["criterion"]["name"] == "yaw-rate" and doc["criterion"]["threshold"] == 0.1
    for name in IMS:
        fit = doc["fragility"][name]
        assert {"median", "beta", "loglik", "status", "unit"} <= set(fit)
        assert fit["status"] == "ok"
        assert {"median_ci", "beta_ci", "p_low", "p_high", "grid"} <= set(doc["bands"][name])
        assert doc["dispersion"][name]["sigma_ln"] > 0
    assert doc["fragility"]["pga"]["unit"] == "cm/s2"
    assert sorted(doc["ranking"]) == sorted(IMS)
    assert doc["ranking"][0] == "jma"  # the yaw rate is built on JMA intensity
    assert (figs / "fragility_yaw-rate_0.1.png").stat().st_size > 1000


def test_fragility_table_output(table, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")
    out, _ = table
    assert (
        main(
            [
                "fragility",
                str(out),
                "--criterion",
                "lane-departure",
                "--im",
                "pga,jma",
                "--bootstrap",
                "5",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "Fragility: lane-departure" in text and "jma" in text


def test_closure_json_counts(table, capsys, tmp_path):
    out, df = table
    fig = tmp_path / "roc.png"
    doc = run_json(
        capsys,
        [
            "closure",
            str(out),
            "--criterion",
            "yaw-rate=0.1",
            "--rule",
            "pga>=80",
            "--rule",
            "jma>=4.5",
            "--plot",
            str(fig),
            "--json",
        ],
    )
    # independent count with pandas: an event is (record, scale); it fails if any speed fails
    fail_case = df.max_yaw_rate_rad_s >= 0.1
    ev = (
        df.assign(f=fail_case)
        .groupby(["record", "scale"])
        .agg(f=("f", "any"), pga=("pga_transverse_cm_s2", "first"))
    )
    closed = ev.pga >= 80
    rule = doc["rules"][0]
    assert rule["rule"] == "pga>=80"
    assert doc["n_events"] == len(ev) and doc["n_cases"] == len(df)
    assert rule["events"]["needless_closures"] == int((closed & ~ev.f).sum())
    assert rule["events"]["missed_failures"] == int((~closed & ev.f).sum())
    assert rule["cases"]["missed_failures"] == int(
        (fail_case & (df.pga_transverse_cm_s2 < 80)).sum()
    )
    assert set(doc["thresholds"]) == {"pga", "jma"} and set(doc["roc"]) == {"pga", "jma"}
    assert doc["roc"]["pga"]["thresholds"][0] is None  # +inf: close never
    assert doc["target_missed_fraction"] == 0.05 and doc["per"] == "event"
    assert fig.stat().st_size > 1000


def test_closure_table_output(table, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # rich wraps to the terminal width
    out, _ = table
    assert main(["closure", str(out), "--criterion", "yaw-rate=0.1"]) == 0
    text = capsys.readouterr().out
    for rule in ("pga>=80", "jma>=4.5", "si>=30"):
        assert rule in text


@pytest.mark.parametrize(
    "argv, words",
    [
        (["fragility", "{out}", "--criterion", "rollover"], ["criterion", "rollover"]),
        (["fragility", "{out}", "--criterion", "abs-acc=-2"], ["criterion"]),
        (["fragility", "{out}", "--criterion", "yaw-rate=0.1", "--im", "pga,mmi"], ["im"]),
        (["closure", "{out}", "--criterion", "sideslip", "--rule", "pga<80"], ["rule"]),
        (["closure", "{out}", "--criterion", "sideslip", "--target", "1.5"], ["target"]),
        (["fragility", "{missing}", "--criterion", "lift-off"], ["no such"]),
    ],
)
def test_bad_input_exits_3(table, capsys, tmp_path, argv, words):
    out, _ = table
    argv = [a.format(out=out, missing=tmp_path / "nope") for a in argv]
    assert main(argv) == 3
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    for w in words:
        assert w in err


@pytest.mark.parametrize("command", ["fragility", "closure"])
def test_missing_column_exits_3(tmp_path, capsys, command):
    out = tmp_path / "sweep-out"
    df = write_table(out).drop(columns="max_friction_use_rear", errors="ignore")
    df["max_friction_use_front"] = 0.5
    (out / "part-0.parquet").unlink()
    (out / "part-1.parquet").unlink()
    df.to_parquet(out / "part-0.parquet")
    assert main([command, str(out), "--criterion", "sideslip"]) == 3
    err = capsys.readouterr().err
    assert "max_friction_use_rear" in err and str(out) in err


def test_usage_errors_and_help(capsys):
    assert main(["fragility", "--criterion", "lift-off"]) == 2  # no DIR
    assert main(["fragility", "x"]) == 2  # no --criterion
    capsys.readouterr()
    for command in ("fragility", "closure"):
        assert main([command, "--help"]) == 0
        assert "Example" in capsys.readouterr().out


def test_degenerate_outcomes_give_statuses_not_nan(table, capsys, tmp_path):
    out, _ = table
    doc = run_json(
        capsys,
        [
            "fragility",
            str(out),
            "--criterion",
            "yaw-rate=100",
            "--bootstrap",
            "5",
            "--plot",
            str(tmp_path / "f"),
            "--json",
        ],
    )
    assert doc["n_failures"] == 0
    for name in IMS:
        assert doc["fragility"][name]["status"] == "no-failures"
        assert doc["fragility"][name]["median"] is None
        assert doc["bands"][name]["median_ci"] is None
    doc = run_json(capsys, ["closure", str(out), "--criterion", "yaw-rate=100", "--json"])
    assert all(t["status"] == "no-failures" for t in doc["thresholds"].values())
    assert doc["rules"][0]["events"]["missed_fraction"] is None


@pytest.mark.parametrize("command", ["fragility", "closure"])
def test_stray_file_in_the_sweep_folder_is_ignored(table, capsys, command):
    """QA: any other file in the folder made both commands fail with ArrowInvalid."""
    out, df = table
    (out / "README.txt").write_text("results of my sweep\n")
    argv = [command, str(out), "--criterion", "yaw-rate=0.02", "--json"]
    if command == "fragility":
        argv += ["--bootstrap", "0"]
    data = run_json(capsys, argv)
    # every case of the table was read, none from the stray file
    assert data["n_cases"] == len(df)


def test_load_transfer_above_one_exits_3(table, capsys):
    out, _ = table
    rc = main(["fragility", str(out), "--criterion", "load-transfer=2"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 3 and len(err) == 1 and "load-transfer" in err[0] and "(0, 1]" in err[0]
