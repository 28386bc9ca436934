"""A user's own MuJoCo model: the [world.mujoco] table, MJCFWorld, the pendulum example."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from prts_verify.errors import ProblemFileError, SimulationDivergedError, WorldError
from prts_verify.problems import builtin_problem, parse_problem
from prts_verify.problems.loader import BUILTIN_DIR
from prts_verify.problems.world_table import MuJoCoModelSpec, StateKind, StateSource, parse_world_table

pytestmark = pytest.mark.mujoco

XML = BUILTIN_DIR / "pendulum_mujoco.xml"
LO, HI = np.array([-0.8, -0.8]), np.array([0.8, 0.8])
SPEC = MuJoCoModelSpec(XML, (StateSource(StateKind.QPOS, "hinge"), StateSource(StateKind.QVEL, "hinge")), ("motor",), 0.01)


def _world(noise=0.0, **kw):
    from prts_verify.envs.mjcf_world import MJCFWorld

    # a domain wider than the example problem's box, so that runs end on their regions
    return MJCFWorld(SPEC, 5 * LO, 5 * HI, velocity_noise=noise, **kw)


def _diverge():
    w = _world(max_speed=1.0)
    w.reset(np.array([0.0, 0.9]))
    w.step(np.array([8.0]), 1.0)


def _box(lo, hi):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return np.array([[-1.0, 0], [1, 0], [0, -1], [0, 1]]), np.array([-lo[0], hi[0], -lo[1], hi[1]])


#: The pendulum's case in tests/envs/test_conformance.py: a net angular acceleration of 2
#: leaves omega <= 1 from omega = 0.5 in about 0.25 s.
CONFORMANCE = dict(
    make=_world,
    x0=np.array([0.0, 0.5]),
    u=np.array([2.0]),
    dt=0.1,
    region=_box((-0.5, 0.0), (0.5, 1.0)),
    policy=lambda x: np.array([9.81 * math.sin(x[0]) + 0.2 * x[1] + 2.0]),
    t_max=5.0,
    t_short=0.1,
    boundary_tol=0.01,
    diverge=_diverge,
)


def test_pendulum_follows_its_equation_of_motion():
    w = _world()
    w.reset(np.array([0.3, 0.2]))
    r = w.step(np.array([1.0]), 0.01)
    th, om = r.x
    # theta'' = -9.81 sin(theta) - 0.2 omega + u for a 1 kg bob at 1 m (the rod and the bob's
    # own inertia add 0.15 %)
    assert r.xdot[0] == pytest.approx(om, abs=1e-12)
    assert r.xdot[1] == pytest.approx(-9.81 * math.sin(th) - 0.2 * om + 1.0, rel=0.01)


def test_torque_limit_is_the_models_ctrlrange():
    w = _world()
    w.reset(np.zeros(2))
    a = w.step(np.array([100.0]), 0.002).xdot[1]
    w.reset(np.zeros(2))
    b = w.step(np.array([8.0]), 0.002).xdot[1]
    assert a == pytest.approx(b, rel=1e-9)


def test_table_is_parsed_and_paths_are_relative_to_the_problem_file():
    p = builtin_problem("pendulum_mujoco")
    assert p.world is not None and p.world.model == XML.resolve()
    assert [str(s) for s in p.world.state] == ["qpos:hinge", "qvel:hinge"] and p.world.control == ("motor",)


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ({"mujoco": {"model": "pendulum_mujoco.xml", "state": ["qpos:hinge"], "control": ["motor"], "control_period": 0.01}}, "2 entries"),
        ({"mujoco": {"model": "pendulum_mujoco.xml", "state": ["qpos:hinge", "qacc:hinge"], "control": ["motor"], "control_period": 0.01}}, "unknown source"),
        ({"mujoco": {"model": "pendulum_mujoco.xml", "state": ["qpos:hinge", "qvel:hinge"], "control": [], "control_period": 0.01}}, "1 actuator"),
        ({"mujoco": {"model": "pendulum_mujoco.xml", "state": ["qpos:hinge", "qvel:hinge"], "control": ["motor"], "control_period": -1}}, "control_period"),
        ({"mujoco": {"model": "pendulum_mujoco.xml", "state": ["qpos:hinge", "qvel:hinge"], "control": ["motor"]}}, "missing key"),
        ({"mujoco": {"model": "x.xml", "state": ["a:b", "c"], "control": ["m"], "control_period": 0.01, "gain": 2}}, "unknown key"),
        ({"gazebo": {}}, r"\[world\]: unknown key"),
    ],
)
def test_bad_tables_are_problem_file_errors(table, match):
    with pytest.raises(ProblemFileError, match=match):
        parse_world_table(table, source=str(BUILTIN_DIR / "p.toml"), n=2, m=1)


@pytest.mark.parametrize(
    ("spec_kw", "match"),
    [
        (dict(state=(StateSource(StateKind.QPOS, "elbow"), StateSource(StateKind.QVEL, "hinge"))), "no joint 'elbow'"),
        (dict(control=("thruster",)), "no actuator 'thruster'"),
        (dict(state=(StateSource(StateKind.SENSOR, "gyro"), StateSource(StateKind.QVEL, "hinge"))), "no sensor 'gyro'"),
        (dict(control_period=0.003), "multiple of the model's timestep"),
        (dict(model=Path("/nonexistent/model.xml")), "no MJCF file"),
    ],
)
def test_model_mismatch_is_a_world_error(spec_kw, match):
    from dataclasses import replace

    from prts_verify.envs.mjcf_world import MJCFWorld

    with pytest.raises(WorldError, match=match):
        MJCFWorld(replace(SPEC, **spec_kw), LO, HI)


def test_diverging_model_is_reported():
    with pytest.raises(SimulationDivergedError):
        _diverge()


def test_loader_rejects_unknown_world_keys():
    import tomllib

    doc = tomllib.loads((BUILTIN_DIR / "pendulum_mujoco.toml").read_text())
    doc["world"]["mujoco"]["modle"] = "typo.xml"
    with pytest.raises(ProblemFileError, match="modle"):
        parse_problem(doc, source=str(BUILTIN_DIR / "pendulum_mujoco.toml"))


@pytest.mark.parametrize("options, flag", [({"drift": True}, "--drift"), ({"robot": "servo"}, "--robot servo")])
def test_terrain_options_are_refused_for_a_user_model(options, flag):
    # They used to be ignored silently: the run was not what the command line asked for.
    from prts_verify.errors import WorldError
    from prts_verify.planning.worlds import make_world

    with pytest.raises(WorldError, match=f"{flag} applies to the terrain world only"):
        make_world(builtin_problem("pendulum_mujoco"), "mujoco", **options)
