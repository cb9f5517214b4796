"""quakedrive.sweep: spec validation, case enumeration and ids, the Parquet store, resume, and
the Dask orchestration on a real LocalCluster of 2 worker processes."""

from __future__ import annotations

import itertools
import os
import signal
import sys
import textwrap
import time
from dataclasses import replace
from pathlib import Path

import cloudpickle
import numpy as np
import pandas as pd
import psutil
import pytest

from quakedrive.errors import InputError
from quakedrive.sweep import (
    COLUMNS,
    case_id,
    enumerate_tasks,
    failed_rows,
    load_spec,
    read_results,
    remaining_tasks,
    run_sweep,
    store,
    write_part,
)

# the fake runners below are defined here: send them to the workers by value
cloudpickle.register_pickle_by_value(sys.modules[__name__])

DT = 0.01


def write_record(path: Path, seed: int, n: int = 400, amp: float = 100.0) -> Path:
    """A short synthetic 3-component record as a text file: columns NS, EW, UD [cm/s2]."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    env = np.sin(np.pi * t / t[-1]) ** 2
    acc = amp * env[:, None] * rng.standard_normal((n, 3))
    np.savetxt(path, acc, fmt="%.6f")
    return path


SPEC_TEMPLATE = """\
records = {records}
reader_options = {{ format = "text", columns = ["NS", "EW", "UD"], units = "cm/s2", dt = {dt} }}
pga_cm_s2 = {pga}
speed_kmh = {speeds}
vehicles = ["compact"]
{extra}
"""


def make_spec(
    tmp_path: Path,
    n_records: int = 2,
    pga=(100.0, 300.0),
    speeds=(100.0, 120.0),
    extra: str = "",
    name: str = "spec.toml",
) -> Path:
    data = tmp_path / "data"
    data.mkdir(exist_ok=True)
    for i in range(n_records):
        write_record(data / f"st{i:02d}.txt", seed=i)
    spec = tmp_path / name
    spec.write_text(
        SPEC_TEMPLATE.format(
            records='"data/*.txt"', dt=DT, pga=list(pga), speeds=list(speeds), extra=extra
        )
    )
    return spec


def fake_runner(task):
    """Stands in for simulate_batch: rows with values that depend on the case only."""
    rows = []
    for c in task.cases:
        rows.append(
            {
                "case_id": c.case_id,
                "record": task.record.name,
                "station": task.record.name,
                "vehicle": task.vehicle.label,
                "speed_kmh": c.speed_kmh,
                "pga_target_cm_s2": c.pga_cm_s2,
                "max_lateral_velocity_m_s": c.pga_cm_s2 * c.speed_kmh * 1e-5,
                "lateral_displacement_envelope_m": [0.0, c.speed_kmh],
                "status": "ok",
                "message": "",
                "events": "[]",
            }
        )
    return pd.DataFrame(rows)


def slow_runner(task):
    time.sleep(0.25)
    return fake_runner(task)


@pytest.fixture(scope="module")
def client(process_client):
    return process_client


# -- spec -----------------------------------------------------------------------------------
def test_spec_reads_glob_records_and_counts(tmp_path):
    spec = load_spec(make_spec(tmp_path, n_records=3, pga=(100, 200, 300), speeds=(80, 100)))
    assert [r.name for r in spec.records] == ["st00", "st01", "st02"]
    assert spec.records[0].file_keys == ("data/st00.txt",)
    assert spec.records[0].reader_options["columns"] == ["NS", "EW", "UD"]
    assert spec.n_cases == 3 * 1 * 2 * 3


def test_glob_groups_files_by_stem(tmp_path):
    d = tmp_path / "knet"
    d.mkdir()
    for stem in ("AAA001", "BBB002"):
        for comp in ("NS", "EW", "UD"):
            (d / f"{stem}.{comp}").write_text("x\n")
    (tmp_path / "s.toml").write_text(
        'records = ["knet/*.NS", "knet/*.EW", "knet/*.UD"]\nspeed_kmh = [100]\n'
        'vehicles = ["compact"]\n'
    )
    spec = load_spec(tmp_path / "s.toml")
    assert [r.name for r in spec.records] == ["AAA001", "BBB002"]
    assert sorted(Path(f).name for f in spec.records[1].files) == [
        "BBB002.EW",
        "BBB002.NS",
        "BBB002.UD",
    ]
    assert spec.pga_cm_s2 is None  # omitted: records run unscaled
    # one K-NET component per station brings the station's other components along
    (tmp_path / "s2.toml").write_text(
        'records = "knet/*.NS"\nspeed_kmh = [100]\nvehicles = ["compact"]\n'
    )
    spec2 = load_spec(tmp_path / "s2.toml")
    assert [r.file_keys for r in spec2.records] == [r.file_keys for r in spec.records]
    assert len(spec2.records[0].files) == 3


def test_bad_spec_reports_every_error_at_once(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text(
        textwrap.dedent(
            """\
            records = "nowhere/*.NS"
            pga_cm_s2 = [100, -5]
            speed_kmh = "fast"
            vehicles = ["no-such-car"]
            azimuths = [400]
            band_hz = [10, 0.2]
            batch_size = 0
            colour = "red"
            """
        )
    )
    with pytest.raises(InputError) as ei:
        load_spec(p)
    msg = str(ei.value)
    assert "\n" not in msg and msg.startswith(str(p))
    for key in (
        "records",
        "pga_cm_s2",
        "speed_kmh",
        "vehicles",
        "azimuths",
        "band_hz",
        "batch_size",
        "colour",
    ):
        assert f"[{key}]" in msg, key
    assert "8 errors" in msg


def test_single_error_names_the_key(tmp_path):
    p = make_spec(tmp_path, speeds=(100, 100))
    with pytest.raises(InputError) as ei:
        load_spec(p)
    assert ei.value.key == "speed_kmh" and "distinct" in str(ei.value)


def test_spec_not_toml_names_the_line(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text('records = "a"\nspeed_kmh = [100,\n')
    with pytest.raises(InputError) as ei:
        load_spec(p)
    assert "not valid TOML" in str(ei.value)


# -- cases ----------------------------------------------------------------------------------
def test_tasks_are_the_cartesian_product(tmp_path):
    spec = load_spec(
        make_spec(
            tmp_path,
            n_records=2,
            pga=(100, 200, 300),
            speeds=(80, 100, 120),
            extra="azimuths = [0, 45]",
        )
    )
    tasks = enumerate_tasks(spec)
    assert len(tasks) == 2 * 1 * 2  # record x vehicle x azimuth
    got = [
        (t.record.name, t.vehicle.label, t.azimuth_deg, c.pga_cm_s2, c.speed_kmh)
        for t in tasks
        for c in t.cases
    ]
    want = list(
        itertools.product(
            ["st00", "st01"], ["compact"], [0.0, 45.0], [100.0, 200.0, 300.0], [80.0, 100.0, 120.0]
        )
    )
    assert sorted(got) == sorted(want) and len(got) == spec.n_cases == 36
    ids = [c.case_id for t in tasks for c in t.cases]
    assert len(set(ids)) == len(ids)
    assert len({t.task_id for t in tasks}) == len(tasks)


@pytest.mark.parametrize("batch_size", [1, 2, 3, 4, 7, 9, 100])
def test_batch_size_splits_into_rectangular_blocks(tmp_path, batch_size):
    spec = load_spec(
        make_spec(
            tmp_path,
            n_records=1,
            pga=(100, 200, 300),
            speeds=(80, 100, 120),
            extra=f"batch_size = {batch_size}",
        )
    )
    tasks = enumerate_tasks(spec)
    cases = [(c.pga_cm_s2, c.speed_kmh) for t in tasks for c in t.cases]
    assert sorted(cases) == sorted(itertools.product([100.0, 200.0, 300.0], [80.0, 100.0, 120.0]))
    for t in tasks:
        assert t.n_cases <= batch_size
        assert [(c.pga_cm_s2, c.speed_kmh) for c in t.cases] == list(
            itertools.product(t.levels, t.speeds_kmh)
        )


def test_case_ids_are_stable_and_depend_on_every_field(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = load_spec(make_spec(tmp_path / "a"))
    # the same spec and data in another folder, loaded from another cwd, give the same ids
    cwd = os.getcwd()
    try:
        os.chdir(tmp_path)
        b = load_spec(Path("b") / make_spec(tmp_path / "b").name)
    finally:
        os.chdir(cwd)
    ids_a = [c.case_id for t in enumerate_tasks(a) for c in t.cases]
    ids_b = [c.case_id for t in enumerate_tasks(b) for c in t.cases]
    assert ids_a == ids_b and a.spec_hash == b.spec_hash
    assert all(len(i) == 20 and int(i, 16) >= 0 for i in ids_a)
    # each field of the id changes it
    rec, veh = a.records[0], a.vehicles[0]
    base = case_id(rec, veh, None, 100.0, 300.0)
    variants = [
        case_id(replace(rec, name="other"), veh, None, 100.0, 300.0),
        case_id(replace(rec, file_keys=("data/x.txt",)), veh, None, 100.0, 300.0),
        case_id(rec, replace(veh, key="heavy.toml"), None, 100.0, 300.0),
        case_id(rec, veh, 90.0, 100.0, 300.0),
        case_id(replace(rec, transverse="EW"), veh, None, 100.0, 300.0),
        case_id(rec, veh, None, 120.0, 300.0),
        case_id(rec, veh, None, 100.0, 301.0),
        case_id(rec, veh, None, 100.0, None),
    ]
    assert len({base, *variants}) == 1 + len(variants)
    # integers and floats of the same value are the same case
    assert case_id(rec, veh, None, 100, 300) == base


def test_remaining_tasks_skips_done_cases(tmp_path):
    tasks = enumerate_tasks(load_spec(make_spec(tmp_path)))
    done = {c.case_id for c in tasks[0].cases} | {tasks[1].cases[0].case_id}
    rest = remaining_tasks(tasks, done)
    left = [c.case_id for t in rest for c in t.cases]
    all_ids = {c.case_id for t in tasks for c in t.cases}
    assert sorted(left) == sorted(all_ids - done)


# -- store ----------------------------------------------------------------------------------
def test_parts_are_atomic_and_dedupe(tmp_path):
    tasks = enumerate_tasks(load_spec(make_spec(tmp_path)))
    out = tmp_path / "out"
    out.mkdir()
    df = fake_runner(tasks[0])
    write_part(out, tasks[0].task_id, df)
    write_part(out, tasks[0].task_id, df)  # the same task twice: one part
    # a torn part left by a crash mid-write, and a metadata file, are ignored by readers
    (out / f"{store.TMP_PREFIX}deadbeef.parquet").write_bytes(b"PAR1 torn")
    (out / store.MANIFEST_NAME).write_text("{}")
    (out / store.SPEC_NAME).write_text("x = 1")
    back = pd.read_parquet(out)
    assert len(back) == len(df) == tasks[0].n_cases
    assert list(back.columns) == list(COLUMNS)
    # a part written under another name with the same cases is deduplicated by case_id
    write_part(out, "copy", df)
    assert len(pd.read_parquet(out)) == 2 * len(df)
    res = read_results(out)
    assert len(res) == len(df) and res["case_id"].is_unique
    assert res["lateral_displacement_envelope_m"].iloc[0].tolist() == [0.0, 100.0]


def test_failed_rows_fill_the_schema(tmp_path):
    tasks = enumerate_tasks(load_spec(make_spec(tmp_path)))
    df = failed_rows(tasks[0], "cannot read\n the record")
    out = tmp_path / "o"
    out.mkdir()
    write_part(out, tasks[0].task_id, df)
    back = pd.read_parquet(out)
    assert (back["status"] == "failed").all()
    assert back["message"].iloc[0] == "cannot read the record"
    assert back["max_yaw_rate_rad_s"].isna().all()


def test_run_task_rows_are_their_cases_one_by_one(tmp_path):
    """Each row of a levels x speeds task (in process, no Dask) is its own case: the same
    numbers as a one-case simulate_batch run of that (pga, speed) on the prepared motion."""
    from quakedrive.io import read
    from quakedrive.simulation import prepare, simulate_batch
    from quakedrive.sweep.runner import run_task

    levels, speeds = (120.0, 250.0, 380.0), (60.0, 110.0)
    spec = load_spec(make_spec(tmp_path, n_records=1, pga=levels, speeds=speeds))
    (task,) = enumerate_tasks(spec)
    df = run_task(task)
    assert (df.status != "failed").all()
    assert df.case_id.tolist() == [c.case_id for c in task.cases]
    gm = read(
        tmp_path / "data" / "st00.txt",
        format="text",
        columns=["NS", "EW", "UD"],
        units="cm/s2",
        dt=DT,
    )
    motion = prepare(gm, transverse="NS", band=(0.2, 10.0))
    for (_, row), (p, v) in zip(df.iterrows(), itertools.product(levels, speeds), strict=True):
        assert (row.pga_target_cm_s2, row.speed_kmh) == (p, v)
        one = simulate_batch(motion, pgas_cm_s2=[p], speeds_kmh=[v]).iloc[0]
        np.testing.assert_allclose(row.pga_transverse_cm_s2, p, rtol=1e-12)
        for col in (
            "scale",
            "pgv_transverse_cm_s",
            "max_lateral_velocity_m_s",
            "max_yaw_rate_rad_s",
            "max_lateral_displacement_m",
        ):
            np.testing.assert_allclose(row[col], one[col], rtol=1e-10, atol=0, err_msg=col)


# -- orchestration on a LocalCluster ---------------------------------------------------------
def test_sweep_rows_equal_the_product_and_resume_does_nothing(tmp_path, client):
    spec_path = make_spec(tmp_path, n_records=3, pga=(100, 200), speeds=(80, 100, 120))
    spec = load_spec(spec_path)
    out = tmp_path / "out"
    res = run_sweep(spec, out, client=client, runner=fake_runner)
    assert res.run_cases == res.total_cases == 18 and res.run_tasks == 3
    df = pd.read_parquet(out)
    assert len(df) == 18 and df["case_id"].is_unique
    got = sorted(zip(df.record, df.pga_target_cm_s2, df.speed_kmh, strict=True))
    assert got == sorted(
        itertools.product(["st00", "st01", "st02"], [100.0, 200.0], [80.0, 100.0, 120.0])
    )
    np.testing.assert_allclose(
        df.max_lateral_velocity_m_s, df.pga_target_cm_s2 * df.speed_kmh * 1e-5
    )
    man = store.read_manifest(out)
    assert man["total_cases"] == 18 and man["state"] == "complete"
    assert man["spec_sha256"] == spec.spec_hash
    assert (out / store.SPEC_NAME).read_text() == spec_path.read_text()
    # resumed: nothing to do, nothing rewritten
    mtimes = {p: p.stat().st_mtime_ns for p in store.part_files(out)}
    again = run_sweep(spec, out, client=client, runner=fake_runner, resume=True)
    assert again.run_cases == 0 and again.skipped_cases == 18
    assert {p: p.stat().st_mtime_ns for p in store.part_files(out)} == mtimes
    # without --resume the folder is refused; with another spec too
    with pytest.raises(InputError, match="already holds a sweep"):
        run_sweep(spec, out, client=client, runner=fake_runner)
    other = load_spec(make_spec(tmp_path, n_records=3, speeds=(80, 100), name="other.toml"))
    with pytest.raises(InputError, match="differs from the spec"):
        run_sweep(other, out, client=client, runner=fake_runner, resume=True)


def test_resume_runs_only_missing_cases(tmp_path, client):
    spec = load_spec(make_spec(tmp_path, n_records=4, extra="batch_size = 2"))
    out = tmp_path / "out"
    run_sweep(spec, out, client=client, runner=fake_runner)
    parts = store.part_files(out)
    assert len(parts) == 8
    for p in parts[:3]:
        p.unlink()
    res = run_sweep(spec, out, client=client, runner=fake_runner, resume=True)
    assert res.run_tasks == 3 and res.run_cases == 6
    df = read_results(out)
    assert len(df) == spec.n_cases == 16 and len(pd.read_parquet(out)) == 16


def test_a_runner_error_becomes_failed_rows(tmp_path, client):
    def half_broken(task):
        if task.record.name == "st01":
            raise RuntimeError("boom")
        return fake_runner(task)

    spec = load_spec(make_spec(tmp_path, n_records=3))
    out = tmp_path / "out"
    res = run_sweep(spec, out, client=client, runner=half_broken)
    df = read_results(out)
    assert len(df) == 12 and res.summary["failed"] == 4 and res.summary["ok"] == 8
    bad = df[df.record == "st01"]
    assert (bad.status == "failed").all()
    assert bad.message.str.contains("RuntimeError: boom").all()


def test_a_killed_worker_loses_and_duplicates_nothing(tmp_path, client):
    spec = load_spec(make_spec(tmp_path, n_records=12, pga=(100,), speeds=(100,)))
    out = tmp_path / "out"
    pids = list(client.run(os.getpid).values())
    assert len(pids) == 2

    import threading

    def killer():
        # kill one worker process once the sweep has written a part (so it is mid-sweep)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not store.part_files(out):
            time.sleep(0.02)
        time.sleep(0.1)
        os.kill(pids[0], signal.SIGKILL)
        killed[:] = [True, len(store.part_files(out))]

    killed = [False, 0]

    th = threading.Thread(target=killer)
    th.start()
    res = run_sweep(spec, out, client=client, runner=slow_runner)
    th.join()
    assert 1 <= killed[1] < 12  # the kill came mid-sweep
    n_parts_at_end = len(store.part_files(out))
    assert n_parts_at_end == 12 and res.run_tasks == 12
    df = pd.read_parquet(out)
    assert len(df) == 12 and df["case_id"].is_unique
    assert (df.status == "ok").all()
    try:  # the killed worker is gone (or a zombie until its nanny reaps it)
        assert psutil.Process(pids[0]).status() == psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        pass
    client.wait_for_workers(2, timeout=30)  # the nanny restarts it for the next tests


# -- the real runner: io.read -> prepare -> simulate_batch ------------------------------------
def test_results_equal_simulate_batch_run_directly(tmp_path, client):
    from quakedrive import intensity
    from quakedrive.io import read
    from quakedrive.simulation import prepare, simulate_batch

    levels, speeds, azimuths = (150.0, 400.0), (100.0, 120.0), (30.0, 90.0)
    spec = load_spec(
        make_spec(tmp_path, n_records=2, pga=levels, speeds=speeds, extra="azimuths = [30, 90]")
    )
    out = tmp_path / "out"
    res = run_sweep(spec, out, client=client)
    assert res.summary["failed"] == 0 and res.run_tasks == 4
    df = pd.read_parquet(out)
    assert len(df) == spec.n_cases == 16 and df.case_id.is_unique
    for name in ("st00", "st01"):
        gm = read(
            tmp_path / "data" / f"{name}.txt",
            format="text",
            columns=["NS", "EW", "UD"],
            units="cm/s2",
            dt=DT,
        )
        for az in azimuths:
            motion = prepare(gm, azimuth=az, band=(0.2, 10.0))
            direct = simulate_batch(motion, pgas_cm_s2=levels, speeds_kmh=speeds)
            got = df[(df.record == name) & (df.azimuth_deg == az)].sort_values(
                ["pga_target_cm_s2", "speed_kmh"]
            )
            assert len(got) == len(direct) == 4
            for col in direct.columns:
                if col == "vehicle":
                    continue
                a, b = got[col].tolist(), direct[col].tolist()
                if col in ("events", "status", "message", "valid", "validity", "driver"):
                    assert a == b, col
                elif col == "lateral_displacement_envelope_m":
                    for x, y in zip(a, b, strict=True):
                        np.testing.assert_allclose(x, y, rtol=1e-12, atol=0)
                else:
                    np.testing.assert_allclose(a, b, rtol=1e-10, atol=0, err_msg=col)
            # the measures the sweep scales by linearity, against the scaled motion itself
            np.testing.assert_allclose(got.pga_transverse_cm_s2, got.pga_target_cm_s2, rtol=1e-12)
            for f, (_, row) in zip(got.scale, got.iterrows(), strict=True):
                y = motion.scaled(f).y
                np.testing.assert_allclose(row.pgd_transverse_cm, intensity.pgd(y, DT), rtol=1e-9)
                np.testing.assert_allclose(row.si_cm_s, intensity.si_value(y, DT), rtol=1e-9)
                np.testing.assert_allclose(
                    row.arias_m_s, intensity.arias_intensity(y, DT), rtol=1e-9
                )
    assert set(direct.columns) <= set(df.columns)  # every summary column is stored
    assert list(df.columns[: len(COLUMNS) - 3]) == list(COLUMNS[:-3])
    assert list(df.columns[-3:]) == ["events", "status", "message"]
    assert (df.station == df.record).all()  # text files carry no station code


def test_unscaled_records_and_a_failing_record(tmp_path, client):
    from quakedrive.io import read
    from quakedrive.simulation import prepare

    spec_path = make_spec(tmp_path, n_records=2, pga=(1.0,), speeds=(100.0,))
    text = spec_path.read_text().replace("pga_cm_s2 = [1.0]\n", "")
    spec_path.write_text(text)
    (tmp_path / "data" / "broken.txt").write_text("1.0 2.0 3.0\nthis is not a number\n")
    spec = load_spec(spec_path)
    assert spec.pga_cm_s2 is None and spec.n_cases == 3
    out = tmp_path / "out"
    res = run_sweep(spec, out, client=client)
    df = read_results(out).set_index("record")
    assert res.summary == {**res.summary, "cases": 3, "ok": 2, "failed": 1}
    assert df.loc["broken", "status"] == "failed"
    assert "cannot read the record" in df.loc["broken", "message"]
    assert "broken.txt" in df.loc["broken", "message"]
    gm = read(
        tmp_path / "data" / "st00.txt",
        format="text",
        columns=["NS", "EW", "UD"],
        units="cm/s2",
        dt=DT,
    )
    motion = prepare(gm, transverse="NS")
    row = df.loc["st00"]
    assert row.status == "ok" and row.scale == 1.0 and np.isnan(row.pga_target_cm_s2)
    assert row.azimuth_deg == 90.0  # transverse NS -> road bearing 90 deg
    np.testing.assert_allclose(row.pga_transverse_cm_s2, np.abs(motion.y).max(), rtol=1e-12)


def extra_column_runner(task):
    """Fails at once for st00; slower full results (with a column beyond COLUMNS) otherwise."""
    if task.record.name == "st00":
        return failed_rows(task, "bad record")
    time.sleep(0.3)
    df = fake_runner(task)
    df["extra_count"] = 7
    return df


def test_all_parts_share_one_schema_whatever_finishes_first(tmp_path, client):
    spec = load_spec(make_spec(tmp_path, n_records=3))
    out = tmp_path / "out"
    run_sweep(spec, out, client=client, runner=extra_column_runner)
    df = pd.read_parquet(out)  # the failed part, written first, has the extra column too
    assert len(df) == 12 and "extra_count" in df
    assert df[df.record == "st00"].extra_count.isna().all()
    assert (df[df.record != "st00"].extra_count == 7).all()
    # every task failing: the base schema
    out2 = tmp_path / "out2"
    res = run_sweep(spec, out2, client=client, runner=lambda t: failed_rows(t, "no"))
    assert res.summary["failed"] == 12
    assert list(pd.read_parquet(out2).columns) == list(COLUMNS)


def test_real_records_through_a_manifest(tmp_path, client, records_dir):
    """JMA Kobe and SCT (real files, two readers) at 200 and 400 cm/s2: the paper's trends."""
    kobe = records_dir / "01_kobe_1995_JMA_Kobe"
    sct = records_dir / "04_mexico_1985_SCT" / "sct190985.txt"
    manifest = tmp_path / "records.toml"
    manifest.write_text(
        textwrap.dedent(
            f"""\
            [[record]]
            name = "JMA Kobe 1995"
            files = ["{kobe}/RSN1106_KOBE_KJM000.AT2", "{kobe}/RSN1106_KOBE_KJM090.AT2",
                     "{kobe}/RSN1106_KOBE_KJM-UP.AT2"]
            transverse = "NS"

            [[record]]
            name = "SCT Mexico 1985"
            files = ["{sct}"]
            format = "text"
            columns = ["time", "NS", "EW", "UD"]
            units = "g"
            transverse = "EW"
            """
        )
    )
    spec_path = tmp_path / "real.toml"
    spec_path.write_text(
        'records = "records.toml"\npga_cm_s2 = [200, 400]\nspeed_kmh = [100]\n'
        'vehicles = ["compact"]\n'
    )
    spec = load_spec(spec_path)
    out = tmp_path / "out"
    res = run_sweep(spec, out, client=client)
    df = read_results(out).set_index(["record", "pga_target_cm_s2"])
    assert res.summary["cases"] == 4 and res.summary["failed"] == 0
    assert set(df.azimuth_deg) == {90.0, 0.0}  # NS -> 90, EW -> 0
    for rec in ("JMA Kobe 1995", "SCT Mexico 1985"):
        lo, hi = df.loc[(rec, 200.0)], df.loc[(rec, 400.0)]
        # the JMA filter is linear: doubling the motion adds 2 log10(2) to the intensity
        assert hi.jma_intensity - lo.jma_intensity == pytest.approx(2 * np.log10(2), abs=1e-9)
        assert hi.arias_m_s == pytest.approx(4 * lo.arias_m_s, rel=1e-9)
        # Figs. 13-14: the maxima grow almost linearly with PGA
        for col in ("max_lateral_velocity_m_s", "max_yaw_rate_rad_s"):
            assert 1.6 < hi[col] / lo[col] < 2.4, (rec, col)
    # Figs. 13-14: SCT gives larger responses per PGA than Kobe; Fig. 15: its PGV is larger
    sct4, kobe4 = df.loc[("SCT Mexico 1985", 400.0)], df.loc[("JMA Kobe 1995", 400.0)]
    for col in ("max_lateral_velocity_m_s", "max_yaw_rate_rad_s", "pgv_transverse_cm_s"):
        assert sct4[col] > kobe4[col], col


def test_vehicle_toml_files_are_a_sweep_dimension(tmp_path, client):
    from quakedrive.io import read
    from quakedrive.simulation import prepare, simulate_batch

    (tmp_path / "heavy.toml").write_text('name = "heavy"\nm2 = 1600.0\niz = 950.0\n')
    spec_path = make_spec(tmp_path, n_records=1, pga=(300.0,), speeds=(100.0,))
    spec_path.write_text(
        spec_path.read_text().replace(
            'vehicles = ["compact"]', 'vehicles = ["compact", "heavy.toml"]'
        )
    )
    spec = load_spec(spec_path)
    assert [v.label for v in spec.vehicles] == ["compact", "heavy.toml"]
    assert spec.vehicles[1].digest and spec.n_cases == 2
    out = tmp_path / "out"
    run_sweep(spec, out, client=client)
    df = read_results(out).set_index("vehicle")
    gm = read(
        tmp_path / "data" / "st00.txt",
        format="text",
        columns=["NS", "EW", "UD"],
        units="cm/s2",
        dt=DT,
    )
    motion = prepare(gm, transverse="NS")
    for label, ref in (("compact", "compact"), ("heavy.toml", str(tmp_path / "heavy.toml"))):
        direct = simulate_batch(motion, pgas_cm_s2=[300.0], speeds_kmh=[100.0], vehicle=ref)
        np.testing.assert_allclose(
            df.loc[label, "max_yaw_rate_rad_s"], direct.max_yaw_rate_rad_s.iloc[0], rtol=1e-10
        )
    assert df.loc["compact", "max_yaw_rate_rad_s"] != df.loc["heavy.toml", "max_yaw_rate_rad_s"]
    # the vehicle file's bytes are part of the spec hash: editing it blocks a resume
    (tmp_path / "heavy.toml").write_text('name = "heavy"\nm2 = 1700.0\n')
    with pytest.raises(InputError, match="differs from the spec"):
        run_sweep(load_spec(spec_path), out, client=client, resume=True)
    # a bad vehicle file is a spec error naming the vehicle file's key
    (tmp_path / "heavy.toml").write_text("mass = 3\n")
    with pytest.raises(InputError) as ei:
        load_spec(spec_path)
    assert "[vehicles]" in str(ei.value) and "mass" in str(ei.value)


def test_real_knet_station_by_glob(tmp_path, client, records_dir):
    """A glob of K-NET .NS files: each brings its .EW and .UD; the station code is the file's."""
    folder = records_dir / "03_tottori_2000"
    spec_path = tmp_path / "knet.toml"
    spec_path.write_text(
        f'records = "{folder}/SMN*.NS"\ntransverse = "EW"\npga_cm_s2 = [300]\n'
        'speed_kmh = [100]\nvehicles = ["compact"]\n'
    )
    spec = load_spec(spec_path)
    assert [r.name for r in spec.records] == ["SMN0020010061330"]
    assert sorted(Path(f).suffix for f in spec.records[0].files) == [".EW", ".NS", ".UD"]
    out = tmp_path / "out"
    run_sweep(spec, out, client=client)
    row = read_results(out).iloc[0]
    assert row.status == "ok", row.message
    assert row.station == "SMN002" and row.azimuth_deg == 0.0
    assert row.pga_transverse_cm_s2 == pytest.approx(300.0, rel=1e-12)


def test_check_out_refuses_a_foreign_non_empty_folder(tmp_path):
    from quakedrive.errors import InputError
    from quakedrive.sweep.orchestrate import _check_out

    out = tmp_path / "foreign"
    out.mkdir()
    assert _check_out(None, out, resume=False) is True  # empty: a fresh sweep may start
    (out / "data.csv").write_text("1,2\n")
    for resume in (False, True):
        with pytest.raises(InputError, match="not a quakedrive sweep") as err:
            _check_out(None, out, resume=resume)
        assert str(out) in str(err.value)
