"""Plausibility checks of every record read (issue 10): corruptions the readers used to accept.

Each corruption below was read silently before (PGA 2.6e6 cm/s2, JMA intensity 95, dt 1e-300 s,
a midnight start time, latitude 999, a dropped bundle member); the spike detector must pass every
real record, and its thresholds are the ones docs/records.md justifies.
"""

from __future__ import annotations

import io
import tarfile
from pathlib import Path

import numpy as np
import pytest

from quakedrive.errors import InputError
from quakedrive.io import plausibility, read
from quakedrive.records import G_CM_S2

DATA = Path(__file__).parent / "data"
ELC = "02_elcentro_1940/RSN6_IMPVALL.I_I-ELC180-hor1.AT2"
YONAGO = "03_tottori_2000/AA06EA01.csv"


# -- the detector itself ------------------------------------------------------------------------
def _brute_spikes(acc, dt):
    """The definition of docs/records.md, written out sample by sample (independent of the
    vectorised :func:`plausibility.find_spikes`)."""
    d = np.abs(acc - np.median(acc))
    n, w = d.size, max(2, round(plausibility.SPIKE_WINDOW_S / dt))
    cand = []
    for i in range(n):
        ctx = [d[j] for j in range(max(0, i - w), min(n, i + w + 1)) if abs(j - i) > 1]
        if len(ctx) >= plausibility.SPIKE_MIN_CONTEXT and d[i] > plausibility.SPIKE_RATIO * max(
            ctx
        ):
            cand.append(i)
    near = {i + k for i in cand for k in (-1, 0, 1)}
    peak = max((d[j] for j in range(n) if j not in near), default=0.0)
    return [i for i in cand if d[i] > plausibility.SPIKE_FLOOR * peak]


@pytest.mark.parametrize("seed", range(5))
def test_find_spikes_matches_the_definition(seed):
    rng = np.random.default_rng(seed)
    dt = 0.01
    acc = rng.normal(0, 1, 600) * np.exp(-(((np.arange(600) * dt) - 3) ** 2))
    for k in rng.integers(0, 600, 3):
        acc[k] *= rng.choice([1.0, 30.0, 300.0])
    assert list(plausibility.find_spikes(acc, dt)) == _brute_spikes(acc, dt)


def test_window_max_is_the_running_maximum():
    """Against the definition (a max per window) and scipy.ndimage's maximum_filter1d (an
    independent implementation), for window sizes around the block boundaries."""
    from scipy.ndimage import maximum_filter1d

    rng = np.random.default_rng(7)
    for n in (1, 2, 7, 100, 1001):
        x = np.abs(rng.normal(0, 1, n))
        for size in sorted({s for s in (1, 2, 3, 10, n) if s <= n}):
            got = plausibility.window_max(x, size)
            assert got.size == n - size + 1
            assert np.array_equal(got, [x[k : k + size].max() for k in range(n - size + 1)])
            ref = maximum_filter1d(x, size=size, mode="constant", cval=0.0, origin=-(size // 2))
            assert np.array_equal(got, ref[: n - size + 1])


def test_a_sine_and_its_peak_are_not_spikes():
    t = np.arange(0, 20, 0.01)
    acc = 300 * np.sin(2 * np.pi * 1.3 * t) * np.exp(-(((t - 8) / 3) ** 2))
    assert plausibility.find_spikes(acc, 0.01).size == 0
    acc[1234] = 5 * 300  # one sample five times the record's peak
    assert list(plausibility.find_spikes(acc, 0.01)) == [1234]
    acc[1235] = 4 * 300  # a two-sample burst is still a spike
    assert 1234 in plausibility.find_spikes(acc, 0.01)


def test_every_real_record_passes(records_dir):
    """The detector's thresholds leave every real record in ../shared/records alone (the
    formats this branch reads; samples of other formats are read by their readers once they
    exist, through io.read, so they get the same check)."""
    groups = [
        sorted((records_dir / "01_kobe_1995_JMA_Kobe").glob("*.AT2")),
        sorted((records_dir / "03_tottori_2000").glob("SMN*")),
        [records_dir / YONAGO],
        sorted((records_dir / "samples/kiknet").glob("*")),
        sorted((records_dir / "samples/knet").glob("CHB*")),
    ]
    groups += [[p] for p in sorted((records_dir / "02_elcentro_1940").glob("*.AT2"))]
    n = 0
    for files in groups:
        gm = read(*files)
        n += len(gm.components)
        for c in gm.components.values():
            assert plausibility.find_spikes(c.acc, gm.dt).size == 0
    texts = [
        ("04_mexico_1985_SCT/sct190985.txt", dict(columns=["time", "NS", "EW", "UD"], units="g")),
        ("04_mexico_1985_SCT/SCT18509.txt", dict(columns=["EW"], units="cm/s2", dt=0.01)),
        (
            "02_elcentro_1940/alt_unverified/elcentro_NS_full.dat",
            dict(columns=["time", "NS"], units="g"),
        ),
        (
            "02_elcentro_1940/alt_unverified/Imperial_Valley_El_Centro_9_EW.dat",
            dict(columns=["time", "EW"], units="cm/s2"),
        ),
    ]
    for name, kw in texts:
        n += len(read(records_dir / name, **kw).components)
    n += len(read(records_dir / "samples/knet/test.knet", format="knet").components)
    assert n == 25


def test_sample_samples_of_other_formats_pass(records_dir):
    """COSMOS, CSMIP/DMG and UNAM samples, parsed here by their fixed layouts (their readers
    belong to another module), are no spikes either."""
    cosmos = next((records_dir / "samples/cosmos").glob("*.V2c")).read_text().splitlines()
    i = next(k for k, ln in enumerate(cosmos) if "acceleration pts" in ln)
    vals = np.array([float(ln) for ln in cosmos[i + 1 : i + 42001]])  # Format=(1E15.6)
    assert plausibility.find_spikes(vals, 0.005).size == 0
    unam = (records_dir / "samples/unam/CUP50401.012").read_text(errors="replace").splitlines()
    i = max(k for k, ln in enumerate(unam) if ln.startswith("---------+"))
    tab = np.array([[float(x) for x in ln.split()] for ln in unam[i + 1 :] if ln.strip()])
    for j in range(3):
        assert plausibility.find_spikes(tab[:, j], 0.004).size == 0
    dmg = (records_dir / "samples/dmg/CE89146.V2").read_text(errors="replace").splitlines()
    i = next(k for k, ln in enumerate(dmg) if "points of accel data" in ln)
    vals = [float(ln[k : k + 10]) for ln in dmg[i + 1 : i + 1501] for k in range(0, 80, 10)]
    assert plausibility.find_spikes(np.array(vals), 0.005).size == 0


# -- the corruptions of the issue --------------------------------------------------------------
def test_peer_two_bytes_deleted_in_one_sample(records_dir, tmp_path):
    lines = (records_dir / ELC).read_text().splitlines(keepends=True)
    k = lines[100].index("E-0", 20)
    lines[100] = lines[100][: k + 1] + lines[100][k + 3 :]  # "-.7341448E-01" -> "-.7341448E1"
    bad = tmp_path / "RSN6_IMPVALL.I_I-ELC180-hor1.AT2"
    bad.write_text("".join(lines))
    with pytest.raises(InputError, match=r"AT2:101: component NS sample 48\d .*spike"):
        read(bad)
    gm = read(bad, allow_implausible=True)  # the explicit override reads it
    assert abs(gm["NS"]).max() > 5000


def test_peer_exponent_blows_past_the_ceiling(records_dir, tmp_path):
    lines = (records_dir / ELC).read_text().splitlines(keepends=True)
    lines[100] = lines[100].replace("E-01", "E+04", 1)  # the 2.6e6 cm/s2 kind of value
    bad = tmp_path / "elc.AT2"
    bad.write_text("".join(lines))
    with pytest.raises(InputError, match=r"elc.AT2:101: .*above the 9806.65 cm/s2 \(10 g\)"):
        read(bad)


def test_jma_csv_exponent_in_one_value(records_dir, tmp_path):
    rows = (records_dir / YONAGO).read_bytes().split(b"\n")
    rows[5000] = rows[5000].replace(b",", b"E+05,", 1)
    bad = tmp_path / "AA06EA01.csv"
    bad.write_bytes(b"\n".join(rows))
    with pytest.raises(InputError, match=r"AA06EA01.csv:5001: component NS sample 4993 .*10 g"):
        read(bad)


def test_tiny_dt_refused_with_its_line(records_dir, tmp_path):
    bad = tmp_path / "elc.AT2"
    bad.write_text((records_dir / ELC).read_text().replace("DT=   .0100", "DT=1e-300"))
    with pytest.raises(InputError, match=r"elc.AT2:4: \[dt\]: sampling interval 1e-300 s"):
        read(bad)


def test_text_dt_range_and_ceiling(tmp_path):
    p = tmp_path / "t.txt"
    p.write_text("\n".join(f"{0.1 * np.sin(k / 3):.5f}" for k in range(200)) + "\n")
    with pytest.raises(InputError, match=r"\[dt\]: sampling interval 1e\+300 s"):
        read(p, columns=["NS"], units="g", dt=1e300)
    with pytest.raises(InputError, match=r"\[dt\]: sampling interval 1e-05 s"):
        read(p, columns=["NS"], units="g", dt=1e-5)
    assert read(p, columns=["NS"], units="g", dt=0.01).npts == 200
    p.write_text("\n".join(f"{300 * np.sin(k / 3):.3f}" for k in range(200)) + "\n")
    with pytest.raises(InputError, match="10 g.*wrong units"):  # cm/s2 values declared as g
        read(p, columns=["NS"], units="g", dt=0.01)
    assert abs(read(p, columns=["NS"], units="cm/s2", dt=0.01)["NS"]).max() < 10 * G_CM_S2


def test_text_line_numbers_skip_comments(tmp_path):
    rows = [f"{k * 0.01:.2f} {np.sin(k / 5):.4f}" for k in range(300)]
    rows[150] = "1.50 55.0"
    body = ["# header", "# more"] + rows[:100] + ["# a comment in the data"] + rows[100:]
    p = tmp_path / "t.txt"
    p.write_text("\n".join(body) + "\n")
    with pytest.raises(InputError, match=r"t.txt:154: component NS sample 150 "):
        read(p, columns=["time", "NS"], units="cm/s2")


@pytest.mark.parametrize(
    "old, new, match",
    [
        # a date without its time used to be read as midnight
        (b"2000 10 06 13 30 10", b"2000 10 06", r":6: \[INITIAL TIME\]: expected INITIAL TIME"),
        # a year that overflows datetime raised OverflowError (found by the campaign)
        (b"2000 10 06", b"99999999999 10 06", r":6: \[INITIAL TIME\]"),
        (b"35.5000", b"999.0", r"\[LAT\]: impossible coordinate"),
        (b"133.2500", b"1e308", r"\[LON\]: impossible coordinate"),
    ],
)
def test_jma_header_corruptions(old, new, match):
    from quakedrive.io.jma_csv import read_jma_csv

    raw = (DATA / "synthetic_jma.csv").read_bytes()
    assert old in raw
    with pytest.raises(InputError, match=match):
        read_jma_csv("x.csv", content=raw.replace(old, new))


def test_knet_impossible_station_coordinates():
    from quakedrive.io.knet import read_knet

    raw = (DATA / "synthetic.NS").read_bytes().replace(b"35.5000", b"999.0")
    with pytest.raises(InputError, match=r":7: \[Station Lat.\]: impossible coordinate '999.0'"):
        read_knet("x.NS", content=raw)


def test_shared_check_refuses_impossible_station_coordinates():
    from dataclasses import replace

    gm = read(DATA / "synthetic_jma.csv")
    bad = replace(gm, station=replace(gm.station, latitude=999.0))
    with pytest.raises(InputError, match=r"\[latitude\]: station latitude 999.0 deg"):
        plausibility.check_record(bad)


def test_header_count_disagreeing_with_the_samples():
    from dataclasses import replace

    gm = read(DATA / "synthetic.AT2")
    assert gm.metadata["header_npts_NS"] == gm.npts
    bad = replace(gm, metadata={**gm.metadata, "header_npts_NS": gm.npts + 1})
    with pytest.raises(InputError, match="has 12 samples but its header states 13"):
        plausibility.check_record(bad)


def test_bundle_with_a_corrupt_member_names_it(records_dir, tmp_path):
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        for comp in ("NS", "EW", "UD"):
            data = (records_dir / f"03_tottori_2000/SMN0020010061330.{comp}").read_bytes()
            if comp == "UD":
                data = b"Orgin" + data[5:]  # a corrupt header: used to be dropped silently
            info = tarfile.TarInfo(f"SMN0020010061330.{comp}")
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    p = tmp_path / "b.tar.gz"
    p.write_bytes(buf.getvalue())
    with pytest.raises(InputError, match=r"b.tar.gz!SMN0020010061330.UD: bundle member is not"):
        read(p)
