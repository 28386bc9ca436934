"""Missions in MuJoCo: the paper's (terrain rover, the default of `make mission`), a valley the
planner must go around, and the user-model pendulum."""

from __future__ import annotations

import numpy as np
import pytest

from prts_verify.planning import PlannerConfig, prepare_mission, run_mission
from prts_verify.planning.worlds import make_world
from prts_verify.problems import builtin_problem, parse_problem


@pytest.mark.slow
@pytest.mark.mujoco
def test_paper_mission_in_mujoco_reaches_the_target():
    problem = builtin_problem("paper")
    setup = make_world(problem, "mujoco", seed=0)  # the world of `make mission` (5 x 5 probe)
    # The world states its assumptions: probed Lipschitz constants with a safety factor.
    assert setup.true_system is None and setup.L_df > 0 and any("estimated by probing" in n for n in setup.notes)
    cfg = PlannerConfig.from_problem(problem, **setup.planner_overrides)
    res = run_mission(problem, setup.env, cfg, env_name="mujoco")
    assert res.status == "reached", (res.log.summary(), res.log.notes)
    assert res.log.cells[-1] == problem.partition.locate(problem.mission.target)


@pytest.mark.mujoco
def test_pendulum_mjcf_mission_reaches():
    problem = builtin_problem("pendulum_mujoco")
    prepared = prepare_mission(problem, "mujoco", seed=0, world_options={"probe_grid": 3})
    assert "pendulum_mujoco.xml" in prepared.setup.notes[0]
    # the file's sysid_dt (0.02 s), not the model's control period (the world's default, 0.01 s)
    assert prepared.config.sysid_dt == problem.mission.sysid_dt == 0.02
    assert prepared.setup.planner_overrides["sysid_dt"] == 0.01
    res = prepared.mission().run()
    assert res.status == "reached", (res.log.summary(), res.log.notes)


VALLEY = {
    "name": "valley",
    "system": {"state": ["x1", "x2"], "control": ["u1", "u2"], "f": ["0", "0"], "g": [["1", "0"], ["0", "1"]],
               "L_df": 0.5, "L_g": 0.05},
    "partition": {"lower": [-3, -3], "upper": [3, 3], "shape": [6, 6]},
    "control_set": {"lower": [-5, -5], "upper": [5, 5]},
    "mission": {"start": [-2.5, 0.5], "target": [2.5, 0.5], "sysid_samples": 40, "seed": 0},
}


@pytest.mark.slow
@pytest.mark.mujoco
@pytest.mark.xfail(
    strict=False,
    reason="issue 14, measured: the planner (recoverable or paper) enters the valley cell (3, 3) straight "
    "from (2, 3) -- no model predicts that it is a sink before it is identified -- and ends no_path "
    "(recoverable) or stuck (paper) inside it after 4 cells; the world is right, the planner's "
    "exploration is what this test waits for",
)
def test_rover_goes_around_a_valley():
    """A deep dip between start and target: its flanks are steeper than the motor can climb,
    so the straight line would end at its bottom; the mission must go around it."""
    from prts_verify.envs.mujoco_world import MuJoCoWorld
    from prts_verify.envs.settings import TerrainSettings
    from prts_verify.envs.terrain import Bump
    from prts_verify.planning.worlds import MUJOCO_RIDGE, WorldOptions, probe_world

    problem = parse_problem(VALLEY)
    # a dip 0.8 m deep in cell (3, 3): flanks up to 1.1 inside it, 0.33 at the neighbours' centres
    terrain = TerrainSettings(bumps=(Bump((0.5, 0.5), -0.8, 0.45),), friction_patches=0)
    world = MuJoCoWorld([-3, -3], [3, 3], terrain=terrain)
    rep = probe_world(world, problem, WorldOptions(probe_grid=3), u_spread=2.0, name="valley")
    cfg = PlannerConfig.from_problem(problem, L_df=rep.L_df, L_g=rep.L_g, sysid_dt=0.3, sysid_u_scale=2.0,
                                     sysid_ridge=MUJOCO_RIDGE, sysid_hold=True, sim_time_budget=3000.0,
                                     segment_cap=60.0, segment_floor=2.0, settle_time=1.0, final_time=10.0, final_gain=2.0,
                                     planner="recoverable")
    res = run_mission(problem, world, cfg, env_name="mujoco")
    assert res.status == "reached", (res.log.summary(), res.log.notes)
    # the bottom of the valley (where no command climbs out) was never visited
    assert np.min(np.linalg.norm(res.log.x - np.array([0.5, 0.5]), axis=1)) > 0.3
