"""Braking in the lane kernel (quakedrive.lanes) against the scalar kernel, bit for bit.

The independent oracle is ``kernel.run_case``, whose braking has its own checks against
closed forms and solve_ivp (tests/test_brake_kernel.py); here every lane must take exactly
its steps: the per-lane split of the sub-step that contains t_brake (each lane has its own
sub-step grid), the demand of each stage's speed, the events, the slips at the record
samples, the spin-out test against the commanded speed, the histories.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import lane_cases as L  # noqa: E402

G = 9.80665
#: 13 cases (a block of 8 and a ragged one of 5): crawling to highway speed, so that the step
#: control gives the lanes different sub-step grids; the last spins out (open loop, scale 9)
SPEEDS = [3.0, 10.0, 20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 50.0, 70.0, 110.0, 30.0, 120.0]
SCALES = [1.0, 0.6, 1.0, 1.5, 2.0, 3.0, 1.0, 0.5, 1.2, 2.5, 0.8, 1.0, 9.0]


def _motion():
    return L._quake(pga=600.0, duration_scale=0.3)


def _drivers(speeds):
    """Drivers with four delays (least sub-step counts differ), an open loop in the block
    and the open loop that spins out."""
    import quakedrive.driver.pack as dpk
    from quakedrive.driver.params import get_driver
    from quakedrive.vehicle import get_vehicle

    veh = get_vehicle("compact")
    dp = dpk.pack_drivers(get_driver("average"), veh, speeds, 3.5)
    dp[1] = dpk.pack_drivers(None, veh, [speeds[1]], 3.5)[0]
    dp[-1] = dpk.pack_drivers(None, veh, [speeds[-1]], 3.5)[0]
    dp[4, dpk.D_TAU] = 0.0
    dp[6, dpk.D_TAU] = 0.37
    if len(speeds) > 8:
        dp[8, dpk.D_TAU] = 0.0045  # a short delay: h <= tau/2 gives a third least count
    return dp


def _run_kernels(motion, scales, speeds_kmh, dp, bp):
    """Both kernels, histories too: [(summ, env, ev, hist)] scalar, then lanes."""
    from test_lane_kernel import _run_kernels as run

    return run(motion, scales, speeds_kmh, dp, bp, history=True)


def _assert_same(a, b):
    for x, y, what in zip(a, b, ("summaries", "envelopes", "events", "histories"), strict=True):
        assert np.array_equal(x, y, equal_nan=True), what


BRAKING = {
    # t_brake inside a sub-step of every lane (off every grid), braking to a stop
    "stop_inside_a_substep": (1.0037, 0.5 * G, 0.0),
    # t_brake on a record sample (every grid has a sub-step start there), to a target speed
    "target_on_a_sample": (1.0, 0.4 * G, 40.0 / 3.6),
    # a demand no tyre can meet: held at the peak, flagged (brake-demand-not-met)
    "demand_not_met": (0.5013, 1.2 * G, 0.0),
}


@pytest.mark.parametrize("name", list(BRAKING))
def test_braking_blocks_agree_with_the_scalar_kernel_bit_for_bit(name):
    """Summaries, envelopes, events and history rows of braking blocks (drivers with four
    delays and the open loop, speeds from 3 to 120 km/h, a spin-out, a ragged end) equal the
    scalar kernel's bit for bit."""
    import quakedrive.kernel as K

    bp = np.array(BRAKING[name])
    (sa, ea, va, ha), lanes = _run_kernels(_motion(), SCALES, SPEEDS, _drivers(SPEEDS), bp)
    _assert_same((sa, ea, va, ha), lanes)
    # the lanes had different sub-step grids, so the split fell at different places
    assert np.unique(sa[:, K.K_MAX_NSUB]).size >= 3, sa[:, K.K_MAX_NSUB]
    st = sa[:, K.K_STATUS]
    dt = _motion().dt
    ran = sa[:, K.K_N_ROWS] * dt > bp[0] + 0.1  # the cases with rows past t_brake + 0.1 s
    if name == "demand_not_met":  # no lateral force left at the peak: every case spins out
        assert (st == K.STATUS_SPIN).all() and ran.any(), (st, sa[:, K.K_T_END])
    else:
        assert K.STATUS_SPIN in st and K.STATUS_OK in st, st
        assert ran.sum() >= 10, sa[:, K.K_T_END]
    ad = ha[:, :, K.NSTATE + K.HIST_AUX.size - 1]  # the demand column (A_ADEM)
    t = np.arange(ad.shape[1]) * dt
    assert (ad[:, t < bp[0]] == 0.0).all()
    above = ran & (np.array(SPEEDS) / 3.6 > bp[2] + 1.0)  # above the target: braking
    assert all((ad[c, (t >= bp[0]) & (t < bp[0] + 0.1)] > 0.0).all() for c in np.flatnonzero(above))
    short = sa[:, K.K_N_BRAKE_SHORT]
    if name == "demand_not_met":
        assert (short[ran] > 0).all() and (va[ran, K.E_BRAKE] >= bp[0]).all()
        assert (va[ran, K.E_SPIN] > va[ran, K.E_BRAKE]).all()  # flagged before the spin
    else:
        assert (short == 0).all() and (va[:, K.E_BRAKE] < 0).all()
    if name == "stop_inside_a_substep":
        assert np.isfinite(sa[:, K.K_T_STOP]).sum() >= 2  # the slow cases came to rest


def test_a_braking_case_alone_equals_the_same_case_in_a_full_block():
    """Seven padded lanes or seven other braking cases: the same numbers (every lane its own
    grid and split)."""
    bp = np.array(BRAKING["stop_inside_a_substep"])
    sp, sc = SPEEDS[:8], SCALES[:8]
    dp = _drivers(sp)
    _, (sb, eb, vb, hb) = _run_kernels(_motion(), sc, sp, dp, bp)
    for i in (0, 3, 6):
        _, (s1, e1, v1, h1) = _run_kernels(_motion(), [sc[i]], [sp[i]], dp[i : i + 1], bp)
        _assert_same((s1[0], e1[0], v1[0], h1[0]), (sb[i], eb[i], vb[i], hb[i]))


def test_a_braking_batch_runs_in_lanes_and_equals_the_scalar_table():
    """simulate_batch with braking and a steering driver (lanes: >= MIN_LANE_CASES cases)
    gives the scalar kernel's table bit for bit, events and status included."""
    import quakedrive.simulation as S

    kw = {
        "scales": [0.3, 1.0, 2.0],
        "speeds_kmh": [20.0, 60.0, 100.0, 120.0],
        "driver": "average",
        "braking": {"warning_time_s": 0.713, "decel_g": 0.9, "target_speed_kmh": 10.0},
    }
    m = _motion()
    S.USE_LANES = False
    try:
        a = L.table(S.simulate_batch(m, **kw))
    finally:
        S.USE_LANES = True
    b = L.table(S.simulate_batch(m, **kw))
    for col, v in a.items():
        if v.dtype.kind == "f":
            assert np.array_equal(b[col], v, equal_nan=True), col
        else:
            assert np.array_equal(b[col], v), col
