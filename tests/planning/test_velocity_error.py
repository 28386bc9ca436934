"""A stated velocity error bound ([world] velocity_error): parsed, applied, and checked by the data.

Identified models get a data-driven error bound only in a world that bounds its velocity
measurements. The ODE world bounds its own (rounding only); a MuJoCo world bounds nothing, so the
user states a bound -- an assumption like L_df -- and both the world's probe and every mission
identification check it against their samples.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from prts_verify.dynamics.data_bounds import velocity_error_lower_bound
from prts_verify.envs.ode_world import ODEWorld
from prts_verify.errors import DimensionError, ProblemFileError
from prts_verify.planning import PlannerConfig, run_mission
from prts_verify.planning.worlds import make_world
from prts_verify.problems import BUILTIN_DIR, builtin_problem, parse_problem


def test_the_lower_bound_is_what_the_samples_need():
    rng = np.random.default_rng(0)
    N = 120
    X, U = rng.uniform(-0.1, 0.1, (N, 2)), rng.uniform(-1, 1, (N, 1))
    A, B, c = np.array([[0.0, 1.0], [-1.0, 0.3]]), np.array([[0.0], [1.0]]), np.array([0.2, -0.1])
    Y = X @ A.T + U @ B.T + c
    assert velocity_error_lower_bound(X, U, Y, np.zeros(2), L_df=0.0, L_g=0.0) < 1e-9  # an affine world
    eta = rng.normal(size=(N, 2))
    eta *= 0.05 / np.linalg.norm(eta, axis=1, keepdims=True)  # every error exactly 0.05 in norm
    lb = velocity_error_lower_bound(X, U, Y + eta, np.zeros(2), L_df=0.0, L_g=0.0)
    assert 0.02 < lb <= 0.05 + 1e-9  # never above the truth, and it sees most of it
    # the Lipschitz allowance explains part of any residual: the bound can only drop
    assert velocity_error_lower_bound(X, U, Y + eta, np.zeros(2), L_df=1.0, L_g=1.0) <= lb
    with pytest.raises(DimensionError):
        velocity_error_lower_bound(X, U, Y[:, :1], np.zeros(2), L_df=0.0, L_g=0.0)


def _doc(eps):
    doc = copy.deepcopy(builtin_problem("paper").raw)
    doc["world"] = {"velocity_error": eps}
    return doc


def test_the_problem_file_states_it():
    p = parse_problem(_doc(0.2))
    assert p.velocity_error == 0.2 and builtin_problem("paper").velocity_error is None
    for bad in (-1.0, "0.1", True, float("nan"), float("inf")):
        with pytest.raises(ProblemFileError, match=r"world\.velocity_error"):
            parse_problem(_doc(bad))
    setup = make_world(p, "ode")
    X = np.array([[1.0, 2.0], [0.5, -3.0]])
    U = np.zeros((2, 2))
    Y = np.array([setup.env._system.f(x) for x in X])
    own = ODEWorld(p.system(), domain=([-10, -10], [10, 10])).velocity_errors(X, U, Y)
    assert np.allclose(setup.env.velocity_errors(X, U, Y), own + 0.2)
    assert any("velocity_error = 0.2" in n for n in setup.notes)


def _bounds(world, eps, problem, system):
    world.state_velocity_error(eps)
    cfg = PlannerConfig.from_problem(problem, model_bounds="on", max_iterations=3)
    return [r.diagnostics["bound"] for r in run_mission(problem, world, cfg, true_system=system).log.identifications]


def test_samples_that_refute_the_stated_bound_decide_nothing():
    problem = builtin_problem("paper")
    system = problem.system()
    # measurement noise of 0.05: a stated bound of 1e-4 is contradicted by every identification
    refuted = _bounds(ODEWorld(system, domain=([-10, -10], [10, 10]), noise=0.05), 1e-4, problem, system)
    assert refuted and all("refute" in b["reason"] and b["velocity_error_lower"] > 1e-4 for b in refuted)
    # a bound the noise stays within is used (the identification gets its enclosure)
    held = _bounds(ODEWorld(system, domain=([-10, -10], [10, 10]), noise=0.05), 0.5, problem, system)
    assert held and all("refute" not in b.get("reason", "") and b["velocity_error_max"] == 0.5 for b in held)


@pytest.mark.mujoco
def test_a_mujoco_world_checks_the_stated_bound_against_its_probe():
    pytest.importorskip("mujoco")
    import dataclasses
    import tomllib

    from prts_verify.planning.worlds import _with_velocity_error

    src = BUILTIN_DIR / "pendulum_mujoco.toml"
    doc = tomllib.loads(src.read_text(encoding="utf-8"))
    loose = copy.deepcopy(doc)
    loose["world"]["velocity_error"] = 10.0
    stated = make_world(parse_problem(loose, source=str(src)), "mujoco")
    eps = stated.env.velocity_errors(np.zeros((3, 2)), np.zeros((3, 1)), np.zeros((3, 2)))
    assert np.array_equal(eps, np.full(3, 10.0)) and any("consistent with the probe" in n for n in stated.notes)
    # without a statement the world bounds nothing (as before)
    plain = make_world(parse_problem(doc, source=str(src)), "mujoco")
    assert plain.env.velocity_errors is None
    # under the probed constants (x2) the pendulum's samples need no error at all; a probe whose
    # samples need 0.01 (the terrain rover's need about 0.1: Coulomb friction is not affine in u)
    # refutes a stated 0.001, and the world then offers no bound
    assert plain.probe.velocity_error_lower >= 0.0
    needs = dataclasses.replace(plain, probe=dataclasses.replace(plain.probe, velocity_error_lower=0.01))
    refuted = _with_velocity_error(needs, 1e-3)
    assert refuted.env.velocity_errors is None and any("REFUTED" in n for n in refuted.notes)
