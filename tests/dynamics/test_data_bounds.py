"""Set-membership error bounds of identified models: known answers and refusals."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from prts_verify.dynamics.data_bounds import identification_enclosure, sample_residual_bounds
from prts_verify.dynamics.lipschitz import rigorous_second_g_bound
from prts_verify.dynamics.sysid import identify
from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.envs.ode_world import ODEWorld
from prts_verify.errors import DimensionError, NonFiniteError, ProblemFileError
from prts_verify.problems import load_problem

X1, X2 = sp.symbols("x1 x2")
U1, U2 = sp.symbols("u1 u2")


def _system(f: list[str], g: list[list[str]]) -> ControlAffineSystem:
    sym = {"x1": X1, "x2": X2}
    return ControlAffineSystem([X1, X2], [U1, U2], [sp.sympify(e, locals=sym) for e in f],
                               [[sp.sympify(e, locals=sym) for e in row] for row in g])


def _affine_world() -> tuple[ControlAffineSystem, ODEWorld]:
    sysm = _system(["0.5*x1 - x2 + 1", "0.2*x2 - 3"], [["1", "0"], ["0.5", "2"]])
    return sysm, ODEWorld(sysm, domain=([-10, -10], [10, 10]))


def _cell(center: np.ndarray, half: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    H = np.vstack([np.eye(2), -np.eye(2)])
    return H, np.r_[center + half, -(center - half)]


def test_an_affine_world_gives_a_bound_at_rounding_level_that_holds() -> None:
    sysm, world = _affine_world()
    c = np.array([1.0, -1.0])
    world.reset(c + 0.2)
    ident = identify(world, center=c, samples=30, dt=0.01, cell=_cell(c))
    eps = world.velocity_errors(ident.X, ident.U, ident.Xdot)
    m = ident.model
    db = identification_enclosure(ident.X, ident.U, ident.Xdot, c, m.A, m.B, m.c, L_df=0.0, L_g=0.0, velocity_error=eps)
    e = db.enclosure
    assert e is not None and db.contraction < 1e-6
    assert np.max(e.E_A) < 1e-9 and np.max(e.E_B) < 1e-9 and np.max(e.E_c) < 1e-9
    lin = sysm.linearize(c)
    assert np.all(np.abs(lin.A - m.A) <= e.E_A + lin.enclosure.E_A)
    assert np.all(np.abs(lin.B - m.B) <= e.E_B + lin.enclosure.E_B)


def test_a_wrong_model_is_seen_as_far_from_its_data() -> None:
    """The bound is a posteriori: numbers that are not the data's fit get a bound that covers
    the truth anyway (their distance from least squares shows up in it)."""
    sysm, world = _affine_world()
    c = np.array([0.0, 0.0])
    world.reset(c)
    ident = identify(world, center=c, samples=30, dt=0.01, cell=_cell(c))
    m = ident.model
    A_bad = m.A + np.array([[0.3, 0.0], [0.0, -0.2]])
    db = identification_enclosure(ident.X, ident.U, ident.Xdot, c, A_bad, m.B, m.c, L_df=0.0, L_g=0.0)
    lin = sysm.linearize(c)
    assert np.all(np.abs(lin.A - A_bad) <= db.enclosure.E_A)
    assert db.fit_gap > 0.1
    assert np.max(db.enclosure.E_A) >= 0.3


def test_rank_deficient_data_bound_nothing() -> None:
    X = np.zeros((10, 2))
    X[:, 0] = np.linspace(-0.1, 0.1, 10)  # x2 never moves
    U = np.linspace(-1, 1, 10)[:, None]
    Y = np.zeros((10, 2))
    db = identification_enclosure(X, U, Y, np.zeros(2), np.zeros((2, 2)), np.zeros((2, 1)), np.zeros(2),
                                  L_df=0.1, L_g=0.1, bilinear=False)
    assert db.enclosure is None and "rank-deficient" in db.reason
    assert "reason" in db.summary()


def test_the_residual_bound_is_second_order_with_L_dg() -> None:
    X = np.array([[0.1, 0.0], [0.0, 0.2]])
    U = np.array([[3.0], [4.0]])
    first = sample_residual_bounds(X, U, np.zeros(2), 0.0, 1.0, 0.0)
    second = sample_residual_bounds(X, U, np.zeros(2), 0.0, 1.0, 0.0, L_dg=1.0)
    assert first[0] >= 0.3 and first[1] >= 0.8
    assert second[0] >= 0.5 * 0.01 * 3 and second[0] < first[0] / 10


def test_bad_inputs_are_typed_errors() -> None:
    X = np.zeros((10, 2))
    with pytest.raises(DimensionError, match="A"):
        identification_enclosure(X, np.zeros((10, 1)), X, np.zeros(2), np.zeros((3, 3)), np.zeros((2, 1)),
                                 np.zeros(2), L_df=0, L_g=0)
    with pytest.raises(NonFiniteError, match="velocity_error"):
        identification_enclosure(X, np.zeros((10, 1)), X, np.zeros(2), np.zeros((2, 2)), np.zeros((2, 1)),
                                 np.zeros(2), L_df=0, L_g=0, velocity_error=np.nan)
    with pytest.raises(DimensionError, match=">= 0"):
        identification_enclosure(X, np.zeros((10, 1)), X, np.zeros(2), np.zeros((2, 2)), np.zeros((2, 1)),
                                 np.zeros(2), L_df=-1, L_g=0)


def test_the_ode_world_bounds_its_measurements_only_without_noise() -> None:
    sysm = _system(["sin(x1) - 4.5", "exp(0.1*x2)"], [["1 + 0.02*x1", "0"], ["0", "1"]])
    world = ODEWorld(sysm, domain=([-10, -10], [10, 10]))
    world.reset([0.3, -0.2])
    res = [world.step(np.array([0.5, -0.5]), 0.01) for _ in range(5)]
    X = np.array([r.x for r in res])
    U = np.array([r.u for r in res])
    Y = np.array([r.xdot for r in res])
    eps = world.velocity_errors(X, U, Y)
    assert eps.shape == (5,) and np.all(eps > 0) and np.all(eps < 1e-12)
    # a wrong velocity is seen as wrong by its own amount
    assert world.velocity_errors(X, U, Y + 1e-3)[0] >= 1e-3
    noisy = ODEWorld(sysm, domain=([-10, -10], [10, 10]), noise=0.01)
    assert noisy.velocity_errors(X, U, Y) is None


def test_second_derivative_bound_of_g() -> None:
    affine = _system(["x1", "x2"], [["1 + x1", "x2"], ["0", "1"]])
    assert rigorous_second_g_bound(affine, [-1, -1], [1, 1]) == 0.0
    curved = _system(["x1", "x2"], [["sin(x1)", "0"], ["0", "1"]])
    bound = rigorous_second_g_bound(curved, [-2, -2], [2, 2])
    # |d2 sin / dx1^2| reaches sin(2) = 0.909 on the box: the bound is at least that
    assert 0.909 <= bound <= 2.0


def test_problem_files_state_L_dg_or_not(tmp_path) -> None:
    paper = load_problem("paper")
    assert paper.L_dg == 0.0
    text = (load_problem("paper").source and open(load_problem("paper").source, encoding="utf-8").read())
    bad = tmp_path / "neg.toml"
    bad.write_text(text.replace("L_dg = 0", "L_dg = -1"), encoding="utf-8")
    with pytest.raises(ProblemFileError, match=r"system\.L_dg"):
        load_problem(bad)
    none = tmp_path / "none.toml"
    none.write_text(text.replace("L_dg = 0", ""), encoding="utf-8")
    assert load_problem(none).L_dg is None


def _paper_identification(start, *, samples=100):
    from prts_verify.dynamics.sysid import identify as ident_

    paper = load_problem("paper")
    sysm = paper.system()
    world = ODEWorld(sysm, domain=([-10, -10], [10, 10]))
    c = np.array([0.5, 0.5])
    world.reset(c + np.asarray(start))
    run = ident_(world, center=c, samples=samples, dt=0.002, u_scale=5.0, cell=_cell(c), u_bounds=([-5, -5], [5, 5]))
    return sysm, world, run


def test_the_minimax_estimate_is_bounded_tighter_and_still_holds() -> None:
    sysm, world, run = _paper_identification([0.45, 0.3])
    eps = world.velocity_errors(run.X, run.U, run.Xdot)
    m = run.model
    ls = identification_enclosure(run.X, run.U, run.Xdot, run.center, m.A, m.B, m.c, L_df=0.03, L_g=0.03, L_dg=0.0,
                                  velocity_error=eps)
    mm = identification_enclosure(run.X, run.U, run.Xdot, run.center, L_df=0.03, L_g=0.03, L_dg=0.0,
                                  velocity_error=eps, estimator="minimax")
    assert np.max(mm.enclosure.E_A) < np.max(ls.enclosure.E_A)
    assert np.max(mm.enclosure.E_c) < np.max(ls.enclosure.E_c)
    A, B, _c = mm.fit
    lin = sysm.linearize(run.center)
    assert np.all(np.abs(lin.A - A) <= mm.enclosure.E_A + lin.enclosure.E_A)
    assert np.all(np.abs(lin.B - B) <= mm.enclosure.E_B + lin.enclosure.E_B)
    with pytest.raises(DimensionError, match="estimator"):
        identification_enclosure(run.X, run.U, run.Xdot, run.center, L_df=0.03, L_g=0.03, estimator="best")


def test_more_samples_merge_into_one_fit() -> None:
    from prts_verify.dynamics.sysid import identify as ident_
    from prts_verify.dynamics.sysid import merge_identifications

    sysm, world, first = _paper_identification([0.45, 0.3], samples=50)
    more = ident_(world, center=first.center, samples=50, dt=0.002, u_scale=5.0, cell=_cell(first.center),
                  u_bounds=([-5, -5], [5, 5]), seed=1)
    both = merge_identifications(first, more)
    assert both.samples == 100 and both.X.shape == (100, 2)
    assert np.allclose(both.X[:50], first.X) and np.allclose(both.X[50:], more.X)
    lin = sysm.linearize(first.center)
    assert np.linalg.norm(both.model.A - lin.A) < 0.05
    other = ident_(world, center=first.center + 0.1, samples=50, dt=0.002, cell=_cell(first.center + 0.1))
    with pytest.raises(DimensionError, match="differ"):
        merge_identifications(first, other)
