"""Sweeps with drivers (``drivers = [...]``, ``[braking]``): spec validation, population
expansion, case ids and hashes, the tasks and what the worker passes to ``simulate_batch``."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from quakedrive.driver import get_driver, sample_population
from quakedrive.driver.braking import BrakingScenario
from quakedrive.errors import InputError
from quakedrive.sweep import case_id, enumerate_tasks, load_spec, run_sweep
from quakedrive.sweep.cases import make_task
from quakedrive.sweep.drivers import case_key, driver_key, params_digest
from quakedrive.sweep.runner import driver_options, run_task
from quakedrive.sweep.spec import RecordSpec, VehicleSpec
from test_sweep_decks import _spec  # the same two records and levels


def _driver_file(tmp_path: Path, text: str = "[parameters]\nreaction_time_s = 0.7\n") -> Path:
    d = tmp_path / "drivers"
    d.mkdir(exist_ok=True)
    (p := d / "quick.toml").write_text('name = "quick"\nbase = "attentive"\n' + text)
    return p


def _ids(spec, which=None) -> list[str]:
    return [
        c.case_id
        for t in enumerate_tasks(spec)
        if which is None or (t.driver is not None and t.driver.label == which)
        for c in t.cases
    ]


# -- the spec --------------------------------------------------------------------------------
def test_drivers_of_every_form(tmp_path):
    _driver_file(tmp_path)
    spec = load_spec(
        _spec(
            tmp_path,
            'drivers = ["none", "average", "drivers/quick.toml", { population = 3, seed = 7 }]\n',
        )
    )
    labels = [d.label for d in spec.drivers]
    assert labels == ["none", "average", "drivers/quick.toml"] + [
        f"population-7-{i}" for i in range(3)
    ]
    assert spec.drivers[0].params is None and spec.drivers[0].key is None
    assert spec.drivers[1].params == get_driver("average")
    quick = spec.drivers[2].params
    assert quick.reaction_time_s == 0.7 and quick.name == "quick"
    assert quick.near_distance_m == get_driver("attentive").near_distance_m  # its base
    assert spec.n_cases == 2 * 2 * 1 * 6  # records x levels x speeds x drivers
    tasks = enumerate_tasks(spec)
    assert sum(t.n_cases for t in tasks) == spec.n_cases
    assert len({c.case_id for t in tasks for c in t.cases}) == spec.n_cases
    assert [t.driver.label for t in tasks[:6]] == labels  # record, ..., driver, levels x speeds


def test_population_is_the_seeded_draw_and_reproducible(tmp_path):
    a = load_spec(_spec(tmp_path, "drivers = [{ population = 4, seed = 11 }]\n"))
    b = load_spec(_spec(tmp_path, "drivers = [{ population = 4, seed = 11 }]\n"))
    c = load_spec(_spec(tmp_path, "drivers = [{ population = 4, seed = 12 }]\n"))
    drawn = sample_population(4, 11)
    assert [d.params for d in a.drivers] == drawn == [d.params for d in b.drivers]
    assert [d.label for d in a.drivers] == [f"population-11-{i}" for i in range(4)]
    assert _ids(a) == _ids(b) and a.spec_hash == b.spec_hash
    assert [d.params.reaction_time_s for d in c.drivers] != [d.reaction_time_s for d in drawn]
    assert not set(_ids(a)) & set(_ids(c))
    # every drawn driver differs from the others (its values, so its case ids)
    assert len({params_digest(d.params) for d in a.drivers}) == 4


def test_population_base_and_file(tmp_path):
    (tmp_path / "pop.toml").write_text(
        'base = "average"\n[distributions.reaction_time_s]\ndist = "uniform"\n'
        'low = 0.5\nhigh = 0.6\nsource = "test"\n'
    )
    spec = load_spec(
        _spec(
            tmp_path,
            'drivers = [{ population = 5, seed = 3, file = "pop.toml", base = "startled" }]\n',
        )
    )
    startled = get_driver("startled")
    for d in spec.drivers:
        assert 0.5 <= d.params.reaction_time_s < 0.6
        assert d.params.phase_margin_deg == startled.phase_margin_deg  # the base's
    assert spec.canonical()["drivers"] == [d.key for d in spec.drivers]


def test_braking_table(tmp_path):
    spec = load_spec(
        _spec(
            tmp_path,
            'drivers = ["average"]\n[braking]\nwarning_time_s = 2.0\ndecel_g = 0.3\n'
            "target_speed_kmh = 20.0\n",
        )
    )
    assert spec.braking == BrakingScenario(2.0, 0.3, 20.0)
    task = enumerate_tasks(spec)[0]
    assert task.braking == spec.braking
    opts = driver_options(task)
    assert opts["driver"] == get_driver("average") and opts["braking"] == spec.braking
    # the ids and the hash know the scenario
    plain = load_spec(_spec(tmp_path, 'drivers = ["average"]\n'))
    assert not set(_ids(spec)) & set(_ids(plain)) and spec.spec_hash != plain.spec_hash
    assert "braking" in spec.canonical() and "braking" not in plain.canonical()


@pytest.mark.parametrize(
    "extra,key",
    [
        ("drivers = []\n", r"\[drivers\]"),
        ('drivers = "sleepy"\n', r"drivers\[1\].*sleepy"),
        ('drivers = ["none", "sleepy"]\n', r"drivers\[2\].*sleepy"),
        ("drivers = [3]\n", r"drivers\[1\]"),
        ('drivers = ["nofile.toml"]\n', r"drivers\[1\].*nofile.toml"),
        ('drivers = ["drivers/quick.toml"]\n', r"drivers\[1\].*reaction_time_s"),
        ("drivers = [{ population = 0, seed = 1 }]\n", r"drivers\[1\].population"),
        ("drivers = [{ population = 2.5, seed = 1 }]\n", r"drivers\[1\].population"),
        ("drivers = [{ population = 2 }]\n", r"drivers\[1\].seed"),
        ("drivers = [{ population = 2, seed = -1 }]\n", r"drivers\[1\].seed"),
        ("drivers = [{ population = 2, seed = true }]\n", r"drivers\[1\].seed"),
        ("drivers = [{ population = 2, seed = 1, size = 3 }]\n", r"drivers\[1\].size"),
        ('drivers = [{ population = 2, seed = 1, base = "x" }]\n', r"drivers\[1\].base"),
        ('drivers = [{ population = 2, seed = 1, file = "no.toml" }]\n', r"drivers\[1\].file"),
        ("drivers = [{ population = 2, seed = 1, file = 3 }]\n", r"drivers\[1\].file"),
        ('drivers = ["average", "average"]\n', r"\[drivers\].*repeated: average"),
        (
            "drivers = [{ population = 2, seed = 1 }, { population = 3, seed = 1 }]\n",
            r"\[drivers\].*population-1-0",
        ),
        ("[braking]\ndecel_g = 0.3\n", r"\[braking\].*needs a driver.*default"),
        ('drivers = ["none", "average"]\n[braking]\ndecel_g = 0.3\n', r"\[braking\].*none"),
        ('drivers = ["average"]\n[braking]\ndecel_g = 3.0\n', r"\[braking.decel_g\]"),
        ('drivers = ["average"]\n[braking]\nwarning_time_s = -1\n', r"braking.warning_time_s"),
        ('drivers = ["average"]\n[braking]\nwarning_s = 1.0\n', r"\[braking.warning_s\]"),
        ('drivers = ["average"]\nbraking = 3\n', r"\[braking\].*table"),
    ],
)
def test_bad_drivers_and_braking_name_the_key(tmp_path, extra, key):
    _driver_file(tmp_path, "[parameters]\nreaction_time_s = -1.0\n")
    # one more error elsewhere: every problem is listed in one InputError with its key
    path = _spec(tmp_path, "batch_size = 0\n" + extra)
    with pytest.raises(InputError, match=key) as err:
        load_spec(path)
    assert "[batch_size]" in str(err.value) and str(path) in str(err.value)


def test_one_bad_key_alone_is_the_key_of_the_error(tmp_path):
    with pytest.raises(InputError) as err:
        load_spec(_spec(tmp_path, 'drivers = ["sleepy"]\n'))
    assert err.value.key == "drivers[1]"


# -- case ids and hashes ---------------------------------------------------------------------
def test_case_ids_without_a_driver_are_unchanged():
    """The ids pinned by tests/test_sweep_decks.py: a driver key of None adds nothing."""
    rec = RecordSpec(name="kobe", files=("/a/x.txt",), file_keys=("data/x.txt",))
    veh = VehicleSpec(label="compact", ref="compact", key="compact")
    assert case_id(rec, veh, None, 100.0, 300.0) == "85709b73f0c7cbf965fc"
    assert case_id(rec, veh, None, 100.0, 300.0, None, None) == "85709b73f0c7cbf965fc"
    avg = get_driver("average")
    key = case_key(make_driver("average", avg), None)
    assert key == driver_key("average", avg) and key.startswith("average:")
    assert case_id(rec, veh, None, 100.0, 300.0, None, key) != "85709b73f0c7cbf965fc"
    braking = BrakingScenario(1.0, 0.3, 0.0)
    assert case_key(make_driver("average", avg), braking) != key
    assert case_key(make_driver("none", None), braking) is None  # the open loop: no key


def make_driver(label, params):
    from quakedrive.sweep.drivers import DriverSpec

    return DriverSpec(label, params, driver_key(label, params))


def test_spec_without_drivers_keeps_ids_and_hash_and_none_rows_are_its_cases(tmp_path):
    plain = load_spec(_spec(tmp_path))
    assert plain.drivers is None and "drivers" not in plain.canonical()
    assert all(t.driver is None and t.braking is None for t in enumerate_tasks(plain))
    both = load_spec(_spec(tmp_path, 'drivers = ["none", "average"]\n'))
    assert both.n_cases == 2 * plain.n_cases
    assert _ids(both, "none") == _ids(plain)  # the open loop's cases are those of no driver
    assert not set(_ids(both, "average")) & set(_ids(plain))
    assert both.spec_hash != plain.spec_hash
    only_none = load_spec(_spec(tmp_path, 'drivers = ["none"]\n'))
    assert _ids(only_none) == _ids(plain)


def test_a_changed_driver_file_changes_ids_and_hash(tmp_path):
    _driver_file(tmp_path)
    a = load_spec(_spec(tmp_path, 'drivers = ["drivers/quick.toml"]\n'))
    _driver_file(tmp_path, "[parameters]\nreaction_time_s = 0.8\n")
    b = load_spec(_spec(tmp_path, 'drivers = ["drivers/quick.toml"]\n'))
    assert a.spec_hash != b.spec_hash and not set(_ids(a)) & set(_ids(b))


def test_tasks_pickle_with_their_driver_and_braking(tmp_path):
    spec = load_spec(
        _spec(tmp_path, "drivers = [{ population = 2, seed = 5 }]\n[braking]\ndecel_g = 0.4\n")
    )
    for t in enumerate_tasks(spec):
        back = pickle.loads(pickle.dumps(t))
        assert back == t and back.cases == t.cases
        assert back.driver.params == t.driver.params and back.braking == t.braking
        # a subtask of one case keeps the driver's id
        one = make_task(
            t.record,
            t.vehicle,
            t.azimuth_deg,
            t.band_hz,
            (t.levels[0],),
            (t.speeds_kmh[0],),
            t.deck,
            t.driver,
            t.braking,
        )
        assert one.cases[0].case_id == t.cases[0].case_id


def test_open_loop_tasks_pass_no_driver_and_get_the_driver_column(tmp_path):
    spec = load_spec(_spec(tmp_path, 'drivers = ["none", "average"]\n'))
    tasks = enumerate_tasks(spec)
    none = next(t for t in tasks if t.driver.label == "none")
    avg = next(t for t in tasks if t.driver.label == "average")
    assert driver_options(none) == {} and driver_options(avg) == {"driver": get_driver("average")}
    df = run_task(none)  # runs on any branch: simulate_batch gets no driver keyword
    assert (df["status"] == "ok").all() and (df["driver"] == "none").all()
    plain = run_task(enumerate_tasks(load_spec(_spec(tmp_path)))[0])
    assert (plain["driver"] == "none").all()
    cols = [c for c in plain.columns if c not in ("task_id", "lateral_displacement_envelope_m")]
    pd.testing.assert_frame_equal(df[cols], plain[cols])


# -- end to end with the driver kernel (run after the merge) ----------------------------------
def test_sweep_with_drivers_end_to_end(tmp_path):
    both = load_spec(_spec(tmp_path, 'drivers = ["none", "average"]\n'))
    plain = load_spec(_spec(tmp_path))
    run_sweep(both, tmp_path / "both", workers=1)
    run_sweep(plain, tmp_path / "plain", workers=1)
    df = pd.read_parquet(tmp_path / "both").set_index("case_id")
    ref = pd.read_parquet(tmp_path / "plain").set_index("case_id")
    assert len(df) == 2 * len(ref) == both.n_cases
    assert set(df["driver"]) == {"none", "average"} and (ref["driver"] == "none").all()
    assert (df["status"] == "ok").all()
    none = df[df["driver"] == "none"]
    assert sorted(none.index) == sorted(ref.index)
    num = [c for c in ref.columns if ref[c].dtype.kind in "fb" and c in none.columns]
    pd.testing.assert_frame_equal(none.loc[ref.index, num], ref[num])
    avg = df[df["driver"] == "average"]
    for col in ("lane_departed", "max_lane_excursion_m", "t_driver_start_s"):
        assert col in avg.columns
    assert (avg["max_lane_excursion_m"] >= 0).all()


def test_sweep_with_braking_end_to_end(tmp_path):
    spec = load_spec(
        _spec(tmp_path, 'drivers = ["average"]\n[braking]\nwarning_time_s = 0.5\ndecel_g = 0.3\n')
    )
    run_sweep(spec, tmp_path / "out", workers=1)
    df = pd.read_parquet(tmp_path / "out")
    assert len(df) == spec.n_cases and (df["driver"] == "average").all()
    assert (df["status"] == "ok").all() and df["brake_demand_met"].all()
    # 0.3 g from the warning + the driver's reaction time to the end of the 6 s record: the
    # speed falls by a (t_end - t_brake) (still ground would give exactly that; the shaking
    # here is small), within 3 % of the drop
    t_brake = 0.5 + get_driver("average").reaction_time_s
    drop = 0.3 * 9.80665 * (df["t_end_s"] - t_brake) * 3.6
    np.testing.assert_allclose(100.0 - df["final_speed_kmh"], drop, rtol=0.03)


# -- the orchestration with drivers (a stand-in runner: no kernel needed) -------------------
def _rows_with_driver(task):
    from test_sweep_safety import fake_rows

    df = pd.DataFrame(fake_rows(task))
    df["driver"] = "none" if task.driver is None else task.driver.label
    return df


def _average_fails(task):
    if task.driver.label == "average":
        raise RuntimeError("not yet")
    return _rows_with_driver(task)


def test_a_sweep_with_drivers_resumes_to_every_case_once(tmp_path, thread_client):
    from quakedrive.sweep import read_results

    spec = load_spec(_spec(tmp_path, 'drivers = ["none", "average"]\nbatch_size = 1\n'))
    out = tmp_path / "out"
    first = run_sweep(spec, out, client=thread_client, runner=_average_fails)
    assert first.state == "incomplete" and first.summary["failed"] == spec.n_cases // 2
    again = run_sweep(
        spec, out, client=thread_client, runner=_rows_with_driver, resume=True, retry_failed=True
    )
    assert again.state == "complete" and again.run_cases == spec.n_cases // 2
    df = read_results(out)
    assert len(df) == spec.n_cases and df["case_id"].is_unique
    assert sorted(df["case_id"]) == sorted(_ids(spec))
    assert (df.groupby("driver").size() == spec.n_cases // 2).all()
    assert (df["status"] == "ok").all()
