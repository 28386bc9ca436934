"""ControlAffineSystem: exact Jacobian, linearization, vectorization, typed errors."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import sympy as sp

from prts_verify.dynamics.affine import AffineModel
from prts_verify.dynamics.random_systems import random_system
from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.errors import DimensionError, NonFiniteError

x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2", real=True)
R = sp.Rational
PAPER_F = [-R(1, 2) * sp.sin(R(1, 10) * x1 - R(1, 5) * x2) - R(9, 2), -R(1, 5) * sp.sin(R(3, 10) * x1 - R(1, 10) * x2) - R(9, 2)]
PAPER_G = [[1 + R(1, 50) * x1, R(1, 50) * x2], [-R(1, 50) * x1, 1 - R(1, 50) * x2]]


@pytest.fixture(scope="module")
def paper() -> ControlAffineSystem:
    return ControlAffineSystem([x1, x2], [u1, u2], PAPER_F, PAPER_G, name="paper")


def central_difference(fun, x: np.ndarray, h: float = 1e-5) -> np.ndarray:
    n = x.shape[-1]
    cols = [(fun(x + h * e) - fun(x - h * e)) / (2 * h) for e in np.eye(n)]
    return np.stack(cols, axis=-1)


def test_shapes_and_attributes(paper: ControlAffineSystem) -> None:
    assert (paper.n, paper.m) == (2, 2)
    assert paper.f_expr.shape == (2, 1) and paper.g_expr.shape == (2, 2) and paper.jacobian_expr.shape == (2, 2)
    x = np.zeros((4, 3, 2))
    assert paper.f(x).shape == (4, 3, 2)
    assert paper.g(x).shape == (4, 3, 2, 2)
    assert paper.grad_f(x).shape == (4, 3, 2, 2)
    assert paper.velocity(x, np.ones(2)).shape == (4, 3, 2)
    np.testing.assert_allclose(paper.f(np.zeros(2)), [-4.5, -4.5])
    # constant entries of g broadcast over the batch
    np.testing.assert_allclose(paper.g(np.zeros((5, 2))), np.broadcast_to(np.eye(2), (5, 2, 2)))


def test_jacobian_matches_finite_differences_paper(paper: ControlAffineSystem) -> None:
    rng = np.random.default_rng(1)
    x = rng.uniform(-10, 10, size=(50, 2))
    np.testing.assert_allclose(paper.grad_f(x), central_difference(paper.f, x), atol=1e-9)


@pytest.mark.parametrize(("n", "m", "seed"), [(2, 1, 0), (3, 2, 1), (4, 4, 2)])
def test_jacobian_and_derivatives_match_finite_differences_random(n: int, m: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    system, _, _ = random_system(rng, n, m)
    x = rng.normal(0, 3, size=(30, n))
    scale = 1 + np.abs(system.grad_f(x)).max()
    np.testing.assert_allclose(system.grad_f(x), central_difference(system.f, x), atol=1e-7 * scale)
    np.testing.assert_allclose(system.hessian_f(x), central_difference(system.grad_f, x), atol=1e-6 * scale)
    dg = central_difference(lambda y: system.g(y).reshape(*y.shape[:-1], -1), x).reshape(30, n, m, n)
    np.testing.assert_allclose(system.grad_g(x), dg, atol=1e-6 * (1 + np.abs(dg).max()))


def test_linearize_is_the_papers_model(paper: ControlAffineSystem) -> None:
    xe = np.array([3.5, -2.5])
    model = paper.linearize(xe)
    assert isinstance(model, AffineModel) and model.source == "linearization"
    np.testing.assert_array_equal(model.x_e, xe)
    np.testing.assert_allclose(model.A, paper.grad_f(xe))
    np.testing.assert_allclose(model.B, paper.g(xe))
    np.testing.assert_allclose(model.c, paper.f(xe) - paper.grad_f(xe) @ xe)


def test_linearize_reproduces_velocity_to_second_order(paper: ControlAffineSystem) -> None:
    rng = np.random.default_rng(3)
    xe = np.array([-4.5, 7.5])
    model = paper.linearize(xe)
    direction = rng.normal(size=2)
    u_dir = rng.normal(size=2)
    errors = []
    for h in (1e-1, 5e-2, 2.5e-2, 1.25e-2):
        x, u = xe + h * direction, h * u_dir
        errors.append(np.linalg.norm(paper.velocity(x, u) - model.velocity(x, u)))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    # the error is O(h^2): halving h divides it by about 4
    assert np.all((ratios > 3.5) & (ratios < 4.5)), ratios
    # and exact at the centre with u = 0
    np.testing.assert_allclose(model.velocity(xe, np.zeros(2)), paper.f(xe), atol=1e-14)


def test_from_problem_duck_typed() -> None:
    problem = SimpleNamespace(
        state_symbols=(x1, x2), control_symbols=(u1, u2), f_exprs=PAPER_F, g_exprs=PAPER_G, name="paper"
    )
    system = ControlAffineSystem.from_problem(problem)
    assert system.name == "paper" and system.n == 2
    with pytest.raises(DimensionError, match="lacks attributes"):
        ControlAffineSystem.from_problem(SimpleNamespace(name="x"))


def test_immutable(paper: ControlAffineSystem) -> None:
    with pytest.raises(AttributeError):
        paper.name = "other"  # type: ignore[misc]


@pytest.mark.parametrize(
    ("state", "control", "f", "g", "match"),
    [
        ([x1, x2], [u1], [x1], [[1], [1]], "f must have 2 entries"),
        ([x1, x2], [u1], [x1, x2], [[1]], "g must have 2 rows"),
        ([x1, x2], [u1], [x1, x2], [[1, 2], [1, 2]], "g row 0 must have 1 entries"),
        ([x1, x2], [u1], [x1, sp.Symbol("y")], [[1], [1]], "undeclared symbols \\['y'\\]"),
        ([x1, x2], [u1], [x1, u1], [[1], [1]], "controls may not appear"),
        ([x1, x1], [u1], [x1, x1], [[1], [1]], "repeated symbols"),
        ([x1, x2], [x1], [x1, x2], [[1], [1]], "both state and control"),
        (["x1", x2], [u1], [x1, x2], [[1], [1]], "sympy Symbols"),
        ([], [u1], [], [], "at least one symbol"),
    ],
)
def test_bad_definitions_raise_dimension_error(state, control, f, g, match) -> None:
    with pytest.raises(DimensionError, match=match):
        ControlAffineSystem(state, control, f, g)


def test_bad_points_and_non_finite_values() -> None:
    system = ControlAffineSystem([x1, x2], [u1], [sp.log(x1), x2], [[1], [1 / x2]])
    with pytest.raises(DimensionError, match=r"shape \(\.\.\., 2\)"):
        system.f(np.zeros(3))
    with pytest.raises(NonFiniteError, match="non-finite"):
        system.f(np.array([np.nan, 1.0]))
    # log(0) and 1/0 at the centre: non-finite values are typed errors naming the point
    with pytest.raises(NonFiniteError, match="f is not finite at x"):
        system.linearize(np.array([0.0, 1.0]))
    with pytest.raises(NonFiniteError, match="g is not finite"):
        system.linearize(np.array([1.0, 0.0]))
    with pytest.raises(DimensionError, match="one point"):
        system.linearize(np.ones((2, 2)))
    with pytest.raises(DimensionError, match="u must have shape"):
        system.velocity(np.ones(2), np.ones(2))
