"""The records manifest (quakedrive.manifest): parsing, paths, and every error reported at once."""

from __future__ import annotations

from pathlib import Path

import pytest

from quakedrive.errors import InputError
from quakedrive.manifest import load_manifest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "records.toml"


def _write(tmp_path: Path, text: str, files=("a.txt", "b.txt")) -> Path:
    for f in files:
        (tmp_path / f).write_text("0 1\n")
    p = tmp_path / "m.toml"
    p.write_text(text)
    return p


def test_good_manifest_resolves_paths_and_defaults(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "c.txt").write_text("0\n")
    p = _write(
        tmp_path,
        """
[[record]]
name = "one"
files = ["a.txt", "sub/c.txt"]
transverse = "EW"
format = "text"
columns = "time, NS"
units = "g"
dt = 0.02

[[record]]
name = "two"
files = "b.txt"
azimuth = 30
fig12_pga = 300
""",
    )
    one, two = load_manifest(p)
    assert one.files == ((tmp_path / "a.txt").resolve(), (tmp_path / "sub" / "c.txt").resolve())
    assert one.reader_options == {
        "format": "text",
        "columns": ["time", "NS"],
        "units": "g",
        "dt": 0.02,
    }
    assert one.transverse == "EW" and one.azimuth is None and one.fig12_pga == 800.0
    assert one.orientation() == {"transverse": "EW", "azimuth": None}
    assert two.transverse is None and two.azimuth == 30.0 and two.fig12_pga == 300.0
    assert two.orientation() == {"transverse": None, "azimuth": 30.0}
    assert two.reader_options == {}
    assert two.to_dict()["fig12_pga_cm_s2"] == 300.0


def test_every_error_reported_at_once_in_one_line(tmp_path):
    p = _write(
        tmp_path,
        """
[[record]]
name = "kobe"
files = ["a.txt", "missing.AT2"]
transverse = "NS"
azimuth = 90.0
colour = "red"

[[record]]
files = ["b.txt"]
units = "furlong"
dt = -1
fig12_pga = 0

[[record]]
name = "kobe"
files = []
transverse = "UD"
""",
    )
    with pytest.raises(InputError) as info:
        load_manifest(p)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(str(p))
    for part in (
        "missing.AT2",
        "[transverse, azimuth]",
        "colour",
        "record 2: [name] required",
        "[units]",
        "[dt]",
        "[fig12_pga]",
        "duplicate name",
        "[files] required",
        "[transverse] expected 'NS' or 'EW'",
    ):
        assert part in msg, part
    assert "10 errors" in msg


def test_syntax_error_names_the_line(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('[[record]]\nname = = "x"\nfiles = ["a"]\n')
    with pytest.raises(InputError) as info:
        load_manifest(p)
    assert info.value.line == 2 and "not valid TOML" in str(info.value)


def test_empty_missing_and_stray_keys(tmp_path):
    p = tmp_path / "empty.toml"
    p.write_text("title = 'x'\n")
    with pytest.raises(InputError, match="no \\[\\[record\\]\\] table.*|unknown top-level"):
        load_manifest(p)
    with pytest.raises(InputError, match="manifest file not found"):
        load_manifest(tmp_path / "nope.toml")


def test_cli_reports_manifest_errors_with_exit_3(tmp_path, capsys):
    pytest.importorskip("quakedrive.cli.paper")
    from quakedrive.cli import main

    p = _write(tmp_path, '[[record]]\nname = "x"\nfiles = ["gone.txt"]\n')
    rc = main(["paper", "--records", str(p), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 3
    assert len(err) == 1 and "gone.txt" in err[0] and str(p) in err[0]


def test_example_manifest_on_the_shared_records(records_dir, tmp_path):
    text = EXAMPLE.read_text().replace("../../shared/records", str(records_dir))
    p = tmp_path / "records.toml"
    p.write_text(text)
    entries = load_manifest(p)
    assert [e.name for e in entries] == [
        "JMA Kobe 1995",
        "El Centro 1940",
        "K-NET SMN002 Tottori 2000",
        "SCT Mexico 1985",
    ]
    by = {e.name: e for e in entries}
    assert by["SCT Mexico 1985"].fig12_pga == 300.0
    assert by["SCT Mexico 1985"].reader_options["units"] == "g"
    assert by["JMA Kobe 1995"].transverse == "NS"
    # the example's own relative paths resolve too (this checkout sits next to ../shared)
    if (EXAMPLE.parent / "../../shared/records").resolve() == records_dir.resolve():
        assert len(load_manifest(EXAMPLE)) == 4


@pytest.mark.parametrize("fmt", ["nied-tar", "knet", "jma-csv", "peer-at2", "text", "obspy"])
def test_every_reader_name_is_a_known_format(tmp_path, fmt):
    # the reader names of quakedrive.io's module table (docs/ARCHITECTURE.md), obspy included
    p = _write(tmp_path, f'[[record]]\nname = "r"\nfiles = "a.txt"\nformat = "{fmt}"\n')
    (entry,) = load_manifest(p)
    assert entry.reader_options == {"format": fmt}


@pytest.mark.parametrize("fmt", ["bogus", "kiknet", "KNET"])
def test_unknown_format_names_the_readers(tmp_path, fmt):
    # the manifest takes the reader names proper: aliases and other spellings are refused
    p = _write(tmp_path, f'[[record]]\nname = "r"\nfiles = "a.txt"\nformat = "{fmt}"\n')
    with pytest.raises(InputError, match=f"unknown reader '{fmt}'") as e:
        load_manifest(p)
    for name in ("nied-tar", "knet", "jma-csv", "peer-at2", "text", "obspy"):
        assert name in str(e.value)
