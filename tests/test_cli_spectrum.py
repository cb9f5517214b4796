"""``quakedrive spectrum`` end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from quakedrive.cli import cli, main
from quakedrive.spectra import response_spectrum


@pytest.fixture()
def text_record(tmp_path):
    """A two-component text record (cm/s2, dt 0.01 s) and its arrays."""
    rng = np.random.default_rng(7)
    a = np.convolve(rng.standard_normal(800), np.ones(4) / 4, "same") * 80
    b = np.convolve(rng.standard_normal(800), np.ones(4) / 4, "same") * 60
    path = tmp_path / "rec.txt"
    np.savetxt(path, np.column_stack([a, b]), fmt="%.6f", delimiter=",")
    a = np.loadtxt(path, delimiter=",")  # the values as written
    return path, a[:, 0], a[:, 1]


def _args(path):
    return [str(path), "--format", "text", "--columns", "NS,EW", "--units", "cm/s2", "--dt", "0.01"]


def test_json_output(text_record, capsys):
    path, ns, ew = text_record
    rc = main(
        ["spectrum", *_args(path), "--component", "EW", "--damping", "0.1"]
        + ["--periods", "0.05, 0.3,1,4", "--json"]
    )
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("period_s", "sa_cm_s2", "psa_cm_s2", "sv_cm_s", "psv_cm_s", "sd_cm"):
        assert len(out[key]) == 4
    assert out["damping"] == 0.1 and out["component"] == "EW"
    assert out["source"] and out["source"][0].endswith("rec.txt")
    ref = response_spectrum(ew, 0.01, [0.05, 0.3, 1.0, 4.0], 0.1)
    np.testing.assert_allclose(out["sa_cm_s2"], ref.sa_cm_s2, rtol=1e-12)
    np.testing.assert_allclose(out["sd_cm"], ref.sd_cm, rtol=1e-12)


def test_default_grid_table_and_plot(text_record, tmp_path, capsys):
    path, ns, _ = text_record
    png = tmp_path / "spec.png"
    rc = main(["spectrum", *_args(path), "--plot", str(png), "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["component"] == "NS"  # the first horizontal by default
    assert len(out["period_s"]) == 100
    assert out["period_s"][0] == pytest.approx(0.02) and out["period_s"][-1] == pytest.approx(10)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rc = main(["spectrum", *_args(path), "--periods", "0.5,1"])
    text = capsys.readouterr().out
    assert rc == 0 and "SA [cm/s2]" in text and "SD [cm]" in text


@pytest.mark.parametrize(
    "extra",
    [
        ["--periods", "0,1"],
        ["--periods", "-0.5"],
        ["--periods", "nan"],
        ["--periods", "a,b"],
        ["--damping", "0"],
        ["--damping", "1.0"],
        ["--damping", "nan"],
        ["--component", "UD"],
    ],
)
def test_bad_parameters_exit_3(text_record, capsys, extra):
    path, _, _ = text_record
    rc = main(["spectrum", *_args(path), *extra])
    err = capsys.readouterr().err
    assert rc == 3
    assert err.count("\n") == 1 and "error" in err
    assert "Traceback" not in err


def test_usage_error_exit_2():
    result = CliRunner().invoke(cli, ["spectrum", "--damping", "x", "f.txt"])
    assert result.exit_code == 2


def test_help_has_example():
    result = CliRunner().invoke(cli, ["spectrum", "--help"])
    assert result.exit_code == 0 and "Example" in result.output and "--json" in result.output


def test_real_record_short_period_limit(records_dir, capsys):
    """K-NET SMN002 N-S: at T = 0.02 s the 5 % spectrum is close to the header PGA
    (150.514 cm/s2), and it rises above it at 0.1-0.3 s (Tottori: a short-period record)."""
    ns = records_dir / "03_tottori_2000" / "SMN0020010061330.NS"
    rc = main(["spectrum", str(ns), "--periods", "0.02,0.2", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["sa_cm_s2"][0] == pytest.approx(150.514, rel=0.03)
    assert out["sa_cm_s2"][1] > 1.5 * 150.514


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--damping", "1.5"], "parameter '--damping': damping ratio must be in (0, 1), got 1.5"),
        (
            ["--periods", "0.0001,1"],
            "parameter '--periods': shortest period 0.0001 s is below dt/50 = 0.0002 s of this "
            "record (dt 0.01 s)",
        ),
    ],
)
def test_bad_parameter_messages_name_the_option(text_record, capsys, extra, message):
    # the library's checks (spectra.check_damping, check_min_period) speak of the CLI option
    path, _, _ = text_record
    rc = main(["spectrum", *_args(path), *extra])
    err = capsys.readouterr().err
    assert rc == 3 and message in err
