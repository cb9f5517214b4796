"""Agreement of the kernel with the summaries frozen from the scalar kernel of main at 57db69c
(tests/lane_cases.py), before the vectorisable transcendental functions and the lane kernel:
every scenario (open loop, dynamic roll, driver, braking, low speed, spin-out, lift-off, the
real Kobe record) within 1e-9 relative, the same status and events, event times to the step."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import lane_cases as L  # noqa: E402

RTOL = 1e-9
#: counters of the run, not results: the iteration counts of the loop may differ by one
#: where an iterate lands within an ulp of the tolerance (the functions differ by 1-2 ulp)
COUNTERS = {"mean_loop_iterations", "max_loop_iterations", "rhs_evaluations"}


@pytest.fixture(scope="module")
def reference():
    with np.load(L.REFERENCE) as z:
        return {k: z[k] for k in z.files}


def _compare(name, df, reference):
    got = L.table(df)
    for col, v in got.items():
        want = reference[f"{name}|{col}"]
        where = f"{name}: {col}"
        if v.dtype.kind == "f" and col not in COUNTERS:
            np.testing.assert_allclose(v, want, rtol=RTOL, atol=1e-300, err_msg=where)
        elif col == "events":
            for a, b in zip(v, want, strict=True):
                ea, eb = json.loads(a), json.loads(b)
                assert [(e["type"], e.get("tyre")) for e in ea] == [
                    (e["type"], e.get("tyre")) for e in eb
                ], where
                ta = np.array([e["time_s"] for e in ea], dtype=float)
                tb = np.array([e["time_s"] for e in eb], dtype=float)
                np.testing.assert_allclose(ta, tb, rtol=RTOL, atol=1e-12, err_msg=where)
        elif col not in COUNTERS:
            assert np.array_equal(v, want), where


@pytest.mark.parametrize("name", list(L.scenarios()))
def test_summaries_agree_with_the_frozen_scalar_kernel(name, reference):
    _compare(name, L.scenarios()[name](), reference)


@pytest.mark.parametrize("name", ["kobe_open_loop", "kobe_driver"])
def test_summaries_agree_on_the_real_kobe_record(name, records_dir, reference):
    _compare(name, L.kobe_scenarios(records_dir)[name](), reference)


# -- the lane kernel against the scalar kernel, case by case ---------------------------------
def _mixed_motion():
    return L._quake(pga=600.0, duration_scale=0.3)


def _both(motion, **kw):
    import quakedrive.simulation as S

    S.USE_LANES = False
    try:
        a = L.table(S.simulate_batch(motion, **kw))
    finally:
        S.USE_LANES = True
    return a, L.table(S.simulate_batch(motion, **kw))


def test_a_block_mixing_speeds_scales_and_a_spin_out_agrees_with_the_scalar_kernel():
    """One block holds cases with different sub-step counts (standstill to 120 km/h), a
    spin-out that stops early and a ragged end (27 cases: 3 blocks of 8 and 3 padded lanes);
    every number equals the scalar kernel's."""
    a, b = _both(
        _mixed_motion(),
        scales=[0.2, 1.0, 3.0],
        speeds_kmh=[0.0, 3.0, 10.0, 40.0, 60.0, 80.0, 100.0, 110.0, 120.0],
        spin_out_beta=0.03,
    )
    assert "spin-out" in set(a["status"]) and "ok" in set(a["status"])
    for col, v in a.items():  # the same functions in both kernels: bit for bit
        if v.dtype.kind == "f":
            assert np.array_equal(b[col], v, equal_nan=True), col
        else:
            assert np.array_equal(b[col], v), col


def test_results_do_not_depend_on_the_block():
    """A case alone (seven padded lanes) and the same case in a full block: bit for bit."""
    import quakedrive.simulation as S

    m = _mixed_motion()
    many = S.simulate_batch(m, scales=np.linspace(0.1, 2.0, 10), speeds_kmh=[5.0, 100.0])
    for i in (0, 7, 13, 19):
        one = S.simulate_batch(m, scales=[many.scale[i]], speeds_kmh=[many.speed_kmh[i]])
        for col in ("max_yaw_rate_rad_s", "max_lateral_displacement_m", "rhs_evaluations"):
            assert one[col][0] == many[col][i], (i, col)


def test_the_lane_kernel_runs_the_open_loop_only():
    import quakedrive.driver.pack as dpk
    from quakedrive.lanes import lanes_apply
    from quakedrive.model import P_SLIP, pack_parameters
    from quakedrive.vehicle import get_vehicle

    p = pack_parameters(get_vehicle("compact"))
    dp = np.zeros((3, dpk.ND))
    bp = np.array([np.inf, 0.0, 0.0])
    assert lanes_apply(p, dp, bp)
    dp[1, dpk.D_ACTIVE] = 1.0
    assert not lanes_apply(p, dp, bp)  # a driver
    dp[1, dpk.D_ACTIVE] = 0.0
    assert not lanes_apply(p, dp, np.array([1.0, 3.0, 0.0]))  # braking
    p[P_SLIP] = 0.01
    assert not lanes_apply(p, dp, bp)  # a fixed slip ratio (exp in Eq. 10)


def test_the_lane_evaluation_compiles_to_packed_code():
    """The vector loops of eval_lanes are vectorised: packed double arithmetic dominates
    (compiled here without the cache: numba inspects only what it compiled itself)."""
    from numba import njit

    import quakedrive.lanes as LN
    from quakedrive.model import pack_parameters
    from quakedrive.vehicle import get_vehicle
    from test_vecmath import _packed_fraction

    f = njit(error_model="numpy")(LN.eval_lanes.py_func)
    wk = np.zeros(LN.NW * LN.LANES)
    wk[LN.R_YT * LN.LANES : (LN.R_YT + 1) * LN.LANES] = 27.0
    wk[LN.R_ACT * LN.LANES : (LN.R_ACT + 1) * LN.LANES] = 1.0
    f(wk, tuple(pack_parameters(get_vehicle("compact"))))
    packed, scalar = _packed_fraction(next(iter(f.inspect_asm().values())))
    assert packed > 500 and packed > 10 * scalar, (packed, scalar)
