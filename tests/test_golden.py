"""Regression guard: the outputs of the synthetic default are the stored pre-refactor numbers.

The golden file ``tests/data/golden_pre_refactor.json`` was written by this module
(``QUAKEDRIVE_WRITE_GOLDEN=1 python -m pytest tests/test_golden.py``) from the code as it was
before the issue-9 restructuring (branch i9, first commit).  It is NOT an independent check of
the physics (the other tests are): it shows that moving code changed no number -- the paper
summary (claims, index ranking, Figs. 4, 9, 12), the per-case table of the study, a small sweep
table, and the JSON of ``quakedrive fragility`` and ``quakedrive closure`` on that sweep.

Regenerate it only for a change that is meant to change numbers, and say so in the commit.
"""

from __future__ import annotations

import json
import logging
import math
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

GOLDEN = Path(__file__).parent / "data" / "golden_pre_refactor.json"
WRITE = os.environ.get("QUAKEDRIVE_WRITE_GOLDEN") == "1"
DT = 0.01
#: the paper study, small: every figure and claim, 2 levels x 2 speeds
PAPER = dict(
    pga_levels=(200.0, 600.0),
    speeds=(100.0, 120.0),
    duration_scale=0.2,
    harmonic_freqs=(0.2, 1.0, 3.0),
    report=False,
)
CASE_COLUMNS = (
    "record",
    "pga_level_cm_s2",
    "speed_kmh",
    "scale",
    "pga_transverse_cm_s2",
    "pgv_transverse_cm_s",
    "jma_intensity",
    "si_cm_s",
    "max_lateral_velocity_m_s",
    "max_yaw_rate_rad_s",
    "max_lateral_displacement_m",
    "max_abs_acc_transverse_m_s2",
    "min_tyre_load_n",
    "status",
)
SPEC = """\
records = "data/*.txt"
reader_options = {{ format = "text", columns = ["NS", "EW", "UD"], units = "cm/s2", dt = {dt} }}
pga_cm_s2 = [100.0, 250.0, 500.0, 900.0]
speed_kmh = [100.0, 120.0]
vehicles = ["compact"]
"""
CRITERION = ["--criterion", "yaw-rate=0.02"]


def _write_record(path: Path, seed: int, n: int = 400, amp: float = 100.0) -> None:
    """A short seeded 3-component record as text: columns NS, EW, UD [cm/s2]."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    env = np.sin(np.pi * t / t[-1]) ** 2
    np.savetxt(path, amp * env[:, None] * rng.standard_normal((n, 3)), fmt="%.6f")


def _plain(obj):
    """JSON types: numpy scalars and arrays converted, NaN -> None."""
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _paper(tmp: Path) -> dict:
    from quakedrive.studies.paper import run_paper

    summary = run_paper(None, tmp / "paper", **PAPER)
    summary.pop("timings_s")
    summary["outputs"].pop("out_dir")
    cases = pd.read_csv(tmp / "paper" / "cases.csv")
    return {"summary": summary, "cases": _plain(cases[list(CASE_COLUMNS)].to_dict("list"))}


def _sweep(tmp: Path) -> tuple[Path, dict]:
    from distributed import Client

    from quakedrive.sweep import read_results, run_sweep

    (tmp / "data").mkdir()
    for i in range(3):
        _write_record(tmp / "data" / f"st{i:02d}.txt", seed=i, amp=60.0 * (i + 1))
    (tmp / "spec.toml").write_text(SPEC.format(dt=DT))
    out = tmp / "sweep"
    with Client(
        processes=False,
        n_workers=1,
        threads_per_worker=1,
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as client:
        run_sweep(tmp / "spec.toml", out, client=client)
    df = read_results(out).sort_values("case_id").reset_index(drop=True)
    df = df.drop(columns=["task_id", "message"])
    return out, _plain(df.to_dict("list"))


def _cli_json(capsys, argv: list[str]) -> dict:
    from quakedrive.cli import main

    capsys.readouterr()
    code = main(argv)
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(captured.out)


def _outputs(tmp: Path, capsys) -> dict:
    out, sweep = _sweep(tmp)
    argv = [str(out), *CRITERION, "--json"]
    fragility = _cli_json(capsys, ["fragility", *argv, "--bootstrap", "20"])
    closure = _cli_json(
        capsys,
        ["closure", *argv, "--rule", "pga>=300", "--rule", "jma>=4"],
    )
    for d in (fragility, closure):  # the results folder is a temporary path
        d.pop("results", None)
        d.pop("source", None)
    return {"paper": _paper(tmp), "sweep": sweep, "fragility": fragility, "closure": closure}


#: float tolerance: relative, and absolute for values near zero.  The golden file was written
#: on an Intel machine with AVX-512 (2026-12); on an AMD EPYC (Zen 3, AVX2 only) the same code
#: gives displacement-type numbers (PGD, lateral drift, yaw angle: double integrals, which
#: grow an ulp of the input) up to 3.9e-10 relative (2.5e-15 rad) apart, and everything else
#: within 5e-12: numpy and OpenBLAS choose their kernels by CPU (sums, sin, LAPACK), which
#: changes last bits (here, NPY_DISABLE_CPU_FEATURES=X86_V3 or OPENBLAS_CORETYPE=Prescott
#: alone move some of them).  1e-9 is the bound the kernel work keeps (issue 14).
REL_TOL = 1e-9
ABS_TOL = 1e-12


def _same(got, want, where: str = "") -> None:
    """Equal structure and values; floats equal to :data:`REL_TOL` relative or
    :data:`ABS_TOL` absolute (the same arithmetic up to the machine's kernels)."""
    if isinstance(want, dict):
        assert isinstance(got, dict), where
        assert sorted(got) == sorted(want), f"{where}: keys {sorted(got)} != {sorted(want)}"
        for k in want:
            _same(got[k], want[k], f"{where}.{k}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _same(g, w, f"{where}[{i}]")
    elif isinstance(want, float) and not isinstance(want, bool):
        assert isinstance(got, (int, float)), f"{where}: {got!r} != {want!r}"
        assert math.isclose(got, want, rel_tol=REL_TOL, abs_tol=ABS_TOL), (
            f"{where}: {got} != {want}"
        )
    else:
        assert got == want, f"{where}: {got!r} != {want!r}"


#: names changed since the golden file was written (old -> new), the values are the same:
#: the paper's SI column took the one name of quakedrive.indices (issue 9)
RENAMED = {"si_transverse_cm_s": "si_cm_s"}
#: keys added since (not numbers of the old outputs): the processing log of each record; the
#: validity columns of issue 10 (every golden case is within the model's validity: checked below)
ADDED = {"processing", "valid", "validity", "deck", "ground_pga_transverse_cm_s2"}
ADDED |= {"t_two_wheel_lift_s"}  # issue 12: a new column (inf/null without a two-wheel lift)
#: issue 11: the driver and lane-departure columns ("none", inf, False, 0 in the open loop)
ADDED |= {"driver", "t_driver_start_s", "lane_departed", "t_lane_departure_s"}
ADDED |= {"max_lane_excursion_m", "lane_returned", "max_steering_wheel_deg"}
ADDED |= {"max_steering_wheel_rate_deg_s"}
#: issue 11, braking: new columns (no braking in the golden runs: checked below)
ADDED |= {"t_stop_s", "distance_m", "final_speed_kmh", "brake_demand_met", "max_wheel_slip_ratio"}
ADDED |= {"driver"}  # issue 11: the sweep's driver column ("none": the open loop)


def _renamed(obj):
    if isinstance(obj, dict):
        return {RENAMED.get(k, k): _renamed(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_renamed(v) for v in obj]
    return RENAMED.get(obj, obj) if isinstance(obj, str) else obj


def _without_added(obj):
    if isinstance(obj, dict):
        return {k: _without_added(v) for k, v in obj.items() if k not in ADDED}
    if isinstance(obj, list):
        return [_without_added(v) for v in obj]
    return obj


def test_outputs_equal_the_pre_refactor_numbers(tmp_path, capsys):
    got = json.loads(json.dumps(_outputs(tmp_path, capsys), allow_nan=False))
    if WRITE:
        GOLDEN.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
        pytest.skip(f"wrote {GOLDEN}")
    want = _renamed(json.loads(GOLDEN.read_text()))
    _same(_without_added(got), want, "golden")
    assert got["sweep"]["valid"] and all(v is True for v in got["sweep"]["valid"])
    assert all(v is True for v in got["sweep"]["brake_demand_met"])
    assert all(v is None for v in got["sweep"]["t_stop_s"])  # inf: no car stopped
