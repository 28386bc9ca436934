"""Conformance and determinism of every world behind the Environment protocol.

Every world is one :class:`WorldCase` in :data:`WORLD_CASES`; adding a world is one line
there (``WorldCase(...)``, or a ``pytest.param(WorldCase(...), marks=...)``). Nothing is
skipped silently: a case that cannot offer a check (or a world that cannot be built here)
says why, and pytest's ``-ra`` summary lists it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pytest

from prts_verify.envs.base import Environment, Observation, Rollout, StepResult
from prts_verify.envs.ode_world import ODEWorld
from prts_verify.errors import DimensionError, NonFiniteError, SimulationDivergedError
from tests.envs.systems import BlowUp, PaperSystem, Pendulum


@dataclass(frozen=True, eq=False)
class WorldCase:
    """What the conformance battery needs from a world.

    ``make(noise)`` builds a fresh world whose velocity measurements carry Gaussian noise of
    that standard deviation; ``x0`` lies strictly inside ``region = (H, h)``; ``policy`` leaves
    the region within ``t_max`` but not within ``t_short``; ``diverge()`` runs something that
    must raise SimulationDivergedError (``None`` with ``diverge_skip`` stating why not).
    """

    name: str
    make: Callable[[float], Environment]
    x0: np.ndarray
    u: np.ndarray
    dt: float
    region: tuple[np.ndarray, np.ndarray]
    policy: Callable[[np.ndarray], np.ndarray]
    t_max: float
    t_short: float
    noise: float = 1e-3
    boundary_tol: float = 1e-7
    diverge: Callable[[], object] | None = None
    diverge_skip: str = ""
    extra: dict = field(default_factory=dict)


def box(lower, upper):
    """(H, h) of a box, rows in the order -x1, +x1, -x2, +x2, ... (ARCHITECTURE box facets)."""
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    n = lower.size
    H = np.zeros((2 * n, n))
    h = np.zeros(2 * n)
    for k in range(n):
        H[2 * k, k], h[2 * k] = -1.0, -lower[k]
        H[2 * k + 1, k], h[2 * k + 1] = 1.0, upper[k]
    return H, h


def _blow_up():
    w = ODEWorld(BlowUp(), domain=([-1e6], [1e6]))
    w.reset([1.0])
    w.step([0.0], 2.0)


def _paper_world(noise):
    return ODEWorld(PaperSystem(), domain=([-10.0, -10.0], [10.0, 10.0]), noise=noise)


def _pendulum_world(noise):
    return ODEWorld(Pendulum(), domain=([-4.0, -4.0], [4.0, 4.0]), noise=noise)


def _sympy_paper_world(noise):
    sp = pytest.importorskip("sympy")
    system_mod = pytest.importorskip("prts_verify.dynamics.system", reason="ControlAffineSystem not available")
    x1, x2, u1, u2 = sp.symbols("x1 x2 u1 u2")
    system = system_mod.ControlAffineSystem(
        [x1, x2],
        [u1, u2],
        [-0.5 * sp.sin(0.1 * x1 - 0.2 * x2) - 4.5, -0.2 * sp.sin(0.3 * x1 - 0.1 * x2) - 4.5],
        [[1 + 0.02 * x1, 0.02 * x2], [-0.02 * x1, 1 - 0.02 * x2]],
    )
    return ODEWorld(system, domain=([-10.0, -10.0], [10.0, 10.0]), noise=noise)


_PAPER = dict(
    x0=np.array([0.5, 0.5]),
    u=np.array([1.0, -2.0]),
    dt=0.1,
    region=box([0.0, 0.0], [1.0, 1.0]),
    policy=lambda x: np.array([5.0, 5.0 - 0.5 * x[0]]),  # drift -4.5: net ~ +0.5 along x1
    t_max=10.0,
    t_short=0.2,
    diverge=_blow_up,
)

WORLD_CASES = [
    WorldCase(name="ode-paper", make=_paper_world, **_PAPER),
    WorldCase(name="ode-paper-sympy", make=_sympy_paper_world, **_PAPER),
    WorldCase(
        name="ode-pendulum",
        make=_pendulum_world,
        x0=np.array([0.1, 0.0]),
        u=np.array([0.5]),
        dt=0.05,
        region=box([-1.0, -1.0], [1.0, 1.0]),
        policy=lambda x: np.array([2.0 + np.sin(x[0])]),  # a net torque of 2: spins up
        t_max=10.0,
        t_short=0.1,
        diverge=_blow_up,
    ),
    # MuJoCo worlds: the servo terrain robot, the rover (the default) and a user's MJCF model.
    pytest.param(WorldCase(name="mujoco-servo", **__import__("tests.envs.test_mujoco_world", fromlist=["CONFORMANCE"]).CONFORMANCE), marks=pytest.mark.mujoco),
    pytest.param(WorldCase(name="mujoco-rover", **__import__("tests.envs.test_rover", fromlist=["CONFORMANCE"]).CONFORMANCE), marks=pytest.mark.mujoco),
    pytest.param(WorldCase(name="mujoco-pendulum-mjcf", **__import__("tests.envs.test_mjcf_world", fromlist=["CONFORMANCE"]).CONFORMANCE), marks=pytest.mark.mujoco),
]


def _id(case):
    return case.name


@pytest.fixture(params=WORLD_CASES, ids=_id)
def case(request) -> WorldCase:
    return request.param


def _assert_float_vector(a, n):
    assert isinstance(a, np.ndarray) and a.dtype == np.float64 and a.shape == (n,)
    assert np.all(np.isfinite(a))


def test_implements_the_protocol(case):
    env = case.make(0.0)
    assert isinstance(env, Environment)
    assert isinstance(env.state_dim, int) and env.state_dim == case.x0.size
    assert isinstance(env.control_dim, int) and env.control_dim == case.u.size


def test_reset_and_step_shapes_types_and_time(case):
    env = case.make(0.0)
    n, m = env.state_dim, env.control_dim
    obs = env.reset(case.x0, seed=0)
    assert isinstance(obs, Observation) and obs.t == 0.0 and env.time == 0.0
    _assert_float_vector(obs.x, n)
    _assert_float_vector(obs.xdot, n)
    np.testing.assert_allclose(env.state, case.x0, rtol=0, atol=1e-12)
    for k in range(1, 4):
        res = env.step(case.u, case.dt)
        assert isinstance(res, StepResult)
        _assert_float_vector(res.x, n)
        _assert_float_vector(res.xdot, n)
        _assert_float_vector(res.u, m)
        assert res.t == pytest.approx(k * case.dt, rel=1e-12) and env.time == res.t
        np.testing.assert_array_equal(env.state, res.x)
        np.testing.assert_array_equal(res.u, case.u)
    assert not np.allclose(env.state, case.x0)  # the world moved


def _trace(case, seed):
    env = case.make(case.noise)
    obs = env.reset(case.x0, seed=seed)
    steps = [env.step(case.u, case.dt) for _ in range(3)]
    roll = env.run_feedback(case.policy, t_max=case.t_max, region=case.region)
    return obs, steps, roll


def test_same_seed_same_trajectory_bitwise(case):
    (o1, s1, r1), (o2, s2, r2) = _trace(case, 7), _trace(case, 7)
    assert np.array_equal(o1.xdot, o2.xdot)
    for a, b in zip(s1, s2):
        assert a.t == b.t and np.array_equal(a.x, b.x) and np.array_equal(a.xdot, b.xdot)
    for attr in ("t", "x", "u"):
        assert np.array_equal(getattr(r1, attr), getattr(r2, attr))
    assert (r1.exited, r1.reason) == (r2.exited, r2.reason)


def test_different_seed_different_noise(case):
    (o1, s1, _), (o2, s2, _) = _trace(case, 1), _trace(case, 2)
    assert not np.array_equal(o1.xdot, o2.xdot)
    assert not np.array_equal(s1[0].xdot, s2[0].xdot)


def test_noise_free_measurements_do_not_depend_on_the_seed(case):
    env1, env2 = case.make(0.0), case.make(0.0)
    env1.reset(case.x0, seed=1)
    env2.reset(case.x0, seed=2)
    assert np.array_equal(env1.step(case.u, case.dt).xdot, env2.step(case.u, case.dt).xdot)


def test_run_feedback_stops_on_the_region_boundary(case):
    env = case.make(0.0)
    env.reset(case.x0, seed=0)
    H, h = case.region
    roll = env.run_feedback(case.policy, t_max=case.t_max, region=case.region, record_dt=0.05)
    assert isinstance(roll, Rollout)
    assert roll.exited and roll.reason == "exited"
    k = roll.t.size
    assert roll.x.shape == (k, env.state_dim) and roll.u.shape == (k, env.control_dim) and k >= 2
    np.testing.assert_allclose(roll.x[0], case.x0, atol=1e-12)
    assert np.all(np.diff(roll.t) > 0) and roll.t[0] == 0.0
    dist = (roll.x @ H.T - h) / np.linalg.norm(H, axis=1)
    assert np.max(dist[-1]) == pytest.approx(0.0, abs=case.boundary_tol)  # on the boundary
    assert np.all(dist[:-1] <= case.boundary_tol)  # inside before that
    # exit_row names a crossed facet (None only for a world that cannot tell)
    if roll.exit_row is not None:
        assert dist[-1, roll.exit_row] == pytest.approx(0.0, abs=case.boundary_tol)
    assert 0 < roll.duration < case.t_max
    assert env.time == pytest.approx(roll.t[-1]) and np.array_equal(env.state, roll.final_state)
    for x, u in zip(roll.x, roll.u):
        np.testing.assert_allclose(u, case.policy(x), rtol=1e-12, atol=1e-12)


def test_run_feedback_stops_at_the_time_limit(case):
    env = case.make(0.0)
    env.reset(case.x0, seed=0)
    roll = env.run_feedback(case.policy, t_max=case.t_short, region=case.region)
    assert not roll.exited and roll.reason == "time" and roll.exit_row is None
    assert roll.duration == pytest.approx(case.t_short, rel=1e-12)


def test_divergence_raises(case):
    if case.diverge is None:
        pytest.skip(f"{case.name}: no divergence scenario: {case.diverge_skip or 'reason not given'}")
    with pytest.raises(SimulationDivergedError):
        case.diverge()


def test_bad_inputs_raise_typed_errors(case):
    env = case.make(0.0)
    n, m = env.state_dim, env.control_dim
    with pytest.raises(DimensionError):
        env.reset(np.zeros(n + 1))
    with pytest.raises(NonFiniteError):
        env.reset(np.full(n, np.nan))
    env.reset(case.x0, seed=0)
    with pytest.raises(DimensionError):
        env.step(np.zeros(m + 1), case.dt)
    with pytest.raises(NonFiniteError):
        env.step(np.full(m, np.inf), case.dt)
    for dt in (0.0, -case.dt):
        with pytest.raises(DimensionError):
            env.step(case.u, dt)
    with pytest.raises(NonFiniteError):
        env.step(case.u, float("nan"))
    with pytest.raises(DimensionError):
        env.run_feedback(lambda x: np.zeros(m + 1), t_max=case.t_max, region=case.region)
    with pytest.raises(NonFiniteError):
        env.run_feedback(lambda x: np.full(m, np.nan), t_max=case.t_max, region=case.region)
    H, h = case.region
    with pytest.raises(DimensionError):
        env.run_feedback(case.policy, t_max=case.t_max, region=(H[:, :-1], h))
    with pytest.raises(DimensionError):
        env.run_feedback(case.policy, t_max=case.t_max, region=(H, h[:-1]))
    with pytest.raises(DimensionError):
        env.run_feedback(case.policy, t_max=-1.0, region=case.region)
    with pytest.raises(DimensionError):
        env.run_feedback(case.policy, t_max=case.t_max, region=case.region, record_dt=0.0)
    # a failed call leaves the world where it was
    np.testing.assert_allclose(env.state, case.x0, atol=1e-12)
    assert env.time == 0.0


def test_reset_with_the_same_seed_replays_on_one_world(case):
    env = case.make(case.noise)

    def run():
        env.reset(case.x0, seed=3)
        xs = [env.step(case.u, case.dt).xdot for _ in range(2)]
        r = env.run_feedback(case.policy, t_max=case.t_max, region=case.region)
        return np.concatenate([*xs, r.x.ravel(), r.t])

    assert np.array_equal(run(), run())
