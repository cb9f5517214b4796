"""Failure criteria: parsing, and evaluation on hand-made rows (counted by hand)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from quakedrive import criteria
from quakedrive.criteria import (
    evaluate,
    lateral_margin,
    parse_criterion,
    read_results,
    usable_cases,
    windowed_displacement,
)
from quakedrive.errors import InputError, ParameterError


def rows(**cols) -> pd.DataFrame:
    n = len(next(iter(cols.values())))
    base = {"status": ["ok"] * n, "vehicle": ["compact"] * n}
    base.update(cols)
    return pd.DataFrame(base)


# ------------------------------------------------------------------------------ parsing


@pytest.mark.parametrize(
    "text, name, threshold",
    [
        ("lane-departure", "lane-departure", None),
        ("lane-departure=0.5", "lane-departure", 0.5),
        ("lift-off", "lift-off", 0.0),
        ("load-transfer", "load-transfer", 1.0),
        ("load-transfer=0.8", "load-transfer", 0.8),
        ("sideslip", "sideslip", 1.0),
        ("lateral-velocity=0.5", "lateral-velocity", 0.5),
        ("Yaw-Rate=0.1", "yaw-rate", 0.1),
        ("abs-acc=3", "abs-acc", 3.0),
    ],
)
def test_parse(text, name, threshold):
    c = parse_criterion(text)
    assert c.name == name
    assert c.threshold == threshold


@pytest.mark.parametrize(
    "text",
    [
        "",
        "rollover",
        "lateral-velocity",
        "yaw-rate=abc",
        "abs-acc=-1",
        "abs-acc=0",
        "yaw-rate=nan",
        "lift-off=3",
        "sideslip=0.9",
        "lane-departure=inf",
    ],
)
def test_parse_bad(text):
    with pytest.raises(ParameterError) as err:
        parse_criterion(text)
    assert err.value.name == "criterion"


def test_parse_bad_options():
    with pytest.raises(ParameterError, match="window"):
        parse_criterion("lane-departure", window="forever")
    with pytest.raises(ParameterError, match="reaction_time_s"):
        parse_criterion("lane-departure", reaction_time_s=-1.0)


def test_labels():
    assert parse_criterion("yaw-rate=0.10").label == "yaw-rate=0.1"
    assert parse_criterion("load-transfer").label == "load-transfer"
    assert parse_criterion("lane-departure").label == "lane-departure"


def test_lateral_margin_compact_car():
    # (3.5 - 1.695) / 2 = 1.805 / 2 = 0.9025 m
    assert lateral_margin(1.695) == pytest.approx(0.9025, abs=1e-12)
    assert criteria.vehicle_width("compact") == pytest.approx(1.695)
    with pytest.raises(ParameterError):
        lateral_margin(3.6)
    with pytest.raises(ParameterError, match="lane-departure=M"):
        criteria.vehicle_width("no-such-vehicle-xyz")


# ----------------------------------------------------------------------------- thresholds


def test_threshold_criteria_by_hand():
    df = rows(
        max_lateral_velocity_m_s=[0.4, 0.5, 0.6],
        max_yaw_rate_rad_s=[0.2, 0.05, 0.1],
        max_abs_acc_transverse_m_s2=[2.9, 3.0, 0.1],
        min_tyre_load_n=[100.0, 0.0, -5.0],
        max_load_transfer_ratio=[0.99, 1.0, 0.5],
        max_friction_use_front=[0.5, 1.0, 0.99],
        max_friction_use_rear=[1.0, 0.2, 0.99],
    )
    assert evaluate(df, "lateral-velocity=0.5").tolist() == [False, True, True]
    assert evaluate(df, "yaw-rate=0.1").tolist() == [True, False, True]
    assert evaluate(df, "abs-acc=3").tolist() == [False, True, False]
    assert evaluate(df, "lift-off").tolist() == [False, True, True]
    assert evaluate(df, "load-transfer").tolist() == [False, True, False]
    assert evaluate(df, "load-transfer=0.5").tolist() == [True, True, True]
    assert evaluate(df, "sideslip").tolist() == [True, True, False]
    s = evaluate(df, parse_criterion("yaw-rate=0.1"))
    assert s.name == "yaw-rate=0.1" and s.dtype == bool


def test_spin_out_fails_every_criterion_and_failed_runs_are_refused():
    df = rows(max_yaw_rate_rad_s=[0.01, 0.01], status=["ok", "spin-out"])
    assert evaluate(df, "yaw-rate=0.1").tolist() == [False, True]
    bad = rows(max_yaw_rate_rad_s=[0.01, 0.01, 0.3], status=["ok", "failed", "ok"])
    with pytest.raises(InputError, match="failed"):
        evaluate(bad, "yaw-rate=0.1")
    kept, n = usable_cases(bad)
    assert n == 1 and len(kept) == 2
    assert evaluate(kept, "yaw-rate=0.1").tolist() == [False, True]


def test_missing_and_nan_columns():
    df = rows(max_yaw_rate_rad_s=[0.01, np.nan])
    with pytest.raises(InputError) as err:
        evaluate(df, "lateral-velocity=0.5", source="sweep-out")
    assert err.value.key == "max_lateral_velocity_m_s"
    assert "sweep-out" in str(err.value)
    with pytest.raises(InputError, match="non-finite") as err:
        evaluate(df, "yaw-rate=0.1")
    assert err.value.key == "max_yaw_rate_rad_s"


# ------------------------------------------------------------------------- lane departure

ENV = [0.0, 0.1, 0.3, 0.6, 0.9, 0.95, 1.5]  # running max |Y| at t = 0, 0.5, ..., 3.0 s


def lane_rows(t_end, **extra):
    n = len(t_end)
    return rows(
        max_lateral_displacement_m=[1.5] * n,
        lateral_displacement_envelope_m=[ENV] * n,
        t_strong_motion_end_s=list(t_end),
        **extra,
    )


def test_windowed_displacement_by_hand():
    # window ends 2.0, 2.49, 2.5, 10 s: samples floor(t/0.5) = 4, 4, 5, last
    out = windowed_displacement([ENV] * 4, np.array([2.0, 2.49, 2.5, 10.0]), 0.5)
    assert out.tolist() == [0.9, 0.9, 0.95, 1.5]


def test_lane_departure_window():
    # strong motion ends at 0.5, 0.99, 1.0 s; + 1.5 s reaction -> 2.0, 2.49, 2.5 s
    df = lane_rows([0.5, 0.99, 1.0])
    # margin 0.9025 m: 0.9 stays in the lane, 0.95 leaves it
    assert evaluate(df, "lane-departure").tolist() == [False, False, True]
    # the whole run: max |Y| = 1.5 m for all
    c = parse_criterion("lane-departure", window="record")
    assert evaluate(df, c).tolist() == [True, True, True]
    # a shorter reaction time: windows end 1.0, 1.49, 1.5 s -> 0.3, 0.3, 0.6 m
    c = parse_criterion("lane-departure", reaction_time_s=0.5)
    assert evaluate(df, c).tolist() == [False, False, False]
    # an explicit margin of 0.5 m (no vehicle needed): 0.9, 0.9, 0.95 all exceed it
    c = parse_criterion("lane-departure=0.5")
    assert evaluate(df.drop(columns="vehicle"), c).tolist() == [True, True, True]
    # a wider lane: margin (3.75 - 1.695)/2 = 1.0275 m > 0.95
    c = parse_criterion("lane-departure", lane_width_m=3.75)
    assert evaluate(df, c).tolist() == [False, False, False]


def test_lane_departure_uses_envelope_interval_column():
    # envelope every 1.0 s: t_end 2.5 s -> sample 2 (0.3 m); 4.5 s -> sample 4 (0.9 m)
    df = lane_rows([1.0, 3.0], envelope_dt_s=[1.0, 1.0])
    c = parse_criterion("lane-departure=0.25")
    assert criteria.response_values(df, c).tolist() == [0.3, 0.9]


def test_lane_departure_bad_envelope():
    df = lane_rows([1.0])
    df["lateral_displacement_envelope_m"] = [[]]
    with pytest.raises(InputError) as err:
        evaluate(df, "lane-departure")
    assert err.value.key == "lateral_displacement_envelope_m"
    with pytest.raises(InputError) as err:
        evaluate(lane_rows([1.0]).drop(columns="t_strong_motion_end_s"), "lane-departure")
    assert err.value.key == "t_strong_motion_end_s"


# ---------------------------------------------------------------------------- reading


def test_read_results_directory(tmp_path):
    out = tmp_path / "sweep-out"
    out.mkdir()
    df = lane_rows([0.5, 1.0])
    df.iloc[:1].to_parquet(out / "part-0.parquet")
    df.iloc[1:].to_parquet(out / "part-1.parquet")
    back = read_results(out, ["max_lateral_displacement_m"])
    assert len(back) == 2
    assert evaluate(back, "lane-departure").tolist() == [False, True]
    with pytest.raises(InputError) as err:
        read_results(out, ["max_yaw_rate_rad_s"])
    assert err.value.key == "max_yaw_rate_rad_s" and str(out) in str(err.value)
    with pytest.raises(InputError, match="no such"):
        read_results(tmp_path / "nope")
    (tmp_path / "junk.parquet").write_text("not parquet")
    with pytest.raises(InputError, match="Parquet"):
        read_results(tmp_path / "junk.parquet")


# ------------------------------------------------------------------- QA fixes (value ranges)


@pytest.mark.parametrize(
    "text, words",
    [
        ("load-transfer=2", "(0, 1]"),  # |LTR| = |W_l - W_r| / (W_l + W_r) <= 1 (Eq. (15))
        ("load-transfer=1.0001", "(0, 1]"),
        ("load-transfer=0", "> 0"),
        ("lane-departure=1.75", "lane"),  # >= half the 3.5 m lane: no vehicle has that margin
        ("lane-departure=3.5", "lane"),
        ("lane-departure=-0.1", "> 0"),
        ("yaw-rate=inf", "> 0"),
        ("abs-acc=nan", "> 0"),
        ("lateral-velocity=-1", "> 0"),
    ],
)
def test_parse_rejects_values_out_of_range(text, words):
    with pytest.raises(ParameterError, match="criterion") as err:
        parse_criterion(text)
    assert text.partition("=")[0] in str(err.value) and words in str(err.value)


def test_value_ranges_at_their_limits_are_accepted():
    assert parse_criterion("load-transfer=1").threshold == 1.0
    assert parse_criterion("load-transfer=1e-3").threshold == 1e-3
    # a wider lane admits a wider margin: the limit follows lane_width_m
    assert parse_criterion("lane-departure=1.74").threshold == 1.74
    assert parse_criterion("lane-departure=2.0", lane_width_m=4.5).threshold == 2.0
    with pytest.raises(ParameterError, match="lane-departure"):
        parse_criterion("lane-departure=2.0", lane_width_m=3.5)
    # the dataclass checks too: evaluate() accepts a Criterion built directly
    with pytest.raises(ParameterError, match="load-transfer"):
        criteria.Criterion("load-transfer", 2.0)


def test_read_results_reads_only_the_sweep_parts(tmp_path):
    """A stray file next to the parts is ignored (was: 'not a readable Parquet table')."""
    out = tmp_path / "sweep"
    out.mkdir()
    df = rows(max_lateral_displacement_m=[0.1, 0.2, 0.3])
    df.iloc[:2].to_parquet(out / "part-0.parquet")
    df.iloc[2:].to_parquet(out / "part-1.parquet")
    (out / "notes.txt").write_text("my notes\n")
    (out / "_manifest.json").write_text("{}\n")
    (out / "spec.toml").write_text('records = "x"\n')
    back = read_results(out, ["max_lateral_displacement_m"])
    assert sorted(back["max_lateral_displacement_m"]) == [0.1, 0.2, 0.3]


def test_read_results_names_a_folder_that_is_not_a_sweep(tmp_path):
    folder = tmp_path / "docs"
    folder.mkdir()
    (folder / "notes.txt").write_text("hello\n")
    with pytest.raises(InputError, match="not a quakedrive sweep") as err:
        read_results(folder)
    assert str(folder) in str(err.value)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(InputError, match="not a quakedrive sweep"):
        read_results(empty)
