"""Exact <-> float conversion, read-only views, rigorous rounding helpers."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from prts_verify import numeric
from prts_verify.errors import DimensionError, NonFiniteError
from prts_verify.numeric import (
    UNIT_ROUNDOFF,
    fractions_to_float,
    from_float_exact,
    gamma_bound,
    readonly,
    round_up,
    to_fraction,
    to_fraction_matrix,
    to_fraction_vector,
)


def test_to_fraction_exact_kinds():
    assert to_fraction(3) == 3 and type(to_fraction(3)) is Fraction
    assert to_fraction(np.int64(-4)) == -4
    assert to_fraction(Fraction(1, 3)) == Fraction(1, 3)
    assert to_fraction("1/3") == Fraction(1, 3)
    assert to_fraction(" 0.1 ") == Fraction(1, 10)
    assert to_fraction("-2.5e-1") == Fraction(-1, 4)


def test_to_fraction_float_is_lossless():
    assert to_fraction(0.1) == Fraction(0.1) != Fraction(1, 10)
    assert to_fraction(0.1) == Fraction(3602879701896397, 36028797018963968)
    assert to_fraction(np.float32(0.1)) == Fraction(float(np.float32(0.1)))
    assert from_float_exact(0.1) == Fraction(0.1)
    assert from_float_exact(np.float64(2.5)) == Fraction(5, 2)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), np.float64("nan")])
def test_to_fraction_non_finite(bad):
    with pytest.raises(NonFiniteError, match="expected a finite number"):
        to_fraction(bad, name="x[0]")
    with pytest.raises(NonFiniteError, match=r"x\[0\]"):
        to_fraction(bad, name="x[0]")


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        (True, "got a bool"),
        ("one", "'one' is not an exact number"),
        ("1/0", "is not an exact number"),
        (None, "expected a real number, got NoneType"),
        (1 + 2j, "expected a real number, got complex"),
        ([1], "expected a real number, got list"),
    ],
)
def test_to_fraction_bad(bad, match):
    with pytest.raises(DimensionError, match=match):
        to_fraction(bad)


def test_to_fraction_vector_and_matrix():
    assert to_fraction_vector([1, "1/2", 0.5]) == (1, Fraction(1, 2), Fraction(1, 2))
    assert to_fraction_vector(np.array([1, 2])) == (1, 2)
    assert to_fraction_vector((x for x in [1, 2]), length=2) == (1, 2)
    with pytest.raises(DimensionError, match="expected length 3, got 2"):
        to_fraction_vector([1, 2], length=3)
    with pytest.raises(DimensionError, match="1-D array"):
        to_fraction_vector(np.zeros((2, 2)))
    with pytest.raises(DimensionError, match="sequence of numbers, got str"):
        to_fraction_vector("12")
    with pytest.raises(DimensionError, match="sequence of numbers, got int"):
        to_fraction_vector(5)
    with pytest.raises(NonFiniteError, match=r"v\[1\]"):
        to_fraction_vector([0, math.inf], name="v")
    M = to_fraction_matrix([[1, 2], ["1/3", 0.25]])
    assert M == ((1, 2), (Fraction(1, 3), Fraction(1, 4)))
    assert to_fraction_matrix(np.eye(2), ncols=2) == ((1, 0), (0, 1))
    with pytest.raises(DimensionError, match="different lengths"):
        to_fraction_matrix([[1, 2], [3]])
    with pytest.raises(DimensionError, match="expected 3 columns, got 2"):
        to_fraction_matrix([[1, 2]], ncols=3)
    with pytest.raises(DimensionError, match="2-D array"):
        to_fraction_matrix(np.zeros(3))
    with pytest.raises(DimensionError, match="sequence of rows"):
        to_fraction_matrix(3)


def test_fractions_to_float_rounds_and_is_read_only():
    arr = fractions_to_float([[Fraction(1, 3), Fraction(2)], [Fraction(-1, 7), Fraction(0)]])
    assert arr.dtype == np.float64 and arr.shape == (2, 2)
    assert arr[0, 0] == 1 / 3 and arr[1, 0] == -1 / 7
    with pytest.raises(ValueError, match="read-only"):
        arr[0, 0] = 0.0
    empty = fractions_to_float([])
    assert empty.shape == (0,) and not empty.flags.writeable
    # correctly rounded even where a naive num/den float division would not be exact
    big = Fraction(10**30 + 1, 10**30)
    assert fractions_to_float([big])[0] == float(big) == 1.0


def test_readonly():
    a = np.zeros(3)
    r = readonly(a)
    assert r is a and not r.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        r[0] = 1


def test_gamma_bound():
    assert gamma_bound(0) == 0
    assert gamma_bound(1) == pytest.approx(UNIT_ROUNDOFF, rel=1e-12)
    assert gamma_bound(10) > 10 * UNIT_ROUNDOFF
    with pytest.raises(ValueError, match="too large"):
        gamma_bound(2**53)


def test_named_tolerances_exist_and_are_positive():
    for name in ("LP_FEAS_TOL", "LP_MARGIN_TOL", "LP_TIGHTEN", "GEOM_TOL", "SYSID_RANK_TOL", "SIM_RTOL", "SIM_ATOL"):
        value = getattr(numeric, name)
        assert isinstance(value, float) and 0 < value < 1e-3, name
        assert name in numeric.__all__
    assert UNIT_ROUNDOFF == 2.0**-53


@given(st.floats(min_value=0, max_value=1e300, allow_nan=False))
def test_round_up_never_below(x):
    y = round_up(x)
    assert isinstance(y, float)
    assert Fraction(y) >= Fraction(x) * (1 + Fraction(numeric.BOUND_ROUND_REL))
    assert y > x


def test_round_up_arrays_and_zero():
    assert round_up(0.0) > 0
    arr = round_up(np.array([0.0, 1.0, 1e-300]))
    assert isinstance(arr, np.ndarray) and arr.shape == (3,)
    assert np.all(arr > np.array([0.0, 1.0, 1e-300]))
    assert round_up(1.0) < 1.0 + 1e-13  # an inflation, not a blow-up
