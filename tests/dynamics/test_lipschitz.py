"""Lipschitz tools: sampled lower estimates, rigorous interval bounds, the checker."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from prts_verify.dynamics.interval import Interval, UnsupportedExpressionError, evaluate_interval
from prts_verify.dynamics.lipschitz import check_lipschitz, rigorous_lipschitz, sampled_lipschitz
from prts_verify.dynamics.random_systems import random_system
from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.errors import DimensionError, NonFiniteError

x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2", real=True)
R = sp.Rational
LO, HI = np.array([-10.0, -10.0]), np.array([10.0, 10.0])


@pytest.fixture(scope="module")
def paper() -> ControlAffineSystem:
    f = [-R(1, 2) * sp.sin(R(1, 10) * x1 - R(1, 5) * x2) - R(9, 2), -R(1, 5) * sp.sin(R(3, 10) * x1 - R(1, 10) * x2) - R(9, 2)]
    g = [[1 + R(1, 50) * x1, R(1, 50) * x2], [-R(1, 50) * x1, 1 - R(1, 50) * x2]]
    return ControlAffineSystem([x1, x2], [u1, u2], f, g, name="paper")


def test_paper_constants_proved_and_bracketed(paper: ControlAffineSystem) -> None:
    s_df, s_g = sampled_lipschitz(paper, LO, HI, samples=3000)
    r_df, r_g = rigorous_lipschitz(paper, LO, HI)
    assert 0.027 < s_df <= r_df <= 0.03
    # g is affine: its constant is exactly 0.02 sqrt(2); both estimates are at it
    assert r_g >= 0.02 * np.sqrt(2) and r_g == pytest.approx(0.02 * np.sqrt(2), rel=1e-12)
    assert s_g == pytest.approx(0.02 * np.sqrt(2), rel=1e-9)
    report = check_lipschitz(paper, LO, HI, 0.03, 0.03, samples=1000)
    assert report.ok and report.proven and not report.warnings
    assert "PROVED" in report.format()


def test_understated_constant_is_flagged_loudly(paper: ControlAffineSystem) -> None:
    report = check_lipschitz(paper, LO, HI, 0.01, 0.03, samples=1000)
    assert not report.ok_L_df and report.ok_L_g and not report.ok
    assert any("VOID" in w and "L_df" in w for w in report.warnings)
    assert "REFUTED" in report.format()


def test_unproved_but_not_refuted_constant_warns(paper: ControlAffineSystem) -> None:
    # between the sampled estimate (~0.0278) and the rigorous bound (~0.0297)
    report = check_lipschitz(paper, LO, HI, 0.029, 0.03, samples=1000)
    assert report.ok and not report.proven_L_df
    assert any("not proved" in w for w in report.warnings)


@pytest.mark.parametrize(("n", "m", "seed"), [(2, 1, 0), (2, 3, 1), (3, 2, 2)])
def test_rigorous_bound_dominates_sampling_on_random_systems(n: int, m: int, seed: int) -> None:
    system, L_df, L_g = random_system(np.random.default_rng(seed), n, m)
    lo, hi = -2 * np.ones(n), 2 * np.ones(n)
    s_df, s_g = sampled_lipschitz(system, lo, hi, samples=1000, seed=seed)
    r_df, r_g = rigorous_lipschitz(system, lo, hi)
    assert s_df <= r_df * (1 + 1e-9) + 1e-12 and s_g <= r_g * (1 + 1e-9) + 1e-12
    # the constants by construction are valid, so sampling never exceeds them either
    assert s_df <= L_df * (1 + 1e-9) + 1e-12 and s_g <= L_g * (1 + 1e-9) + 1e-12


def test_affine_system_has_zero_constants() -> None:
    system = ControlAffineSystem([x1, x2], [u1], [2 * x1 - x2 + 1, x2], [[1], [3]])
    # zero up to the tiny absolute amount of rounding up
    assert max(rigorous_lipschitz(system, [-1, -1], [1, 1])) < 1e-150


def test_unsupported_function_raises_and_checker_reports_it() -> None:
    system = ControlAffineSystem([x1, x2], [u1], [sp.gamma(x1 + 3), x2], [[1], [1]])
    with pytest.raises(UnsupportedExpressionError, match="gamma"):
        rigorous_lipschitz(system, [-1, -1], [1, 1])
    report = check_lipschitz(system, [-1, -1], [1, 1], 10.0, 0.0, samples=200)
    assert report.rigorous_L_df is None and not report.proven
    assert any("no rigorous bound" in w for w in report.warnings)


def test_interval_evaluator_encloses_samples() -> None:
    rng = np.random.default_rng(0)
    lo = rng.uniform(-4, 4, 500)
    hi = lo + rng.uniform(0, 2, 500)
    env = {x1: Interval(lo, hi), x2: Interval(lo / 2, hi / 2 + 1)}
    for expr in (sp.sin(3 * x1) * x2**2, sp.cos(x1 - x2) + sp.exp(x2 / 3), sp.tanh(x1) * sp.Abs(x2) - x1**3 / 7):
        iv = evaluate_interval(expr, env)
        fn = sp.lambdify((x1, x2), expr)
        t = rng.uniform(size=(100, 500))
        vals = fn(lo + t * (hi - lo), lo / 2 + rng.uniform(size=(100, 500)) * (hi / 2 + 1 - lo / 2))
        assert np.all(vals >= iv.lo) and np.all(vals <= iv.hi)
    with pytest.raises(UnsupportedExpressionError, match="log"):
        evaluate_interval(sp.log(x1), env)


def test_bad_boxes_and_constants(paper: ControlAffineSystem) -> None:
    with pytest.raises(DimensionError, match="lower < upper"):
        rigorous_lipschitz(paper, [0, 0], [0, 1])
    with pytest.raises(DimensionError, match=r"shape \(2,\)"):
        sampled_lipschitz(paper, [0, 0, 0], [1, 1, 1])
    with pytest.raises(NonFiniteError, match="finite"):
        check_lipschitz(paper, [-np.inf, 0], [1, 1], 0.03, 0.03)
    with pytest.raises(NonFiniteError, match="non-negative"):
        check_lipschitz(paper, LO, HI, -0.03, 0.03)
    with pytest.raises(NonFiniteError, match="finite"):
        check_lipschitz(paper, LO, HI, 0.03, float("nan"))
