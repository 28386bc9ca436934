"""Exact <-> float conversion, read-only views, rigorous rounding helpers."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from prts_verify import numeric
from prts_verify.errors import DimensionError, InexactInputError, NonFiniteError
from prts_verify.numeric import (
    UNIT_ROUNDOFF,
    fractions_to_float,
    from_float_exact,
    gamma_bound,
    readonly,
    round_up,
    to_exact_fraction,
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


# --------------------------------------------------------------------------- issue 17: number kinds
def test_exact_rationals_convert_through_numerator_and_denominator():
    import decimal

    import sympy

    third = Fraction(1, 3)
    assert to_fraction(sympy.Rational(1, 3)) == third  # was 6004799503160661/18014398509481984
    assert to_fraction(sympy.Rational(10**20 + 1, 3 * 10**20)) == Fraction(10**20 + 1, 3 * 10**20)
    assert to_fraction(sympy.Integer(-7)) == -7 and type(to_fraction(sympy.Integer(-7))) is Fraction
    assert to_fraction(sympy.S.Half) == Fraction(1, 2)
    assert to_fraction(decimal.Decimal("0.1")) == Fraction(1, 10)  # was a DimensionError
    assert to_fraction(decimal.Decimal("-1.25E-30")) == Fraction(-125, 10**32)
    # exact kinds are exact in the exact entry too
    assert to_exact_fraction(sympy.Rational(2, 7)) == Fraction(2, 7)
    assert to_exact_fraction(decimal.Decimal("3.5")) == Fraction(7, 2)
    assert to_exact_fraction(np.int32(5)) == 5


def test_gmpy2_kinds():
    gmpy2 = pytest.importorskip("gmpy2")
    assert to_fraction(gmpy2.mpq(1, 3)) == Fraction(1, 3)
    assert to_exact_fraction(gmpy2.mpz(10**30)) == 10**30
    big = gmpy2.mpq(10**40 + 1, 3 * 10**40)
    assert to_exact_fraction(big) == Fraction(10**40 + 1, 3 * 10**40)
    with gmpy2.context(gmpy2.get_context(), precision=200):
        x = gmpy2.mpfr(1) / 3
    with pytest.raises(InexactInputError, match="mpfr"):
        to_exact_fraction(x)
    # the float entry keeps all 200 bits: no detour through binary64
    q = from_float_exact(x)
    assert q.denominator == 2**201 and abs(q - Fraction(1, 3)) < Fraction(1, 2**200)
    with pytest.raises(NonFiniteError, match="finite"):
        from_float_exact(gmpy2.mpfr("inf"))


@pytest.mark.parametrize(
    "value",
    [0.5, np.float64(0.5), np.float32(0.5), np.float16(0.5), np.longdouble(0.5), float("nan")],
    ids=["float", "float64", "float32", "float16", "longdouble", "nan"],
)
def test_binary_floats_refused_by_the_exact_entry(value):
    with pytest.raises(InexactInputError, match=type(value).__name__) as info:
        to_exact_fraction(value, name="A[0][1]", hint="use from_float_hrep")
    assert "A[0][1]" in str(info.value) and "use from_float_hrep" in str(info.value)
    assert isinstance(info.value, TypeError)


def test_arbitrary_precision_floats_refused_or_kept_exactly():
    import mpmath
    import sympy

    x = sympy.Float("0.1", 50)
    with pytest.raises(InexactInputError, match="Float"):
        to_exact_fraction(x)
    with pytest.raises(InexactInputError, match="mpf"):
        to_exact_fraction(mpmath.mpf(1) / 3)
    # the float entries take the exact binary value of all 50 digits (sympy agrees)
    assert from_float_exact(x) == Fraction(str(sympy.Rational(x))) != Fraction(0.1)
    assert from_float_exact(sympy.Float(-2.5)) == Fraction(-5, 2)
    assert from_float_exact(mpmath.mpf("1e-400")) == Fraction(mpmath.mpf("1e-400").man, 2**-mpmath.mpf("1e-400").exp)
    assert from_float_exact(np.longdouble(1) / 3) == Fraction(*(np.longdouble(1) / 3).as_integer_ratio())
    for bad in (mpmath.mpf("inf"), mpmath.mpf("nan"), -mpmath.mpf("inf")):
        with pytest.raises(NonFiniteError, match="finite"):
            from_float_exact(bad)
    assert from_float_exact(mpmath.mpf(0)) == 0 and from_float_exact(sympy.Float(0)) == 0


def test_non_rational_and_non_finite_sympy_numbers():
    import decimal

    import sympy

    for bad in (sympy.oo, -sympy.oo, sympy.zoo, sympy.nan, decimal.Decimal("NaN"), decimal.Decimal("-Infinity")):
        with pytest.raises(NonFiniteError, match="finite"):
            to_fraction(bad)
    for bad in (sympy.pi, sympy.sqrt(2), sympy.E):
        with pytest.raises(DimensionError, match="not a rational number"):
            to_fraction(bad)
    with pytest.raises(DimensionError, match="expected a real number, got Symbol"):
        to_fraction(sympy.Symbol("x"))


def test_real_without_an_exact_value_is_refused_not_rounded():
    import numbers

    class Opaque(numbers.Real):  # a Real that only knows float(): converting it would round
        __abs__ = __add__ = __ceil__ = __eq__ = __floor__ = __floordiv__ = __le__ = __lt__ = None
        __mod__ = __mul__ = __neg__ = __pos__ = __pow__ = __radd__ = __rfloordiv__ = __rmod__ = None
        __rmul__ = __round__ = __rpow__ = __rtruediv__ = __truediv__ = __trunc__ = None

        def __float__(self):
            return 1 / 3

        def __repr__(self):
            return "Opaque()"

    for allow in (True, False):
        with pytest.raises(InexactInputError, match="no lossless conversion"):
            to_fraction(Opaque(), allow_inexact=allow)


def test_numeric_doctests():
    import doctest

    res = doctest.testmod(numeric, verbose=False)
    assert res.attempted > 0 and res.failed == 0


@given(st.integers(-(10**200), 10**200))
def test_decimal_digits(k):
    assert numeric.decimal_digits(k) == len(str(abs(k)))


@given(st.fractions(), st.integers(0, 60), st.integers(-3000, 3000))
def test_format_fraction_rounds_long_values(q, pad, e):
    # a long value: pad the denominator or numerator, compare with decimal's own rounding
    import decimal

    x = q * Fraction(10) ** e + Fraction(1, 10**(pad + 45))
    s = numeric.format_fraction(x)
    if "exact" not in s:
        assert Fraction(s) == x
        return
    mant_exp = s.split(" ")[0]
    with decimal.localcontext() as ctx:
        ctx.prec, ctx.Emin, ctx.Emax = 6, -10**6, 10**6
        ref = decimal.Decimal(x.numerator) / decimal.Decimal(x.denominator)
    assert decimal.Decimal(mant_exp) == ref
    assert f"{numeric.decimal_digits(x.numerator)}-digit numerator" in s


def test_format_fraction_halfway_cases():
    # exact rounding: a float detour would round 1.000005 + tiny down
    assert numeric.format_fraction(Fraction(1000005, 10**6) * 10**50 + Fraction(1, 10**60)).startswith("1.00001e+50")
    assert numeric.format_fraction(Fraction(1000005, 10**6) * 10**50).startswith("1.00000e+50")  # half to even
    assert numeric.format_fraction(Fraction(9999996, 10**6) * 10**50).startswith("1.00000e+51")
    assert numeric.format_fraction(-Fraction(10**60 + 1, 7)).startswith("-1.42857e+59")
