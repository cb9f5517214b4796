"""Which kernel a batch runs on (simulation._on_lanes): a cost decision only, never a result.

Both kernels give the same numbers bit for bit (tests/test_lane_kernel.py); these tests check
the rule itself and that a single case gives the same row whichever kernel it ran on.
"""

from __future__ import annotations

import types

import numpy as np
import pytest

import quakedrive.simulation as S
from quakedrive.model import P_SLIP, pack_parameters
from quakedrive.motion import RoadMotion
from quakedrive.vehicle import get_vehicle


@pytest.fixture
def scalar_compiled(monkeypatch):
    """Set whether the scalar kernel counts as compiled (in this process or in the cache)."""

    def set_(state: bool):
        fake = types.SimpleNamespace(__name__="run_batch", signatures=["sig"] if state else [])
        monkeypatch.setattr(S, "_COMPILED", set())
        monkeypatch.setattr(S, "is_cached", lambda d: state)
        monkeypatch.setattr(S.K, "run_batch", fake)

    return set_


def _p(slip_ratio: float = 0.0):
    p = pack_parameters(get_vehicle("compact"))
    p[P_SLIP] = slip_ratio
    return p


def test_small_batches_use_the_scalar_kernel_only_when_it_is_compiled(scalar_compiled):
    scalar_compiled(True)
    assert not S._on_lanes(1, _p())
    assert not S._on_lanes(S.MIN_LANE_CASES - 1, _p())
    assert S._on_lanes(S.MIN_LANE_CASES, _p())
    scalar_compiled(False)  # compiling the scalar kernel would cost far more than it saves
    assert S._on_lanes(1, _p())


def test_what_only_the_scalar_kernel_runs_stays_there(scalar_compiled, monkeypatch):
    scalar_compiled(False)
    assert not S._on_lanes(1000, _p(slip_ratio=0.1))  # a fixed slip ratio
    monkeypatch.setattr(S, "USE_LANES", False)
    assert not S._on_lanes(1000, _p())


def test_compiled_remembers_a_kernel_once_seen(monkeypatch):
    monkeypatch.setattr(S, "_COMPILED", set())
    calls = []
    monkeypatch.setattr(S, "is_cached", lambda d: calls.append(d) or True)
    fake = types.SimpleNamespace(__name__="some_kernel", signatures=[])
    assert S._compiled(fake) and S._compiled(fake)
    assert len(calls) == 1  # the cache index is read once per process


def test_a_single_case_is_the_same_row_on_either_kernel(monkeypatch):
    """One case through simulate_batch, once on each kernel (the rule forced both ways): the
    open loop, and a steering driver who brakes on a warning."""
    t = np.arange(1500) * 0.01
    env = (t / 4.0) ** 2 * np.exp(2.0 * (1.0 - t / 4.0))
    motion = RoadMotion(
        0.01, 2.0 * env * np.sin(4.1 * t), 4.0 * env * np.sin(7.3 * t), env * np.cos(11.0 * t)
    )
    braking = {"warning_time_s": 0.713, "decel_g": 0.9, "target_speed_kmh": 10.0}
    for kw in ({}, {"driver": "average", "braking": braking}):
        rows = []
        for on_lanes in (False, True):
            monkeypatch.setattr(S, "_on_lanes", lambda n, p, v=on_lanes: v)
            rows.append(
                S.simulate_batch(motion, scales=[1.0], speeds_kmh=[80.0], vehicle="compact", **kw)
            )
        a, b = rows
        assert list(a.columns) == list(b.columns)
        for col in a.columns:
            assert a[col].tolist() == b[col].tolist(), col
