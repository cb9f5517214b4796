"""``quakedrive info``: JSON and table output, and every bad input -> exit 3 with one line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from quakedrive.cli import main

DATA = Path(__file__).parent / "data"
GOOD_KNET = (DATA / "synthetic.NS").read_text()
GOOD_AT2 = (DATA / "synthetic.AT2").read_text()
GOOD_JMA = (DATA / "synthetic_jma.csv").read_bytes()
SMN = "03_tottori_2000/SMN0020010061330"


def _run(capsys, *args) -> tuple[int, str, str]:
    rc = main(["info", *map(str, args)])
    out = capsys.readouterr()
    return rc, out.out, out.err


def _bad(capsys, path, *opts, line: int | None = None, match: str = "") -> str:
    """Run info on ``path``: exit 3, exactly one stderr line naming the file (and line)."""
    rc, out, err = _run(capsys, path, *opts)
    assert rc == 3, (rc, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert str(path) in lines[0]
    if line is not None:
        assert f"{path}:{line}:" in lines[0], lines[0]
    assert match.lower() in lines[0].lower(), lines[0]
    assert "Traceback" not in err and out == ""
    return lines[0]


# -- good output ------------------------------------------------------------------------------
def test_json_merges_metadata_and_measures(records_dir, capsys):
    path = records_dir / "03_tottori_2000/AA06EA01.csv"
    rc, out, err = _run(capsys, path, "--json")
    assert rc == 0, err
    data = json.loads(out)
    assert data["npts"] == 30000 and data["dt_s"] == 0.01
    assert data["station"]["code"] == "EA0"
    assert data["start_time"] == "2000-10-06T13:30:10"
    ref = np.loadtxt(path, delimiter=",", skiprows=7, encoding="cp932")
    for j, c in enumerate(("NS", "EW", "UD")):
        comp = data["components"][c]
        assert comp["pga_cm_s2"] == pytest.approx(np.max(np.abs(ref[:, j])), rel=1e-12)
        assert {"pgv_cm_s", "pgd_cm", "azimuth_deg", "source"} <= set(comp)
    # JMA's published instrumental intensity of this record: 5.1
    assert data["jma"]["reported"] == pytest.approx(5.1)
    assert data["metadata"]["format"] == "jma-csv"


def test_json_knet_three_files(records_dir, capsys):
    files = [records_dir / f"{SMN}.{c}" for c in ("NS", "EW", "UD")]
    rc, out, err = _run(capsys, *files, "--json")
    assert rc == 0, err
    data = json.loads(out)
    assert data["station"]["code"] == "SMN002" and data["npts"] == 24000
    for c, v in (("NS", 150.514), ("EW", 175.069), ("UD", 105.439)):  # header Max. Acc.
        assert data["components"][c]["pga_cm_s2"] == pytest.approx(v, abs=5e-4)
        assert data["metadata"][f"header_max_acc_cm_s2_{c}"] == v


def test_table_output(records_dir, capsys):
    files = [
        records_dir / "01_kobe_1995_JMA_Kobe" / f"RSN1106_KOBE_KJM{c}.AT2"
        for c in ("000", "090", "-UP")
    ]
    rc, out, err = _run(capsys, *files)
    assert rc == 0, err
    assert "KJMA" in out and "PGA [cm/s2]" in out and "818.1" in out
    assert "JMA instrumental intensity" in out


def test_text_options_and_trim(records_dir, capsys):
    sct = records_dir / "04_mexico_1985_SCT/sct190985.txt"
    rc, out, err = _run(capsys, sct, "--columns", "time,NS,EW,UD", "--units", "g", "--json")
    assert rc == 0, err
    assert json.loads(out)["components"]["EW"]["pga_cm_s2"] == pytest.approx(167.9, abs=0.1)
    elc = sorted((records_dir / "02_elcentro_1940").glob("*.AT2"))
    _bad(capsys, elc[0], *elc[1:], match="same length")
    rc, out, err = _run(capsys, *elc, "--trim", "--json")
    assert rc == 0, err
    assert json.loads(out)["npts"] == 5346


def test_help_has_example(capsys):
    rc = main(["info", "--help"])
    assert rc == 0
    assert "quakedrive info" in capsys.readouterr().out


def test_single_component_has_no_jma(capsys):
    rc, out, err = _run(capsys, DATA / "synthetic.NS", "--json")
    assert rc == 0, err
    data = json.loads(out)
    assert data["jma"] is None and "three components" in data["jma_reason"]
    assert data["components"]["NS"]["pga_cm_s2"] == 8.0


# -- bad input: one line, exit 3 --------------------------------------------------------------
def test_empty_file(tmp_path, capsys):
    p = tmp_path / "empty.NS"
    p.write_bytes(b"")
    _bad(capsys, p, match="empty")


def test_binary_garbage(tmp_path, capsys):
    p = tmp_path / "garbage.NS"
    p.write_bytes(np.random.default_rng(0).integers(0, 256, 3000, dtype=np.uint8).tobytes())
    _bad(capsys, p, match="binary")


def test_knet_header_without_data(tmp_path, capsys):
    p = tmp_path / "nodata.NS"
    p.write_text("\n".join(GOOD_KNET.splitlines()[:17]) + "\n")
    _bad(capsys, p, line=18, match="header without data")


def test_knet_truncated_data(tmp_path, capsys):
    p = tmp_path / "cut.NS"
    p.write_text(GOOD_KNET[: GOOD_KNET.rindex("100      102")])  # cut mid-way in the last line
    _bad(capsys, p, line=19, match="truncated")


def test_knet_header_cut(tmp_path, capsys):
    p = tmp_path / "cuthead.NS"
    p.write_text("\n".join(GOOD_KNET.splitlines()[:9]) + "\n")
    _bad(capsys, p, line=10, match="header ends early")


@pytest.mark.parametrize(
    "new, match",
    [
        ("Scale Factor      ", "missing scale factor"),
        ("Scale Factor      2000/8388608", "expected a scale factor"),
        ("Scale Factor      2000(gal)/0", "Y > 0"),
        ("Scale Factor      1000(gal)/1000", "wrong scale factor"),
    ],
)
def test_knet_bad_scale_factor(tmp_path, capsys, new, match):
    p = tmp_path / "scale.NS"
    p.write_text(GOOD_KNET.replace("Scale Factor      2000(gal)/1000", new))
    _bad(capsys, p, line=14, match=match)


def test_knet_scale_factor_line_missing(tmp_path, capsys):
    p = tmp_path / "noscale.NS"
    p.write_text(GOOD_KNET.replace("Scale Factor      2000(gal)/1000\n", ""))
    _bad(capsys, p, line=14, match="expected header line 'Scale Factor'")


@pytest.mark.parametrize("token", ["nan", "inf", "-Infinity"])
def test_non_finite_values(tmp_path, capsys, token):
    p = tmp_path / "nan.NS"
    p.write_text(GOOD_KNET.replace("      102 ", f" {token:>8} "))
    _bad(capsys, p, line=19, match="NaN or infinite")
    t = tmp_path / "nan.txt"
    t.write_text(f"0.0 1.0\n0.1 2.0\n0.2 {token}\n")
    _bad(capsys, t, "--columns", "time,NS", "--units", "g", line=3, match="NaN or infinite")


def test_non_numeric_tokens(tmp_path, capsys):
    p = tmp_path / "text.NS"
    p.write_text(GOOD_KNET.replace("      102 ", "     1O2 "))
    _bad(capsys, p, line=19, match="non-numeric value '1O2'")
    a = tmp_path / "TST180.AT2"
    a.write_text(GOOD_AT2.replace("-.5000000E-01", "-.5000000X-01"))
    _bad(capsys, a, line=6, match="non-numeric")
    j = tmp_path / "bad_jma.csv"
    j.write_bytes(GOOD_JMA.replace(b"-3.500,", b"-3.5a0,"))
    _bad(capsys, j, line=9, match="non-numeric")


def test_npts_disagrees_with_data(tmp_path, capsys):
    p = tmp_path / "npts.NS"
    p.write_text(GOOD_KNET.replace("Duration Time(s)  0.16", "Duration Time(s)  0.08"))
    _bad(capsys, p, line=12, match="header implies 8")
    a = tmp_path / "TST180.AT2"
    a.write_text(GOOD_AT2.replace("NPTS=     12", "NPTS=     15"))
    _bad(capsys, a, line=7, match="NPTS = 15")
    b = tmp_path / "TST090.AT2"
    b.write_text(GOOD_AT2.replace("NPTS=     12", "NPTS=     10").replace("TSTA, 180", "TSTA, 90"))
    _bad(capsys, b, line=4, match="NPTS = 10")


def test_knet_short_line_in_the_middle(tmp_path, capsys):
    lines = GOOD_KNET.splitlines()
    lines[17] = " ".join(lines[17].split()[:7])
    p = tmp_path / "short.NS"
    p.write_text("\n".join(lines) + "\n")
    _bad(capsys, p, line=18, match="expected 8")


def test_components_of_different_dt_or_length(tmp_path, capsys):
    ns = tmp_path / "TST.NS"
    ns.write_text(GOOD_KNET)
    ew = tmp_path / "TST.EW"
    ew.write_text(
        GOOD_KNET.replace("Dir.              N-S", "Dir.              E-W")
        .replace("100Hz", "50Hz")
        .replace("Duration Time(s)  0.16", "Duration Time(s)  0.32")
    )
    _bad(capsys, ns, ew, match="sampling interval 0.02 s differs from 0.01 s")
    ud = tmp_path / "TST.UD"
    ud.write_text(
        "\n".join(
            GOOD_KNET.replace("Dir.              N-S", "Dir.              U-D")
            .replace("Duration Time(s)  0.16", "Duration Time(s)  0.08")
            .splitlines()[:18]
        )
        + "\n"
    )
    rc, out, err = _run(capsys, ns, ud)
    assert rc == 3 and len(err.strip().splitlines()) == 1
    assert str(ud) in err and "8 samples differ from 16" in err


def test_unknown_format(tmp_path, capsys):
    p = tmp_path / "notes.txt"
    p.write_text("This is a letter,\nnot a strong-motion record.\n")
    line = _bad(capsys, p, match="unknown format")
    for name in ("knet", "jma-csv", "peer-at2", "text", "nied-tar"):
        assert name in line


def test_bad_encoding(tmp_path, capsys):
    p = tmp_path / "latin1.NS"
    p.write_bytes(GOOD_KNET.replace("hand-made", "caf\xe9 \xff").encode("latin-1"))
    _bad(capsys, p, line=17, match="not valid UTF-8 or Shift-JIS")
    j = tmp_path / "latin1_jma.csv"
    j.write_bytes(GOOD_JMA.replace(b"TS1", b"TS1\x80\xff"))
    _bad(capsys, j, line=1, match="Shift-JIS")


def test_jma_truncated_and_bad_rate(tmp_path, capsys):
    p = tmp_path / "cut_jma.csv"
    p.write_bytes(GOOD_JMA[:-8])  # cuts the last row to "0.000,"
    _bad(capsys, p, line=11, match="truncated row")
    q = tmp_path / "rate_jma.csv"
    q.write_bytes(GOOD_JMA.replace(b"100Hz", b"fast"))
    _bad(capsys, q, line=4, match="sampling rate")
    r = tmp_path / "nodata_jma.csv"
    r.write_bytes(GOOD_JMA[: GOOD_JMA.index(b"1.000,")])
    _bad(capsys, r, match="header without data")


def test_peer_velocity_and_missing_npts(tmp_path, capsys):
    v = tmp_path / "TST180.VT2"
    v.write_text(
        GOOD_AT2.replace("ACCELERATION", "VELOCITY").replace("UNITS OF G", "UNITS OF CM/S")
    )
    _bad(capsys, v, line=3, match="not an acceleration")
    m = tmp_path / "TST180.AT2"
    m.write_text(GOOD_AT2.replace("NPTS=     12, DT=   .0100 SEC,", "NPTS=     12,"))
    _bad(capsys, m, match="unknown format")  # no NPTS/DT: not recognised as AT2 at all
    m2 = tmp_path / "TST180b.AT2"
    m2.write_text(GOOD_AT2.replace("NPTS=     12, DT=   .0100 SEC,", "NPTS=     12,"))
    _bad(capsys, m2, "--format", "peer-at2", line=4, match="NPTS")


def test_text_missing_units_ragged_row(tmp_path, capsys):
    _bad(capsys, DATA / "synthetic.txt", "--columns", "time,NS,EW,UD", match="units")
    p = tmp_path / "ragged.csv"
    p.write_text("0.0,1,2\n0.1,1\n0.2,1,2\n")
    _bad(capsys, p, "--columns", "time,NS,EW", "--units", "g", line=2, match="row with 2 values")


def test_missing_file(tmp_path, capsys):
    _bad(capsys, tmp_path / "nope.NS", match="no such file")


def test_band_removes_baseline_drift_from_pgv_and_pgd(tmp_path, capsys):
    """--band: a 1 Hz wave packet d(t) = D w(t) sin(2 pi t) (closed-form displacement, zero at
    both ends) plus a 1 cm/s2 baseline offset.  As recorded, the offset integrates to c t^2/2 =
    800 cm over 40 s; band-passed 0.1-20 Hz, PGD is the packet's own max |d| and PGV its max |v|."""
    dt, T, D, w = 0.01, 40.0, 5.0, 2 * np.pi
    t = np.arange(int(T / dt) + 1) * dt
    env = np.sin(np.pi * t / T) ** 2
    denv = np.pi / T * np.sin(2 * np.pi * t / T)
    ddenv = 2 * (np.pi / T) ** 2 * np.cos(2 * np.pi * t / T)
    d = D * env * np.sin(w * t)
    v = D * (denv * np.sin(w * t) + env * w * np.cos(w * t))
    a = D * (ddenv * np.sin(w * t) + 2 * denv * w * np.cos(w * t) - env * w * w * np.sin(w * t))
    f = tmp_path / "packet.txt"
    np.savetxt(f, np.column_stack([t, a + 1.0]), fmt="%.9f")
    opts = ["--format", "text", "--columns", "time,EW", "--units", "cm/s2", "--json"]
    rc, out, _ = _run(capsys, f, *opts)
    raw = json.loads(out)["components"]["EW"]
    assert rc == 0 and raw["pgd_cm"] > 700.0  # the offset's c t^2 / 2
    rc, out, _ = _run(capsys, f, *opts, "--band", "0.1,20")
    data = json.loads(out)
    band = data["components"]["EW"]
    assert rc == 0 and data["processing"]["band_hz"] == [0.1, 20.0]
    # the filter's tiny low-frequency residue (~1e-4 of the acceleration) integrates twice,
    # so PGD is recovered to ~7 % (a property of filtering then integrating, not of the code);
    # the drift itself (800 cm, 160 x D) is gone
    assert band["pgd_cm"] == pytest.approx(np.abs(d).max(), rel=0.1)
    assert band["pgv_cm_s"] == pytest.approx(np.abs(v).max(), rel=0.02)


def test_band_bad_value_exits_3(tmp_path, capsys):
    f = tmp_path / "r.txt"
    np.savetxt(f, np.random.default_rng(0).standard_normal((200, 1)), fmt="%.5f")
    rc, out, err = _run(
        capsys, f, "--columns", "EW", "--units", "gal", "--dt", "0.01", "--band", "5,1"
    )
    assert rc == 3 and out == "" and len(err.strip().splitlines()) == 1 and "--band" in err
