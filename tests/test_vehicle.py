"""Vehicle/Tyre parameters, presets, TOML; the load equations (12)-(16) and the steer loop (17)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quakedrive import model as M
from quakedrive import tyre
from quakedrive.errors import InputError, ParameterError
from quakedrive.vehicle import PRESETS, Tyre, Vehicle, get_vehicle

G = 9.80665

# Table I as printed in the paper (SI)
TABLE_I = {
    "m2": 1100.0,
    "lf": 1.0,
    "lr": 1.635,
    "iz": 637.0,
    "h0": 0.35,
    "d": 1.505,
    "k_phi": 117.6e3,
    "k_st": 48.5e3,
    "m1": 100.0,
    "k1": 784e3,
    "k2": 68.6e3,
    "c1": 98.0,
    "c2": 4.9e3,
}


def test_defaults_and_preset_are_table_i():
    for veh in (Vehicle(), get_vehicle("compact")):
        for k, v in TABLE_I.items():
            assert getattr(veh, k) == v, k
        t = veh.tyre
        assert (t.a1, t.a2, t.a3, t.a4) == (-0.0005, 1.2, 6256.0, 612.0)
        assert (t.b1, t.b2, t.b3, t.b4, t.b5) == (-0.0005, 1.2, 0.1, 0.8, 0.005)
        assert (t.c_lat, t.c_long, t.e_lat, t.e_long) == (1.3, 1.65, 0.0, 0.0)
        assert t.load_unit == "kgf" and t.trail_t0 == 0.03
        assert t.trail_beta0 == pytest.approx(math.radians(10))
        assert veh.width == 1.695 and veh.load_transfer == "absolute"
    assert get_vehicle("compact").name == "compact"
    assert isinstance(PRESETS["compact"], dict)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"m2": -1.0}, "m2"),
        ({"m1": 0.0}, "m1"),
        ({"iz": float("nan")}, "iz"),
        ({"k1": 0.0}, "k1"),
        ({"k_st": -5.0}, "k_st"),
        ({"h0": -0.1}, "h0"),
        ({"lf": -1.0, "lr": 0.5}, "lf"),
        ({"lf": 0.0, "lr": 0.0}, "lf"),
        ({"load_transfer": "sideways"}, "load_transfer"),
        ({"min_speed_fraction": 1.5}, "min_speed_fraction"),
        ({"spin_out_beta": 0.0}, "spin_out_beta"),
        ({"k_phi": 100.0}, "k_phi"),
        ({"d": "wide"}, "d"),
    ],
)
def test_vehicle_validation_names_the_parameter(kwargs, name):
    with pytest.raises(ParameterError) as err:
        Vehicle(**kwargs)
    assert err.value.name == name


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"trail_t0": -0.01}, "trail_t0"),
        ({"trail_beta0": 0.0}, "trail_beta0"),
        ({"load_unit": "lbf"}, "load_unit"),
        ({"a4": 0.0}, "a4"),
        ({"a3": float("inf")}, "a3"),
        ({"c_lat": -1.3}, "c_lat"),
        ({"c_lat": 2.01}, "c_lat"),  # the force would reverse at large slip (Eq. 8a)
    ],
)
def test_tyre_validation_names_the_parameter(kwargs, name):
    with pytest.raises(ParameterError) as err:
        Tyre(**kwargs)
    assert err.value.name == name


def test_toml_round_trip_and_errors(tmp_path):
    f = tmp_path / "van.toml"
    f.write_text('m2 = 2000.0\nlf = 1.2\nload_transfer = "relative"\n[tyre]\na3 = 7000.0\n')
    veh = Vehicle.from_toml(f)
    assert veh.m2 == 2000.0 and veh.lf == 1.2 and veh.tyre.a3 == 7000.0 and veh.lr == 1.635
    assert veh.load_transfer == "relative" and veh.name == "van"
    assert get_vehicle(str(f)) == veh
    assert Vehicle.from_dict(veh.to_dict()) == veh

    bad = tmp_path / "bad.toml"
    bad.write_text("m2 = 1100.0\nmass = 3\n")
    with pytest.raises(InputError) as err:
        Vehicle.from_toml(bad)
    assert err.value.key == "mass" and "bad.toml" in str(err.value)

    bad.write_text("m2 = -3.0\n")
    with pytest.raises(InputError) as err:
        Vehicle.from_toml(bad)
    assert err.value.key == "m2"

    bad.write_text("[tyre]\nzz = 1\n")
    with pytest.raises(InputError) as err:
        Vehicle.from_toml(bad)
    assert err.value.key == "tyre.zz"

    bad.write_text("m2 = = 3\n")
    with pytest.raises(InputError):
        Vehicle.from_toml(bad)
    with pytest.raises(InputError):
        Vehicle.from_toml(tmp_path / "missing.toml")


def test_get_vehicle_forms():
    assert get_vehicle(Vehicle(m2=900.0)).m2 == 900.0
    assert get_vehicle({"m2": 900.0}).m2 == 900.0
    assert get_vehicle("compact", load_transfer="relative").load_transfer == "relative"
    with pytest.raises(ParameterError) as err:
        get_vehicle("truck")
    assert err.value.name == "vehicle"
    with pytest.raises(ParameterError) as err:
        get_vehicle("compact", wings=2)
    assert err.value.name == "wings"
    with pytest.raises(ParameterError):
        get_vehicle({"mass": 3})


def test_static_loads_sum_to_weight():
    """(12): four static loads carry the body and the wheels: 2 (W0f + W0r) = (m1 + m2) g."""
    w0f, w0r = M.static_loads(100.0, 1100.0, 1.0, 1.635)
    assert 2 * (w0f + w0r) == pytest.approx(1200.0 * G, rel=1e-15)
    # moments about the c.g. of the body part balance: (w0f - m1 g/4) lf = (w0r - m1 g/4) lr
    assert (w0f - 100 * G / 4) * 1.0 == pytest.approx((w0r - 100 * G / 4) * 1.635, rel=1e-14)


def test_tyre_loads_eq14_15():
    wtr, wtp = M.load_transfer(2.0, -1.0, 1100.0, 0.35, 1.505, 1.0, 1.635)
    assert wtr == pytest.approx(1100 * 2.0 * 0.35 / 1.505)
    assert wtp == pytest.approx(1100 * -1.0 * 0.35 / 2.635)
    w = M.tyre_loads(3000.0, 2000.0, wtp, wtr)
    assert sum(w) == pytest.approx(10000.0)
    assert (w[0] + w[2]) - (w[1] + w[3]) == pytest.approx(-2 * wtr)  # left - right
    assert (w[2] + w[3]) - (w[0] + w[1]) == pytest.approx(2 * (2000.0 - 3000.0) + 2 * wtp)
    assert M.vertical_load_change(784e3, 98.0, 0.001, 0.01) == pytest.approx((784.0 + 0.98) / 4)
    assert M.cg_height(0.35, 0.02) == pytest.approx(0.37)


def _solve(v, r, gy=0.0, veh=None):
    veh = veh or Vehicle()
    p = M.pack_parameters(veh)
    state = np.zeros(M.NSTATE)
    state[M.S_U], state[M.S_V], state[M.S_R] = 100 / 3.6, v, r
    out = np.zeros(M.NSTATE)
    aux = np.zeros(M.NAUX)
    M.derivatives(state, 0.0, gy, 0.0, p, out, aux)
    return aux, out, p


def test_steering_compliance_small_slip_closed_form():
    """(17) with small slip: delta = 2 t0 Ca bf / Kst (Ca at the front tyre load)."""
    t0, kst, beta0 = 0.03, 48.5e3, math.radians(10)

    def ca(w_n):  # cornering stiffness (9a) [N/rad], W in kgf
        return 6256.0 * math.sin(2 * math.atan(w_n / G / 612.0)) * G

    # tiny slip: the classical linear form
    aux, _, _ = _solve(1e-4, 0.0)
    b = [aux[M.A_BETA + j] for j in range(2)]
    lin = (t0 * ca(aux[M.A_W]) * b[0] + t0 * ca(aux[M.A_W + 1]) * b[1]) / kst
    assert aux[M.A_DELTA] == pytest.approx(lin, rel=1e-4)
    assert aux[M.A_DELTA] == pytest.approx(2 * t0 * 54.07e3 * (b[0] + b[1]) / 2 / kst, rel=1e-3)
    # small slip: the trail's linear fall (1 - |b|/b0) is first order and must be kept
    aux, _, _ = _solve(0.01, 0.0)
    assert aux[M.A_CONV] == 1.0
    delta = aux[M.A_DELTA]
    b = [aux[M.A_BETA + j] for j in range(2)]
    lin = sum(t0 * (1 - abs(b[j]) / beta0) * ca(aux[M.A_W + j]) * b[j] for j in range(2)) / kst
    assert delta == pytest.approx(lin, rel=1e-4)
    # the loop is solved, not lagged: the residual of (17) at the returned slip angles is tiny,
    # computed with the plain tyre functions
    sat = 0.0
    for j in range(2):
        fy = tyre.lateral_force(b[j], aux[M.A_W + j], -0.0005, 1.2, 6256.0, 612.0)
        sat += tyre.self_aligning_torque(b[j], -fy, t0, math.radians(10))
    assert abs(sat / kst - delta) <= 1e-12 * abs(delta) + 1e-14


def test_loop_solution_consistent_at_large_slip():
    """Large slip and yaw: delta, loads and a_TR satisfy (13)-(17), (21) to the tolerance."""
    aux, out, p = _solve(1.5, 0.3, gy=4.0)
    assert aux[M.A_CONV] == 1.0
    delta = aux[M.A_DELTA]
    w = [aux[M.A_W + i] for i in range(4)]
    b = [aux[M.A_BETA + i] for i in range(4)]
    fy = [tyre.lateral_force(b[i], w[i], -0.0005, 1.2, 6256.0, 612.0) for i in range(4)]
    sat = sum(tyre.self_aligning_torque(b[i], -fy[i], 0.03, math.radians(10)) for i in range(2))
    assert sat / 48.5e3 == pytest.approx(delta, rel=1e-10)
    atr = (fy[0] * math.cos(delta) + fy[1] * math.cos(delta) + fy[2] + fy[3]) / 1100.0
    assert aux[M.A_ATR] == pytest.approx(atr, rel=1e-10)
    wtr = 1100.0 * atr * 0.35 / 1.505
    assert (w[0] + w[2]) - (w[1] + w[3]) == pytest.approx(-2 * wtr, rel=1e-9)
    # slip angles are the exact per-wheel form (18)
    u, v, r = 100 / 3.6, 1.5, 0.3
    vv = math.hypot(u, v)
    vb = vv * math.atan(v / u)
    assert b[0] == pytest.approx((vb + r) / (vv - 1.505 * r / 2) - delta, rel=1e-14)
    assert b[3] == pytest.approx((vb - 1.635 * r) / (vv + 1.505 * r / 2), rel=1e-14)


def test_roll_pitch_quasi_static():
    assert M.roll_angle(3.0, 1100.0, 0.35, 117.6e3) == pytest.approx(
        1100 * 3.0 * 0.35 / (117.6e3 - 1100 * G * 0.35)
    )
    assert M.pitch_angle(2.0, 1100.0, 0.35, 68.6e3, 1.0, 1.635) == pytest.approx(
        1100 * 2.0 * 0.35 / (2 * 68.6e3 / 4 * (1 + 1.635**2))
    )


def test_lateral_shape_factor_two_is_the_limit():
    """C = 2 is allowed (sin(2 arctan phi) = 2 phi/(1 + phi^2) > 0 for phi > 0, falling to 0
    only as phi -> inf); just above 2 the force of Eq. (8a) turns negative at large phi."""
    assert Tyre(c_lat=2.0).c_lat == 2.0
    phi = 1e3
    assert math.sin(2.0 * math.atan(phi)) > 0.0 > math.sin(2.01 * math.atan(phi))
