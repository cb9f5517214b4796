"""K-NET / KiK-net ASCII reader and NIED bundles: real files, ObsPy, hand-made files."""

from __future__ import annotations

import io
import re
import tarfile
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import pytest

from quakedrive.errors import InputError
from quakedrive.io import knet, nied_tar, read

DATA = Path(__file__).parent / "data"
SMN = "03_tottori_2000/SMN0020010061330"
CHB = "samples/knet/CHB0031412312349"
AICH = "samples/kiknet/AICH040010061330"


def _raw(path: Path) -> tuple[list[str], np.ndarray]:
    """Independent parse: the 17 header lines and the integer counts (numpy only)."""
    lines = path.read_text().splitlines()
    return lines[:17], np.array(" ".join(lines[17:]).split(), dtype=np.int64)


def _header_value(hdr: list[str], label: str) -> str:
    return next(ln[len(label) :].strip() for ln in hdr if ln.startswith(label))


# -- hand-made file: closed form --------------------------------------------------------------
def test_synthetic_closed_form():
    gm = read(DATA / "synthetic.NS")
    # counts 100 + d with mean exactly 100, 2000(gal)/1000 = 2 gal per count
    d = np.array([0, 1, -1, 0, 4, -4, 0, 0, 0, 0, 2, -2, 0, 0, 0, 0], dtype=float)
    np.testing.assert_allclose(gm["NS"], 2.0 * d, rtol=0, atol=1e-12)
    assert gm.dt == pytest.approx(0.01)
    assert gm.npts == 16
    assert gm.station.code == "TST001"
    assert gm.station.latitude == 35.5 and gm.station.height_m == 12.0
    # Record Time 13:30:26 less the 15 s logger delay
    assert gm.start_time == datetime(2000, 10, 6, 13, 30, 11)
    assert gm.metadata["offset_removed_cm_s2_NS"] == pytest.approx(200.0)
    assert gm.metadata["header_max_acc_cm_s2_NS"] == 8.0


def test_wrong_scale_factor_is_caught_by_max_acc(tmp_path):
    good = (DATA / "synthetic.NS").read_text()
    p = tmp_path / "bad.NS"
    p.write_text(good.replace("2000(gal)/1000", "1000(gal)/1000"))
    with pytest.raises(InputError, match="Max. Acc.") as e:
        read(p)
    assert e.value.line == 14
    gm = read(p, check_max_acc=False)  # the user can opt out
    assert np.max(np.abs(gm["NS"])) == pytest.approx(4.0)


def test_duration_errors_name_header_line_12(tmp_path):
    # the K-NET header's 12th line is "Duration Time(s)"; the synthetic file has 16 samples
    # at 100 Hz (0.16 s)
    good = (DATA / "synthetic.NS").read_text()
    assert good.splitlines()[11].startswith("Duration Time(s)")
    line12 = good.splitlines()[11]
    cases = {
        "must be > 0": "0",
        "not a whole number of samples": "0.155",
        "16 samples but the header implies 15": "0.15",
    }
    for message, value in cases.items():
        p = tmp_path / "dur.NS"
        p.write_text(good.replace(line12, f"Duration Time(s)  {value}"))
        with pytest.raises(InputError, match=message) as e:
            read(p)
        assert e.value.line == 12 and e.value.key == "Duration Time(s)"


# -- real files -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name",
    [f"{SMN}.{c}" for c in ("NS", "EW", "UD")]
    + [f"{CHB}.{c}" for c in ("NS", "EW", "UD")]
    + [f"{AICH}.{c}" for c in ("NS2", "EW2", "UD2")]
    + ["samples/knet/test.knet"],
)
def test_pga_equals_header_max_acc(records_dir, name):
    path = records_dir / name
    hdr, counts = _raw(path)
    max_text = _header_value(hdr, "Max. Acc. (gal)")
    decimals = len(max_text.split(".")[1])
    gm = read(path, check_max_acc=False)  # the comparison is done here, not by the reader
    (comp,) = gm.names
    pga = float(np.max(np.abs(gm[comp])))
    assert abs(pga - float(max_text)) <= 0.5 * 10.0**-decimals + 1e-9
    # and the samples are counts x X / Y with the mean removed
    m = re.match(r"(\S+)\(gal\)/(\S+)", _header_value(hdr, "Scale Factor"))
    scale = float(m.group(1)) / float(m.group(2))
    np.testing.assert_allclose(gm[comp], (counts - counts.mean()) * scale, rtol=0, atol=1e-9)
    freq = float(_header_value(hdr, "Sampling Freq(Hz)").rstrip("Hz"))
    assert gm.npts == round(float(_header_value(hdr, "Duration Time(s)")) * freq)


def test_three_knet_components_one_record(records_dir):
    gm = read(*(records_dir / f"{SMN}.{c}" for c in ("NS", "EW", "UD")))
    assert gm.names == ("NS", "EW", "UD")
    assert gm.npts == 24000 and gm.dt == pytest.approx(0.01)
    assert gm.station.code == "SMN002" and gm.station.network == "K-NET"
    assert gm.station.latitude == pytest.approx(35.4714)
    assert gm.station.longitude == pytest.approx(133.0682)
    # PROVENANCE.md: 150.5 / 175.1 / 105.4 gal
    for c, v in (("NS", 150.5), ("EW", 175.1), ("UD", 105.4)):
        assert np.max(np.abs(gm[c])) == pytest.approx(v, abs=0.05)
    assert gm.metadata["magnitude"] == 7.3


def test_kiknet_direction_codes_map_to_components(records_dir):
    for ext, code, comp in (("NS2", "4", "NS"), ("EW2", "5", "EW"), ("UD2", "6", "UD")):
        path = records_dir / f"{AICH}.{ext}"
        hdr, _ = _raw(path)
        assert _header_value(hdr, "Dir.") == code  # the sample really holds codes 4/5/6
        gm = read(path)
        assert gm.names == (comp,)
        assert gm.metadata["sensor"] == "surface"
        assert gm.station.network == "KiK-net"
    gm = read(*(records_dir / f"{AICH}.{e}" for e in ("NS2", "EW2", "UD2")))
    assert gm.names == ("NS", "EW", "UD") and gm.dt == pytest.approx(0.005)


def test_kiknet_code_against_extension(tmp_path):
    good = (DATA / "synthetic.NS").read_text()
    p = tmp_path / "X.NS1"  # borehole N-S
    p.write_text(good.replace("Dir.              N-S", "Dir.              1"))
    gm = read(p)
    assert gm.names == ("NS",) and gm.metadata["sensor"] == "borehole"
    q = tmp_path / "Y.NS2"  # code 1 (borehole) in a surface-named file
    q.write_text(p.read_text())
    with pytest.raises(InputError, match="disagrees with the file extension") as e:
        read(q)
    assert e.value.line == 13
    r = tmp_path / "Z.EW2"  # code 4 (N-S) in an E-W file
    r.write_text(good.replace("Dir.              N-S", "Dir.              4"))
    with pytest.raises(InputError, match="disagrees"):
        read(r)


@pytest.mark.parametrize(
    "name", [f"{SMN}.NS", f"{CHB}.EW", f"{AICH}.UD2", "samples/knet/test.knet"]
)
def test_agrees_with_obspy(records_dir, name):
    obspy = pytest.importorskip("obspy")
    path = records_dir / name
    tr = obspy.read(str(path), format="KNET")[0]
    ref = tr.data.astype(np.float64) * tr.stats.calib * 100.0  # calib is m/s2 per count
    ref -= ref.mean()
    gm = read(path)
    (comp,) = gm.names
    np.testing.assert_allclose(gm[comp], ref, rtol=1e-12, atol=1e-9)
    assert gm.dt == pytest.approx(tr.stats.delta, rel=1e-12)
    assert gm.station.code == tr.stats.station
    # ObsPy gives UTC (JST - 9 h) of the first sample; quakedrive keeps JST
    assert gm.start_time == tr.stats.starttime.datetime + timedelta(hours=9)
    assert comp == tr.stats.channel[:2]


# -- NIED bundles -----------------------------------------------------------------------------
def _tar(members: list[tuple[str, bytes]], gz: bool = True, links: tuple = ()) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz" if gz else "w") as tar:
        for name, data in members:
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
        for name, target in links:
            info = tarfile.TarInfo(name)
            info.type = tarfile.SYMTYPE
            info.linkname = target
            tar.addfile(info)
    return buf.getvalue()


def _component_files(station: str = "TST001", ext=("NS", "EW", "UD")) -> list[tuple[str, bytes]]:
    good = (DATA / "synthetic.NS").read_text()
    out = []
    for e in ext:
        comp = e[:2]
        direction = {"NS": "N-S", "EW": "E-W", "UD": "U-D"}[comp]
        if e[2:]:
            direction = str({"NS": 1, "EW": 2, "UD": 3}[comp] + (3 if e[2:] == "2" else 0))
        text = good.replace("Dir.              N-S", f"Dir.              {direction}")
        text = text.replace("TST001", station)
        out.append((f"{station}0010061330.{e}", text.encode()))
    return out


def test_bundle_reads_station_record(records_dir, tmp_path):
    members = [
        (f"20001006133000/{SMN.split('/')[1]}.{c}", (records_dir / f"{SMN}.{c}").read_bytes())
        for c in ("NS", "EW", "UD")
    ]
    # one member gzip-compressed inside the tar, as NIED does
    name, data = members[2]
    members[2] = (name + ".gz", nied_tar.gzip_bytes(data))
    p = tmp_path / "20001006133000.knt.tar.gz"
    p.write_bytes(_tar(members))
    gm = read(p)
    ref = read(*(records_dir / f"{SMN}.{c}" for c in ("NS", "EW", "UD")))
    assert gm.names == ("NS", "EW", "UD")
    for c in gm.names:
        np.testing.assert_array_equal(gm[c], ref[c])
    assert gm.start_time == ref.start_time and gm.station == ref.station
    assert all(s.startswith(str(p) + "!") for s in gm.sources)


def test_bundle_kiknet_sensor_choice(tmp_path):
    files = _component_files("TSTH01", ("NS1", "EW1", "UD1", "NS2", "EW2", "UD2"))
    # make the borehole files distinguishable: half the counts' deviation -> half the acc
    bore = []
    for name, data in files[:3]:
        t = data.decode().replace("  104 ", "  102 ").replace("   96 ", "   98 ")
        t = t.replace("Max. Acc. (gal)   8.000", "Max. Acc. (gal)   4.000")
        bore.append((name, t.encode()))
    p = tmp_path / "kik.tar.gz"
    p.write_bytes(_tar(bore + files[3:]))
    surf = read(p)
    assert surf.metadata["sensor"] == "surface" and np.max(np.abs(surf["NS"])) == 8.0
    hole = read(p, sensor="borehole")
    assert hole.metadata["sensor"] == "borehole" and np.max(np.abs(hole["NS"])) == 4.0


def test_bundle_several_stations_and_safety(tmp_path):
    members = _component_files("TST001") + _component_files("TST002")
    members.append(("../../../../tmp/evil.NS", members[0][1]))  # traversal name
    p = tmp_path / "two.tar"
    p.write_bytes(_tar(members, gz=False, links=(("link.NS", "/etc/passwd"),)))
    with pytest.raises(InputError, match="TST001, TST002"):
        read(p)
    gm = read(p, station="TST002")
    assert gm.station.code == "TST002" and gm.names == ("NS", "EW", "UD")
    # the traversal member is only a display name: TST001 then has NS twice -> clear error
    with pytest.raises(InputError, match="given twice"):
        read(p, station="TST001")
    assert not Path("/tmp/evil.NS").exists()
    # links are skipped, never followed
    names = [n for n, _ in nied_tar.list_members(p)]
    assert not any(n.endswith("link.NS") for n in names)
    with pytest.raises(InputError, match="no station 'XYZ'"):
        read(p, station="XYZ")


def test_bundle_size_limit(tmp_path, monkeypatch):
    p = tmp_path / "big.tar.gz"
    p.write_bytes(_tar(_component_files()))
    monkeypatch.setattr(nied_tar, "MAX_MEMBER_BYTES", 200)
    with pytest.raises(InputError, match="limit"):
        read(p)


def test_bundle_truncated(tmp_path):
    data = _tar(_component_files())
    p = tmp_path / "cut.tar.gz"
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match=r"truncated|corrupt"):
        read(p)


def test_is_format_sniffs_content_not_extension(tmp_path):
    p = tmp_path / "renamed.dat"
    p.write_bytes((DATA / "synthetic.NS").read_bytes())
    assert knet.is_format(p, p.read_bytes()[:64])
    assert read(p).names == ("NS",)
    assert not knet.is_format(p, b"PEER NGA STRONG MOTION")
