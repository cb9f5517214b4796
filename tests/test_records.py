"""The record object, unit handling and grouping (quakedrive.records)."""

from __future__ import annotations

import numpy as np
import pytest

from quakedrive.errors import InputError
from quakedrive.records import G_CM_S2, GroundMotion, merge, unit_factor


def _gm(n=100, dt=0.01, names=("NS", "EW", "UD"), src="a.txt"):
    rng = np.random.default_rng(0)
    return GroundMotion.from_arrays(
        dt, **{k: rng.standard_normal(n) for k in names}, sources=(src,)
    )


def test_units_convert_to_cm_s2():
    assert unit_factor("g") == G_CM_S2
    assert unit_factor("m/s^2") == 100.0
    assert unit_factor("gal") == 1.0
    gm = GroundMotion.from_arrays(0.01, NS=[0.0, 0.5, -1.0], units="g")
    np.testing.assert_allclose(gm["NS"], [0.0, 0.5 * 980.665, -980.665])
    with pytest.raises(InputError, match="unknown acceleration unit"):
        unit_factor("furlong/s2")


def test_components_are_ordered_and_described():
    gm = GroundMotion.from_arrays(0.01, UD=np.zeros(5), NS=np.ones(5))
    assert gm.names == ("NS", "UD")
    assert gm.npts == 5 and gm.duration == pytest.approx(0.04)
    d = gm.describe()
    assert d["dt_s"] == 0.01 and d["units"] == "cm/s2"
    assert d["components"]["NS"]["azimuth_deg"] == 0.0
    with pytest.raises(KeyError, match="no component 'EW'"):
        gm["EW"]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"NS": [0.0, np.nan, 1.0]}, "non-finite value at sample 1"),
        ({"NS": [0.0, 1.0], "EW": [0.0, 1.0, 2.0]}, "has 3 samples, expected 2"),
        ({"NS": [1.0]}, ">= 2 samples"),
    ],
)
def test_bad_arrays_are_refused(kwargs, message):
    with pytest.raises(InputError, match=message):
        GroundMotion.from_arrays(0.01, **kwargs, sources=("x.txt",))


def test_bad_dt_is_refused():
    with pytest.raises(InputError, match="dt must be > 0"):
        GroundMotion.from_arrays(0.0, NS=[0.0, 1.0])


def test_merge_groups_components_and_checks_them():
    ns = _gm(names=("NS",), src="A.NS")
    ew = _gm(names=("EW",), src="A.EW")
    gm = merge([ns, ew])
    assert gm.names == ("NS", "EW") and gm.sources == ("A.NS", "A.EW")
    with pytest.raises(InputError, match="A.EW.*sampling interval"):
        merge([ns, _gm(names=("EW",), dt=0.02, src="A.EW")])
    with pytest.raises(InputError, match="A.EW.*samples differ"):
        merge([ns, _gm(n=99, names=("EW",), src="A.EW")])
    with pytest.raises(InputError, match="given twice"):
        merge([ns, _gm(names=("NS",), src="B.NS")])


def test_error_messages_are_one_line():
    err = InputError("f.txt", "bad\nthing   here", line=3)
    assert str(err) == "f.txt:3: bad thing here"


def test_check_acc_is_the_array_check_of_processing_intensity_and_spectra():
    from quakedrive.errors import ParameterError
    from quakedrive.intensity import pgv
    from quakedrive.processing import demean
    from quakedrive.records import check_acc
    from quakedrive.spectra import response_spectrum

    strided = np.arange(20.0)[::2]
    a = check_acc(strided, 0.01)
    assert a.dtype == np.float64 and a.flags.c_contiguous and np.array_equal(a, strided)
    ok = np.ones(10)
    assert check_acc(ok) is ok  # already float64 and contiguous: not copied
    bad = {
        "1-D acceleration array of >= 2 samples": (np.ones(1), 0.01),
        "NaN or infinite": (np.array([0.0, np.nan, 1.0]), 0.01),
    }
    for message, (acc, dt) in bad.items():
        for func in (check_acc, lambda x, d: demean(x), pgv, response_spectrum):
            with pytest.raises(ParameterError, match=message) as err:
                func(acc, dt)
            assert err.value.name == "acc"
    for dt in (0.0, -0.01, float("nan"), float("inf")):
        for func in (check_acc, pgv, response_spectrum):
            with pytest.raises(ParameterError, match="sampling interval must be > 0 s") as err:
                func(ok, dt)
            assert err.value.name == "dt"
