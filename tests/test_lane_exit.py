"""The whole-run lane criterion ``lane-exit`` and the paper study's lane-departure table and
figure, on results frames built here with the driver columns of the simulation (issue 11)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from quakedrive import closure, criteria, fragility
from quakedrive.errors import InputError, ParameterError
from quakedrive.studies.lane import (
    lane_departure_by_intensity,
    lane_departure_figure,
    lane_departure_summary,
)


def _frame() -> pd.DataFrame:
    """Two records x two drivers x three levels x two speeds; departures chosen by hand."""
    rows = []
    for rec, j0 in (("kobe", 5.0), ("chiba", 4.0)):
        for drv in ("none", "average"):
            for k, level in enumerate((100.0, 300.0, 900.0)):
                jma = j0 + 2.0 * np.log10(level / 100.0)  # exact scaling of the JMA intensity
                for speed in (100.0, 120.0):
                    # open loop: leaves the lane from the 2nd level at 120, from the 3rd at 100;
                    # the driver: only kobe at the top level and 120 km/h
                    if drv == "none":
                        gone = k >= (1 if speed == 120.0 else 2)
                    else:
                        gone = rec == "kobe" and k == 2 and speed == 120.0
                    exc = (0.1 * (k + 1) * speed / 100.0) if gone else 0.0
                    rows.append(
                        {
                            "record": rec,
                            "driver": drv,
                            "jma_intensity": jma,
                            "speed_kmh": speed,
                            "scale": level / 100.0,
                            "vehicle": "compact",
                            "lane_departed": gone,
                            "max_lane_excursion_m": exc,
                            "status": "ok",
                            "valid": True,
                        }
                    )
    return pd.DataFrame(rows)


# -- the criterion ------------------------------------------------------------------------------
def test_lane_exit_reads_lane_departed():
    df = _frame()
    failed = criteria.evaluate(df, "lane-exit")
    assert failed.name == "lane-exit"
    np.testing.assert_array_equal(failed.to_numpy(), df["lane_departed"].to_numpy())
    # with a value: the excursion beyond the edge must exceed it [m]
    c = criteria.parse_criterion("lane-exit=0.25")
    np.testing.assert_array_equal(
        criteria.evaluate(df, c).to_numpy(), (df["max_lane_excursion_m"] > 0.25).to_numpy()
    )
    assert c.label == "lane-exit=0.25" and c.columns == ("max_lane_excursion_m",)
    assert criteria.required_columns(criteria.parse_criterion("lane-exit")) == [
        "lane_departed",
        "max_lane_excursion_m",
    ]
    d = c.as_dict()
    assert d["window"] == "run" and d["lane_width_m"] == criteria.LANE_WIDTH_M


def test_lane_exit_fails_spin_outs_and_invalid_runs_and_refuses_failed_ones():
    df = _frame().iloc[:3].copy()
    assert not criteria.evaluate(df, "lane-exit").any()
    df.loc[0, "status"] = "spin-out"
    df.loc[1, "valid"] = False
    assert list(criteria.evaluate(df, "lane-exit")) == [True, True, False]
    df.loc[2, "status"] = "failed"
    with pytest.raises(InputError, match="failed"):
        criteria.evaluate(df, "lane-exit")


def test_lane_exit_on_results_without_the_column_says_why():
    old = _frame().drop(columns=["lane_departed", "max_lane_excursion_m"])
    with pytest.raises(InputError, match="before issue 11") as err:
        criteria.evaluate(old, "lane-exit", source="old-sweep")
    assert err.value.key == "lane_departed" and "old-sweep" in str(err.value)


def test_lane_exit_refuses_bad_values_and_options():
    df = _frame()
    df["lane_departed"] = df["lane_departed"].astype(object)
    df.loc[3, "lane_departed"] = None
    with pytest.raises(InputError, match="true/false") as err:
        criteria.evaluate(df, "lane-exit")
    assert err.value.key == "lane_departed"
    for text in ("lane-exit=0", "lane-exit=-1", "lane-exit=nan", "lane-exit=x"):
        with pytest.raises(ParameterError, match="lane-exit"):
            criteria.parse_criterion(text)
    with pytest.raises(ParameterError, match="3.5 m lane"):
        criteria.parse_criterion("lane-exit", lane_width_m=3.0)


def test_lane_exit_in_fragility_and_closure():
    df = _frame()
    df["pga_transverse_cm_s2"] = 10 ** (df["jma_intensity"] / 2.0)  # any monotone index
    fr = fragility.analyse(df, "lane-exit", indices=("jma",), n_boot=0)
    assert fr.n_failures == int(df["lane_departed"].sum()) == 7  # 3 + 3 open loop, 1 driver
    assert fr.criterion["name"] == "lane-exit"
    res = closure.analyse(df, "lane-exit", [closure.parse_rule("jma>=6")], indices=["jma"])
    o = res.rules[0]
    # closed (jma >= 6): kobe at 900 (5 + 2 log10 3 = 5.95 stays open) and chiba at none;
    # 4 + 1 departures there, 2 + 3 elsewhere (open: missed)
    closed = (df["jma_intensity"] >= 6).to_numpy()
    departed = df["lane_departed"].to_numpy()
    assert o.cases["correct_closures"] == int((closed & departed).sum()) == 3
    assert o.cases["missed_failures"] == int((~closed & departed).sum()) == 4


# -- the lane-departure table and figure --------------------------------------------------------
def test_table_counts_by_hand():
    t = lane_departure_by_intensity(_frame())
    assert list(t.columns) == [
        "record",
        "driver",
        "jma_intensity",
        "n_cases",
        "lane_departure_probability",
        "max_lane_excursion_m",
    ]
    assert len(t) == 2 * 2 * 3 and (t["n_cases"] == 2).all()
    assert list(t["record"].unique()) == ["kobe", "chiba"]
    kobe_none = t[(t.record == "kobe") & (t.driver == "none")]
    np.testing.assert_allclose(kobe_none["lane_departure_probability"], [0.0, 0.5, 1.0])
    # the largest excursion of the level: 0.1 (k + 1) u / 100 at 120 km/h
    np.testing.assert_allclose(kobe_none["max_lane_excursion_m"], [0.0, 0.24, 0.36])
    np.testing.assert_allclose(kobe_none["jma_intensity"], 5.0 + 2 * np.log10([1, 3, 9]))
    kobe_avg = t[(t.record == "kobe") & (t.driver == "average")]
    np.testing.assert_allclose(kobe_avg["lane_departure_probability"], [0.0, 0.0, 0.5])
    chiba_avg = t[(t.record == "chiba") & (t.driver == "average")]
    assert (chiba_avg["lane_departure_probability"] == 0).all()
    assert t.driver.iloc[0] == "none"  # the open loop first
    # one speed only
    t100 = lane_departure_by_intensity(_frame(), speed_kmh=100.0)
    assert (t100["n_cases"] == 1).all()
    np.testing.assert_allclose(
        t100[(t100.record == "kobe") & (t100.driver == "none")]["lane_departure_probability"],
        [0.0, 0.0, 1.0],
    )


def test_table_leaves_failed_runs_out_and_checks_columns():
    df = _frame()
    df["lane_departed"] = df["lane_departed"].astype(object)
    df.loc[0, "status"] = "failed"
    df.loc[0, "lane_departed"] = None  # as a failed row reads back from Parquet
    t = lane_departure_by_intensity(df)
    assert t["n_cases"].sum() == len(df) - 1
    with pytest.raises(InputError, match="before issue 11"):
        lane_departure_by_intensity(_frame().drop(columns=["max_lane_excursion_m"]))
    bad = _frame()
    bad.loc[2, "max_lane_excursion_m"] = -0.1
    with pytest.raises(InputError, match=">= 0"):
        lane_departure_by_intensity(bad)


def test_summary_json_has_units_in_its_keys():
    s = lane_departure_summary(lane_departure_by_intensity(_frame()))
    assert set(s) == {"kobe", "chiba"} and set(s["kobe"]) == {"none", "average"}
    d = s["kobe"]["none"]
    assert set(d) == {
        "jma_intensity",
        "n_cases",
        "lane_departure_probability",
        "max_lane_excursion_m",
    }
    assert d["lane_departure_probability"] == [0.0, 0.5, 1.0]


def test_figure_from_a_results_frame(tmp_path):
    fig = lane_departure_figure(_frame(), title="driver average against the open loop")
    assert isinstance(fig, Figure)
    axes = fig.axes
    assert len(axes) == 2
    for ax in axes:
        assert len(ax.get_lines()) == 4  # records x drivers
    # the plotted points are the table's
    y = axes[0].get_lines()[0].get_ydata()
    np.testing.assert_allclose(y, [0.0, 0.5, 1.0])
    assert axes[0].get_lines()[0].get_linestyle() == "--"  # the open loop dashed
    assert axes[0].get_lines()[1].get_linestyle() == "-"
    fig.savefig(tmp_path / "lane.png", dpi=60)
    assert (tmp_path / "lane.png").stat().st_size > 0


# -- the paper study -------------------------------------------------------------------------
SMALL = dict(
    pga_levels=(300.0, 900.0),
    speeds=(100.0,),
    progress=False,
    duration_scale=0.1,
    harmonic_freqs=(0.5, 1.0),
    report=False,
)


def _strip(summary: dict) -> dict:
    out = {k: v for k, v in summary.items() if k not in ("timings_s", "outputs")}
    return out


def _same_file(tmp_path, name: str) -> bool:
    return (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_paper_with_driver_none_is_the_paper(tmp_path):
    from quakedrive.studies.paper import run_paper

    a = run_paper(None, tmp_path / "a", **SMALL)
    b = run_paper(None, tmp_path / "b", driver="none", **SMALL)
    assert _strip(a) == _strip(b)
    assert "lane_departure" not in b and "driver" not in b["settings"]
    assert _same_file(tmp_path, "cases.csv")
    assert not (tmp_path / "b" / "lane_departure.png").exists()
    assert a["outputs"]["figures"] == b["outputs"]["figures"]
    written = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert written == sorted(p.name for p in (tmp_path / "b").iterdir())
    for name in written:  # every figure and table bit for bit (summary.json: its timings)
        assert name == "summary.json" or _same_file(tmp_path, name), name


def test_paper_refuses_an_unknown_driver_before_it_writes(tmp_path):
    from quakedrive.studies.paper import run_paper

    with pytest.raises(ParameterError, match="sleepy"):
        run_paper(None, tmp_path / "x", driver="sleepy", **SMALL)
    assert not (tmp_path / "x").exists()


def test_paper_with_a_driver_adds_the_lane_figure_and_keeps_the_claims(tmp_path):
    from quakedrive.studies.paper import run_paper

    a = run_paper(None, tmp_path / "a", **SMALL)
    b = run_paper(None, tmp_path / "b", driver="average", **SMALL)
    assert a["claims"] == b["claims"] and a["im_ranking"] == b["im_ranking"]
    assert _same_file(tmp_path, "cases.csv")
    assert b["settings"]["driver"] == "average"
    lane = b["lane_departure"]
    assert lane["driver"] == "average" and lane["driver_cases"]["n"] == 5 * 2
    assert set(lane["records"]) == {r["name"] for r in b["records"]}
    for per in lane["records"].values():
        assert set(per) == {"none", "average"}
        for d in per.values():
            assert len(d["jma_intensity"]) == 2
            assert all(0.0 <= p <= 1.0 for p in d["lane_departure_probability"])
    for f in ("lane_departure.png", "lane_departure.csv", "cases_driver.csv"):
        assert (tmp_path / "b" / f).stat().st_size > 0
    assert "lane_departure.png" in b["outputs"]["figures"]


def test_cli_lane_exit_on_old_results_exits_3_naming_the_column(tmp_path, capsys):
    from quakedrive.cli import main

    old = _frame().drop(columns=["lane_departed", "max_lane_excursion_m", "driver"])
    old["pga_transverse_cm_s2"] = 100.0 * old["scale"]
    old.to_parquet(tmp_path / "old.parquet")
    rc = main(["fragility", str(tmp_path / "old.parquet"), "--criterion", "lane-exit", "--json"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 3 and len(err) == 1
    assert "old.parquet" in err[0] and "lane_departed" in err[0] and "issue 11" in err[0]
    # the same table with the columns: the criterion runs
    _frame().assign(pga_transverse_cm_s2=lambda d: 100.0 * d["scale"]).to_parquet(
        tmp_path / "new.parquet"
    )
    rc = main(["closure", str(tmp_path / "new.parquet"), "--criterion", "lane-exit", "--json",
               "--rule", "jma>=6"])  # fmt: skip
    out = capsys.readouterr()
    assert rc == 0, out.err
