"""prts_verify.bounds: Appendix A bounds (paper and tight), rounding up, typed errors."""

from __future__ import annotations

import numpy as np
import pytest

from prts_verify.bounds import BoundKind, difference_bound, matrix_norm_upper, nonlinear_margin
from prts_verify.errors import DimensionError, NonFiniteError, OptionError

A_r = np.array([[-0.05, 0.1], [-0.06, 0.02]])


def test_paper_values_match_the_formulas() -> None:
    x_r, x_s = np.array([0.5, 0.5]), np.array([1.5, 0.5])
    b = difference_bound(x_r, x_s, A_r, 0.03, 0.03)
    assert b.kind == "paper" and b.kind is BoundKind.PAPER
    d = 1.0
    norm_A = np.linalg.norm(A_r, 2)
    assert b.d >= d and b.d == pytest.approx(d, rel=1e-14)
    assert b.eps_A >= 0.03 * d and b.eps_A == pytest.approx(0.03, rel=1e-14)
    assert b.eps_B >= 0.03 * d
    exact_c = 2 * norm_A * d + 0.5 * 0.03 * d**2 + 0.03 * d * np.linalg.norm(x_s)
    assert b.eps_c >= exact_c and b.eps_c == pytest.approx(exact_c, rel=1e-11)
    v = np.array([[1.0, 0.0], [2.0, 1.0]])
    np.testing.assert_allclose(b.delta(v), b.eps_A * np.linalg.norm(v, axis=1) + b.eps_c, rtol=1e-14)


def test_tight_values_and_never_weaker_than_paper() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        x_r = rng.normal(0, 5, 3)
        x_s = x_r + rng.normal(0, 1, 3)
        A = rng.normal(size=(3, 3))
        L_df, L_g = rng.uniform(0, 2, 2)
        bp = difference_bound(x_r, x_s, A, L_df, L_g, bounds="paper")
        bt = difference_bound(x_r, x_s, A, L_df, L_g, bounds=BoundKind.TIGHT)
        assert bt.eps_c == bp.eps_c  # kept as the paper's, for reporting
        v = x_s + rng.normal(0, 2, size=(6, 3))
        d = np.linalg.norm(x_s - x_r)
        exact = 0.5 * L_df * d**2 + L_df * d * np.linalg.norm(v - x_s, axis=1)
        assert np.all(bt.delta(v) >= exact)
        assert np.all(bt.delta(v) <= bp.delta(v))


def test_bounds_are_rounded_up() -> None:
    # every returned bound is >= the exact rational value of its formula at the float inputs
    from fractions import Fraction

    x_r, x_s = np.array([0.0, 0.0]), np.array([0.1, 0.2])
    b = difference_bound(x_r, x_s, np.zeros((2, 2)), 0.1, 0.3)
    d2 = Fraction(0.1) ** 2 + Fraction(0.2) ** 2
    assert Fraction(b.d) ** 2 >= d2
    assert Fraction(b.eps_A) >= Fraction(0.1) * Fraction(b.d)
    assert b.delta(x_s) > 0
    u_max = 5 * np.sqrt(2)
    rho = nonlinear_margin(0.5, 0.03, 0.03, u_max)
    F = Fraction
    exact = F(1, 2) * F(0.03) * F(0.5) ** 2 + F(0.03) * F(0.5) * F(u_max)
    assert F(rho) >= exact


def test_zero_distance_gives_zero_A_B_bounds() -> None:
    b = difference_bound([1.0, 2.0], [1.0, 2.0], A_r, 0.03, 0.03, bounds="tight")
    assert b.d < 1e-290 and b.eps_A < 1e-290 and float(b.delta([5.0, 5.0])) < 1e-290


def test_matrix_norm_upper_bounds_the_2_norm() -> None:
    rng = np.random.default_rng(1)
    for _ in range(100):
        M = rng.normal(size=(4, 3))
        assert matrix_norm_upper(M) >= np.linalg.norm(M, 2)
        assert matrix_norm_upper(M) <= np.linalg.norm(M, 2) * (1 + 1e-10)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"L_df": -0.1}, NonFiniteError, "L_df must be non-negative"),
        ({"L_g": float("nan")}, NonFiniteError, "L_g must be finite"),
        ({"L_df": float("inf")}, NonFiniteError, "L_df must be finite"),
        ({"x_s": [1.0, 2.0, 3.0]}, DimensionError, r"x_s must have shape \(2,\)"),
        ({"A_r": np.eye(3)}, DimensionError, r"A_r must have shape \(2, 2\)"),
        ({"A_r": np.full((2, 2), np.nan)}, NonFiniteError, "A_r has non-finite"),
        ({"x_r": [np.nan, 0.0]}, NonFiniteError, "x_r has non-finite"),
        ({"bounds": "loose"}, OptionError, "bounds must be 'paper' or 'tight'"),
    ],
)
def test_bad_inputs_raise_typed_errors(kwargs: dict, error: type, match: str) -> None:
    args = {"x_r": [0.0, 0.0], "x_s": [1.0, 0.0], "A_r": A_r, "L_df": 0.03, "L_g": 0.03}
    bounds = kwargs.pop("bounds", "paper")
    args.update(kwargs)
    with pytest.raises(error, match=match):
        difference_bound(args["x_r"], args["x_s"], args["A_r"], args["L_df"], args["L_g"], bounds=bounds)


def test_delta_and_margin_bad_inputs() -> None:
    b = difference_bound([0.0, 0.0], [1.0, 0.0], A_r, 0.03, 0.03)
    with pytest.raises(DimensionError):
        b.delta(np.zeros((3, 3)))
    with pytest.raises(NonFiniteError):
        b.delta([np.inf, 0.0])
    with pytest.raises(NonFiniteError, match="R must be non-negative"):
        nonlinear_margin(-1.0, 0.03, 0.03, 1.0)
    with pytest.raises(NonFiniteError, match="u_norm_max must be finite"):
        nonlinear_margin(1.0, 0.03, 0.03, float("nan"))
