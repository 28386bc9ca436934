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

from prts_verify.envs.base import Environment, StepResult
from prts_verify.envs.check import CHECKS, box_region, check_world
from prts_verify.envs.ode_world import ODEWorld
from prts_verify.errors import SimulationDivergedError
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


# the box helper the other world tests import (rows -x1, +x1, -x2, +x2, ...: the box facet order)
box = box_region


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


CHECK_NAMES = [name for name, _check, _noise in CHECKS]


@pytest.mark.parametrize("check", CHECK_NAMES)
def test_world_passes_the_shipped_check(case, check):
    # the battery users run on their own world (prts_verify.envs.check.check_world)
    report = check_world(case.make, x0=case.x0, u=case.u, dt=case.dt, region=case.region, policy=case.policy,
                         t_max=case.t_max, t_short=case.t_short, noise=case.noise, boundary_tol=case.boundary_tol,
                         only=[check])
    (result,) = report.checks
    if result.passed is None:
        pytest.skip(f"{case.name}: {result.detail}")
    assert result.passed, f"{case.name}: {result.detail}"


class _SeedlessNoise:
    """An ODE world whose measurement noise ignores the seed and whose steps report float32
    states: two protocol breaches the check must name."""

    def __init__(self, noise):
        self._w = _paper_world(noise)
        self._rng = np.random.default_rng()

    def __getattr__(self, name):
        return getattr(self._w, name)

    def reset(self, x0, *, seed=None):
        return self._w.reset(x0, seed=int(self._rng.integers(1 << 30)))

    def step(self, u, dt):
        r = self._w.step(u, dt)
        return StepResult(t=r.t, x=r.x.astype(np.float32), xdot=r.xdot, u=r.u)

    def run_feedback(self, policy, **kw):
        return self._w.run_feedback(policy, **kw)


def test_the_check_names_what_a_broken_world_gets_wrong():
    report = check_world(_SeedlessNoise, **{k: v for k, v in _PAPER.items() if k != "diverge"})
    failed = {c.name: c.detail for c in report.failures}
    assert not report.ok
    assert "float64" in failed["reset and step: shapes, types and time"]
    assert "same seed" in failed["same seed, same trajectory (bit for bit)"]
    assert "replay" in failed["reset with the same seed replays on one world"]
    assert "implements the protocol" not in failed and "run_feedback stops at the time limit" not in failed
    assert "FAIL" in str(report) and "WorldReport" in report._repr_html_()


def test_divergence_raises(case):
    if case.diverge is None:
        pytest.skip(f"{case.name}: no divergence scenario: {case.diverge_skip or 'reason not given'}")
    with pytest.raises(SimulationDivergedError):
        case.diverge()
