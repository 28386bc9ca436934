"""Algorithm 2 (identify / fit_affine) against real environments written here: an exact
affine world (matrix-exponential steps) and the paper's nonlinear system (scipy DOP853)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import sympy as sp
from scipy.integrate import solve_ivp

from prts_verify.dynamics.sysid import fit_affine, identify, velocity_error_bound
from prts_verify.dynamics.system import ControlAffineSystem
from prts_verify.envs.base import Environment, Observation, Rollout, StepResult
from prts_verify.errors import DimensionError, IdentificationError, NonFiniteError


class AffineWorld:
    """xdot = A x + B u + c stepped exactly: exp of the augmented matrix [[A, b], [0, 0]]."""

    def __init__(self, A: np.ndarray, B: np.ndarray, c: np.ndarray) -> None:
        self.A, self.B, self.c = A, B, c
        self._x = np.zeros(A.shape[0])
        self._t = 0.0

    state_dim = property(lambda self: self.A.shape[0])
    control_dim = property(lambda self: self.B.shape[1])
    time = property(lambda self: self._t)
    state = property(lambda self: self._x.copy())

    def reset(self, x0: np.ndarray, *, seed: int | None = None) -> Observation:
        self._x, self._t = np.asarray(x0, float).copy(), 0.0
        return Observation(0.0, self._x.copy(), self.A @ self._x + self.c)

    def step(self, u: np.ndarray, dt: float) -> StepResult:
        n = self.state_dim
        u = np.asarray(u, float)
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n] = self.A, self.B @ u + self.c
        self._x = (scipy.linalg.expm(M * dt) @ np.append(self._x, 1.0))[:n]
        self._t += dt
        return StepResult(self._t, self._x.copy(), self.A @ self._x + self.B @ u + self.c, u.copy())

    def run_feedback(self, policy, *, t_max, region, record_dt=0.05) -> Rollout:
        raise NotImplementedError("not needed by identification")


class NonlinearWorld(AffineWorld):
    """xdot = f(x) + g(x) u of a ControlAffineSystem, integrated with DOP853 (tight tolerances)."""

    def __init__(self, system: ControlAffineSystem) -> None:
        self.system = system
        self._x = np.zeros(system.n)
        self._t = 0.0

    state_dim = property(lambda self: self.system.n)
    control_dim = property(lambda self: self.system.m)

    def reset(self, x0: np.ndarray, *, seed: int | None = None) -> Observation:
        self._x, self._t = np.asarray(x0, float).copy(), 0.0
        return Observation(0.0, self._x.copy(), self.system.f(self._x))

    def step(self, u: np.ndarray, dt: float) -> StepResult:
        u = np.asarray(u, float)
        sol = solve_ivp(lambda t, x: self.system.velocity(x, u), (0.0, dt), self._x, method="DOP853",
                        rtol=1e-11, atol=1e-13)
        self._x, self._t = sol.y[:, -1], self._t + dt
        return StepResult(self._t, self._x.copy(), self.system.velocity(self._x, u), u.copy())


x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2", real=True)
R = sp.Rational
PAPER = ControlAffineSystem(
    [x1, x2],
    [u1, u2],
    [-R(1, 2) * sp.sin(R(1, 10) * x1 - R(1, 5) * x2) - R(9, 2), -R(1, 5) * sp.sin(R(3, 10) * x1 - R(1, 10) * x2) - R(9, 2)],
    [[1 + R(1, 50) * x1, R(1, 50) * x2], [-R(1, 50) * x1, 1 - R(1, 50) * x2]],
    name="paper",
)
P_U = (np.array([-5.0, -5.0]), np.array([5.0, 5.0]))
U_VERTICES = np.array([[-5.0, -5.0], [5.0, -5.0], [-5.0, 5.0], [5.0, 5.0]])


def square_cell(center: np.ndarray, half: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    n = center.shape[0]
    H = np.vstack([np.eye(n), -np.eye(n)])
    return H, np.concatenate([center + half, -(center - half)])


def random_affine(rng: np.random.Generator, n: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return rng.normal(size=(n, n)) * 0.5, rng.normal(size=(n, m)), rng.normal(size=n)


def test_worlds_implement_the_protocol() -> None:
    assert isinstance(AffineWorld(np.eye(2), np.eye(2), np.zeros(2)), Environment)
    assert isinstance(NonlinearWorld(PAPER), Environment)


@pytest.mark.parametrize(("n", "m", "seed"), [(2, 1, 0), (2, 2, 1), (3, 2, 2), (4, 3, 3)])
@pytest.mark.parametrize("bilinear", [False, True])
def test_recovers_an_affine_system_exactly(n: int, m: int, seed: int, bilinear: bool) -> None:
    rng = np.random.default_rng(seed)
    A, B, c = random_affine(rng, n, m)
    world = AffineWorld(A, B, c)
    center = rng.normal(0, 5, n)
    world.reset(center + 0.1)
    ident = identify(world, center=center, samples=60, dt=0.01, u_scale=1.0, seed=seed, bilinear=bilinear)
    assert ident.rank == ident.column_scale.shape[0]
    assert ident.model.source == "identified"
    np.testing.assert_array_equal(ident.model.x_e, center)
    scale = 1 + np.abs(c).max() + np.abs(A).max() * np.abs(center).max()
    np.testing.assert_allclose(ident.model.A, A, atol=1e-9)
    np.testing.assert_allclose(ident.model.B, B, atol=1e-9)
    np.testing.assert_allclose(ident.model.c, c, atol=1e-9 * scale)
    assert ident.residual_norm < 1e-9 * scale
    assert ident.model.diagnostics["samples"] == 60 and ident.samples == 60


def test_noise_degrades_as_documented() -> None:
    """With velocity noise sigma the coefficient error is about sigma ||Z^+||_F per state."""
    rng = np.random.default_rng(7)
    A, B, c = random_affine(rng, 2, 2)
    center = np.array([1.0, -2.0])
    errors, predicted = [], []
    for sigma in (1e-4, 1e-3, 1e-2):
        world = AffineWorld(A, B, c)
        world.reset(center)
        ident = identify(world, center=center, samples=100, dt=0.01, u_scale=1.0, noise=sigma, seed=3,
                         bilinear=False)
        local_c = ident.model.c + ident.model.A @ center
        theta_err = np.hstack([ident.model.A - A, ident.model.B - B, (local_c - (c + A @ center))[:, None]])
        errors.append(np.linalg.norm(theta_err))
        predicted.append(sigma * np.linalg.norm(np.linalg.pinv(ident.regressor())) * np.sqrt(2))
    errors, predicted = np.array(errors), np.array(predicted)
    assert np.all(errors > 0)
    assert np.all(errors < 5 * predicted) and np.all(errors > predicted / 20)
    assert errors[2] > errors[0]  # more noise, more error


def test_rank_deficient_data_raises() -> None:
    rng = np.random.default_rng(0)
    X = rng.normal(size=(30, 2))
    U = np.column_stack([np.ones(30), rng.normal(size=30)])  # u1 constant = the column "1"
    Y = rng.normal(size=(30, 2))
    with pytest.raises(IdentificationError, match="rank-deficient"):
        fit_affine(X, U, Y, np.zeros(2))
    with pytest.raises(IdentificationError, match="identically zero"):
        fit_affine(X, np.zeros((30, 2)), Y, np.zeros(2))
    # a world that ignores the input: u has no effect but X is still excited; B is then
    # determined (= 0), so no error -- the degenerate case is the regressor, not the world
    world = AffineWorld(np.zeros((2, 2)), np.zeros((2, 1)), np.array([1.0, 0.0]))
    world.reset(np.zeros(2))
    with pytest.raises(IdentificationError, match="rank-deficient"):
        # x moves only along x1 and x1 - center is an affine function of time: rank 3 < 4
        identify(world, center=np.zeros(2), samples=20, dt=0.01, u_scale=1.0, bilinear=False)


def test_too_few_samples_raise() -> None:
    world = AffineWorld(np.eye(2), np.eye(2), np.zeros(2))
    world.reset(np.zeros(2))
    with pytest.raises(IdentificationError, match="smaller than the number of parameters"):
        identify(world, center=np.zeros(2), samples=4, bilinear=False)
    with pytest.raises(IdentificationError, match="n \\+ m \\+ 1 \\+ n m = 9"):
        identify(world, center=np.zeros(2), samples=8)
    with pytest.raises(IdentificationError, match="need at least 5"):
        fit_affine(np.zeros((4, 2)), np.zeros((4, 2)), np.zeros((4, 2)), np.zeros(2))


def test_bad_parameters_raise_typed_errors() -> None:
    world = AffineWorld(np.eye(2), np.eye(2), np.zeros(2))
    world.reset(np.zeros(2))
    with pytest.raises(DimensionError, match="center must have shape"):
        identify(world, center=np.zeros(3))
    with pytest.raises(NonFiniteError):
        identify(world, center=np.array([np.nan, 0.0]))
    with pytest.raises(DimensionError, match="dt must be a positive"):
        identify(world, center=np.zeros(2), dt=0.0)
    with pytest.raises(DimensionError, match="not in the interior"):
        identify(world, center=np.zeros(2), cell=square_cell(np.array([5.0, 5.0])))
    with pytest.raises(NonFiniteError, match="non-finite"):
        fit_affine(np.full((10, 2), np.nan), np.zeros((10, 1)), np.zeros((10, 2)), np.zeros(2))
    with pytest.raises(DimensionError, match="inconsistent shapes"):
        fit_affine(np.zeros((10, 2)), np.zeros((9, 1)), np.zeros((10, 2)), np.zeros(2))


@pytest.mark.parametrize("center", [np.array([0.5, 0.5]), np.array([9.5, -9.5])])
def test_paper_system_in_a_cell(center: np.ndarray) -> None:
    """Defaults (dt = 0.01, u_scale = 0.5, bilinear), starting near a corner of the cell:
    the samples stay in the cell, the model is close to the true centre linearization, and
    the rigorous velocity-error bound holds (it is loose: it cannot see the structure)."""
    world = NonlinearWorld(PAPER)
    world.reset(center + np.array([0.4, 0.4]))
    ident = identify(world, center=center, samples=100, cell=square_cell(center), u_bounds=P_U)
    true = PAPER.linearize(center)
    assert np.all(np.abs(ident.X - center) <= 0.5 + 1e-9)
    assert ident.recentred > 0
    assert np.linalg.norm(ident.model.A - true.A, 2) < 1e-2
    assert np.linalg.norm(ident.model.B - true.B, 2) < 1e-3
    V = center + 0.5 * np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]])
    bound = velocity_error_bound(ident, V, 0.03, 0.03, controls=U_VERTICES)
    actual = np.array(
        [max(np.linalg.norm(ident.model.velocity(v, u) - true.velocity(v, u)) for u in U_VERTICES) for v in V]
    )
    assert np.all(actual <= bound)
    assert bound.shape == (4,)


def test_affine_fit_of_the_paper_system_folds_the_hold_input_into_A() -> None:
    """Erratum 10 measured: without the bilinear columns the mean input (~4.5, which holds
    the state against the drift) enters A with an error of order L_g ||u||."""
    center = np.array([0.5, 0.5])
    world = NonlinearWorld(PAPER)
    world.reset(center + 0.4)
    plain = identify(world, center=center, samples=100, cell=square_cell(center), u_bounds=P_U, bilinear=False)
    world.reset(center + 0.4)
    bil = identify(world, center=center, samples=100, cell=square_cell(center), u_bounds=P_U)
    true = PAPER.linearize(center)
    err_plain = np.linalg.norm(plain.model.A - true.A, 2)
    err_bil = np.linalg.norm(bil.model.A - true.A, 2)
    assert err_plain > 0.05 and err_bil < err_plain / 20


def test_velocity_error_bound_is_exact_zero_for_affine_worlds_and_validates() -> None:
    rng = np.random.default_rng(2)
    A, B, c = random_affine(rng, 2, 2)
    world = AffineWorld(A, B, c)
    world.reset(np.zeros(2))
    ident = identify(world, center=np.zeros(2), samples=40, seed=1)
    V = 0.5 * np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]])
    # L_df = L_g = 0 (affine world): only the float terms remain
    assert np.all(velocity_error_bound(ident, V, 0.0, 0.0, controls=U_VERTICES) < 1e-9)
    with pytest.raises(NonFiniteError, match="L_df must be non-negative"):
        velocity_error_bound(ident, V, -1.0, 0.0, controls=U_VERTICES)
    with pytest.raises(DimensionError, match="controls must have shape"):
        velocity_error_bound(ident, V, 0.0, 0.0, controls=np.zeros((2, 3)))


def _crossing(dt: float, anchor_ridge: float) -> tuple:
    """Cross a west cell of the paper's example southward under a constant push (the transit of
    a mission), from just inside its north facet; the neighbour's true model is the prior."""
    center = np.array([-4.5, -6.5])
    world = NonlinearWorld(PAPER)
    world.reset(center + np.array([0.0, 0.45]))
    prior = PAPER.linearize(center + np.array([0.0, 1.0]))
    ident = identify(world, center=center, samples=100, dt=dt, cell=square_cell(center), u_bounds=P_U,
                     base=lambda x: np.array([5.0, -5.0]), prior=prior, anchor_ridge=anchor_ridge)
    return ident, PAPER.linearize(center), world


def test_a_transit_identification_stops_at_the_cell_boundary() -> None:
    """With a base law the samples end where the state leaves the cell: the ones beyond it
    would belong to another cell's model."""
    ident, _true, world = _crossing(0.002, 1.0)
    assert 9 <= ident.samples < 100
    assert np.all(np.abs(ident.X - np.array([-4.5, -6.5])) <= 0.5 + 1e-12)
    assert not np.all(np.abs(world.state - np.array([-4.5, -6.5])) <= 0.5)  # the world went on out


def test_anchoring_A_to_the_neighbour_repairs_a_crossing_fit() -> None:
    """Samples along one line barely determine A across it (measured: errors of 1.4-4 where A
    is 0.07); the ridge toward the neighbour's A (within L_df d of this cell's) fixes it, and B
    stays as well determined as before."""
    for dt in (0.001, 0.002):
        plain, true, _ = _crossing(dt, 0.0)
        anchored, _, _ = _crossing(dt, 1.0)
        assert np.linalg.norm(plain.model.A - true.A, 2) > 1.0
        assert np.linalg.norm(anchored.model.A - true.A, 2) < 0.05
        assert np.linalg.norm(anchored.model.B - true.B, 2) < 0.05
        assert anchored.model.diagnostics["anchor_ridge"] == 1.0


def test_a_crossing_too_fast_to_determine_the_model_raises() -> None:
    center = np.array([-4.5, -6.5])
    world = NonlinearWorld(PAPER)
    world.reset(center + np.array([0.0, 0.45]))
    with pytest.raises(IdentificationError, match="left the cell after 1 samples"):
        identify(world, center=center, samples=100, dt=0.05, cell=square_cell(center), u_bounds=P_U,
                 base=lambda x: np.array([5.0, -5.0]))
